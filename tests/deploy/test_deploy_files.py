"""The deploy files parse, name only env variables the CLI reads, and configure a server it accepts."""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

import pytest
from deploy_parsing import (
    DEPLOY,
    REPO,
    cli_env_names,
    compose,
    compose_interpolate,
    dockerfile_command,
    dockerfile_env,
    dockerfile_healthcheck,
    dockerfile_instructions,
    env_names_in,
    k8s_by_kind,
    k8s_documents,
    systemd_environment,
    systemd_exec_start,
    systemd_unit,
)

from plansidecar.service.cli import build_parser
from plansidecar.service.cli.serve import config_from_args
from plansidecar.service.server import ConfigError

READ_BY_CLI = cli_env_names("serve", "ping")
TOKEN = "a-test-token-not-a-secret"


def server_config(env: dict[str, str], monkeypatch: pytest.MonkeyPatch, argv: list[str] | None = None):
    """The ServerConfig `plansidecar serve` builds from exactly this environment, validated."""
    for name in READ_BY_CLI:
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    args: argparse.Namespace = build_parser().parse_args(argv or ["serve"])
    config = config_from_args(args)
    config.validate()
    return config


def test_the_cli_env_table_is_read_from_serve_py() -> None:
    # The deploy checks are only as good as this table: it must hold the names serve.py reads.
    assert {"PLANSIDECAR_HOST", "PLANSIDECAR_PORT", "PLANSIDECAR_ROBOT", "PLANSIDECAR_WORKERS",
            "PLANSIDECAR_API_TOKEN"} <= READ_BY_CLI


def test_serve_with_nothing_set_is_the_server_config_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    from plansidecar.service.server import ServerConfig

    assert server_config({}, monkeypatch) == ServerConfig()


@pytest.mark.parametrize("path", ["Dockerfile", "docker-compose.yml", "k8s/deployment.yaml",
                                  "systemd/plansidecar.service", "README.md", "k8s/README.md"])
def test_deploy_files_name_only_variables_the_cli_reads(path: str) -> None:
    named = env_names_in((DEPLOY / path).read_text())
    assert named, f"{path} configures nothing through the environment"
    assert named <= READ_BY_CLI, f"{path} names variables no CLI command reads: {sorted(named - READ_BY_CLI)}"


# --- Dockerfile ---------------------------------------------------------------------------

def test_dockerfile_builds_from_python_311_slim_installs_the_server_extra_and_runs_unprivileged() -> None:
    instructions = dockerfile_instructions()
    assert instructions[0] == ("FROM", "python:3.11-slim")
    runs = " ".join(r for k, r in instructions if k == "RUN")
    assert 'pip install ".[server]"' in runs
    users = [r for k, r in instructions if k == "USER"]
    assert users and users[-1].split(":")[0] not in ("0", "root")
    for keyword, rest in instructions:
        if keyword == "COPY":
            *sources, _ = rest.split()
            for source in sources:
                assert (REPO / source).exists(), f"COPY {source}: not in the build context (the repo root)"


def test_dockerfile_holds_no_secret() -> None:
    instructions = dockerfile_instructions()
    env = dockerfile_env(instructions)
    assert not any("TOKEN" in name for name in env), "a token baked into the image is readable by anyone"
    assert not any(k == "ARG" and "TOKEN" in r for k, r in instructions)


def test_dockerfile_entrypoint_is_the_server_and_the_healthcheck_is_ping() -> None:
    instructions = dockerfile_instructions()
    assert dockerfile_command(instructions)[:2] == ["plansidecar", "serve"]
    assert dockerfile_healthcheck(instructions)[:2] == ["plansidecar", "ping"]


def test_the_image_environment_plus_a_runtime_token_is_a_config_the_server_accepts(
        monkeypatch: pytest.MonkeyPatch) -> None:
    env = dockerfile_env(dockerfile_instructions())
    config = server_config({**env, "PLANSIDECAR_API_TOKEN": TOKEN}, monkeypatch)
    assert config.host == "0.0.0.0" and config.port == 5556 and config.robot.name == "panda"
    assert config.api_token == TOKEN


def test_the_image_environment_without_a_token_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    # Off loopback the server needs a token, so an operator who forgets it gets an error, not an open port.
    with pytest.raises(ConfigError, match="without an api token"):
        server_config(dockerfile_env(dockerfile_instructions()), monkeypatch)


# --- docker compose -----------------------------------------------------------------------

def test_compose_runs_one_service_on_host_loopback_that_restarts_unless_stopped() -> None:
    services = compose()["services"]
    assert len(services) == 1
    (service,) = services.values()
    assert service["ports"] == ["127.0.0.1:5556:5556"]
    assert service["restart"] == "unless-stopped"
    assert service["healthcheck"]["test"][:3] == ["CMD", "plansidecar", "ping"]


def test_compose_requires_the_token_from_the_environment() -> None:
    (service,) = compose()["services"].values()
    with pytest.raises(KeyError, match="PLANSIDECAR_API_TOKEN is required"):
        {k: compose_interpolate(str(v), {}) for k, v in service["environment"].items()}


def test_compose_environment_is_a_config_the_server_accepts(monkeypatch: pytest.MonkeyPatch) -> None:
    (service,) = compose()["services"].values()
    env = {k: compose_interpolate(str(v), {"PLANSIDECAR_API_TOKEN": TOKEN}) for k, v in service["environment"].items()}
    config = server_config(env, monkeypatch)
    assert (config.host, config.port, config.api_token) == ("0.0.0.0", 5556, TOKEN)
    assert config.port == int(service["ports"][0].rsplit(":", 1)[1])


# --- Kubernetes ---------------------------------------------------------------------------

def test_k8s_files_hold_a_deployment_service_pdb_and_hpa_for_the_same_pods() -> None:
    kinds = sorted(d["kind"] for d in k8s_documents())
    assert kinds == ["Deployment", "HorizontalPodAutoscaler", "PodDisruptionBudget", "Service", "Service"]
    (deployment,) = k8s_by_kind("Deployment")
    labels = deployment["spec"]["template"]["metadata"]["labels"]
    assert deployment["spec"]["selector"]["matchLabels"].items() <= labels.items()
    for service in k8s_by_kind("Service"):
        assert service["spec"]["selector"].items() <= labels.items()
    (pdb,) = k8s_by_kind("PodDisruptionBudget")
    assert pdb["spec"]["selector"]["matchLabels"].items() <= labels.items()
    (hpa,) = k8s_by_kind("HorizontalPodAutoscaler")
    assert hpa["spec"]["scaleTargetRef"]["name"] == deployment["metadata"]["name"]
    assert hpa["spec"]["minReplicas"] >= pdb["spec"]["minAvailable"] + 1, "a drain must leave one pod serving"


def _container() -> dict:
    (deployment,) = k8s_by_kind("Deployment")
    (container,) = deployment["spec"]["template"]["spec"]["containers"]
    return container


def test_k8s_cpu_request_equals_the_worker_count() -> None:
    container = _container()
    env = {e["name"]: e.get("value") for e in container["env"]}
    assert int(env["PLANSIDECAR_WORKERS"]) == int(container["resources"]["requests"]["cpu"])


def test_k8s_probes_run_plansidecar_ping() -> None:
    container = _container()
    for probe in ("readinessProbe", "livenessProbe", "startupProbe"):
        assert container[probe]["exec"]["command"][:2] == ["plansidecar", "ping"], probe


def test_k8s_token_comes_from_a_secret_and_the_pod_runs_unprivileged() -> None:
    container = _container()
    token = next(e for e in container["env"] if e["name"] == "PLANSIDECAR_API_TOKEN")
    assert "value" not in token and token["valueFrom"]["secretKeyRef"]["key"]
    (deployment,) = k8s_by_kind("Deployment")
    assert deployment["spec"]["template"]["spec"]["securityContext"]["runAsNonRoot"] is True
    assert container["securityContext"]["allowPrivilegeEscalation"] is False


def test_k8s_environment_is_a_config_the_server_accepts(monkeypatch: pytest.MonkeyPatch) -> None:
    container = _container()
    env = {e["name"]: e["value"] if "value" in e else TOKEN for e in container["env"]}
    config = server_config(env, monkeypatch)
    assert config.port == container["ports"][0]["containerPort"]
    service = next(s for s in k8s_by_kind("Service") if s["spec"].get("clusterIP") != "None")
    assert service["spec"]["ports"][0]["targetPort"] == container["ports"][0]["name"]


# --- systemd ------------------------------------------------------------------------------

def test_systemd_unit_is_hardened_and_restarts_on_failure() -> None:
    service = dict(systemd_unit()["Service"])
    for key, value in {"DynamicUser": "yes", "NoNewPrivileges": "yes", "ProtectSystem": "strict",
                       "ProtectHome": "yes", "PrivateTmp": "yes", "Restart": "on-failure",
                       "CacheDirectory": "plansidecar"}.items():
        assert service.get(key) == value, key
    assert systemd_exec_start(systemd_unit())[1:2] == ["serve"]


def test_systemd_cache_directory_is_where_the_planning_core_caches() -> None:
    # CacheDirectory=plansidecar is /var/cache/plansidecar; the core caches in $XDG_CACHE_HOME/plansidecar.
    env = systemd_environment(systemd_unit())
    assert env["XDG_CACHE_HOME"] == "/var/cache"


def test_systemd_environment_is_a_config_the_server_accepts(monkeypatch: pytest.MonkeyPatch) -> None:
    config = server_config(systemd_environment(systemd_unit()), monkeypatch)
    assert config.loopback, "on a robot's computer the sidecar serves local agents only"


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="needs systemd-analyze")
def test_systemd_analyze_verifies_the_unit(tmp_path: Path) -> None:
    exe = shutil.which("plansidecar") or str(Path(REPO / ".venv" / "bin" / "plansidecar"))
    unit = tmp_path / "plansidecar.service"
    unit.write_text((DEPLOY / "systemd" / "plansidecar.service").read_text()
                    .replace("/opt/plansidecar/bin/plansidecar", exe))
    proc = subprocess.run(["systemd-analyze", "verify", str(unit)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "Unknown" not in proc.stderr and "nknown key" not in proc.stderr, proc.stderr


def test_deploy_readme_documents_every_variable_the_server_reads() -> None:
    documented = env_names_in((DEPLOY / "README.md").read_text())
    missing = cli_env_names("serve") - documented
    assert not missing, f"deploy/README.md does not document {sorted(missing)}"


def test_every_stop_grace_period_outlasts_the_servers_drain(monkeypatch: pytest.MonkeyPatch) -> None:
    # SIGTERM answers in-flight plans for up to shutdown_timeout_s; a runtime that kills sooner drops them.
    drain_s = server_config({}, monkeypatch).shutdown_timeout_s
    (service,) = compose()["services"].values()
    assert int(service["stop_grace_period"].rstrip("s")) > drain_s
    (deployment,) = k8s_by_kind("Deployment")
    assert deployment["spec"]["template"]["spec"]["terminationGracePeriodSeconds"] > drain_s
    unit = dict(systemd_unit()["Service"])
    assert int(unit["TimeoutStopSec"]) > drain_s and unit["KillSignal"] == "SIGTERM"

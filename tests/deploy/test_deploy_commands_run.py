"""The commands the deploy files run, run here: the image's entrypoint and healthcheck, the k8s
probes, the systemd unit's ExecStart, each against a real server that then stops on SIGTERM.

Two substitutions keep this on loopback: the image's PLANSIDECAR_HOST=0.0.0.0 becomes 127.0.0.1
(this machine may talk to localhost only), and the unit's /opt/plansidecar install path becomes
this venv's `plansidecar`. Each server gets a free port, one worker and a private cache folder.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from deploy_parsing import (
    cli_env_names,
    compose,
    dockerfile_command,
    dockerfile_env,
    dockerfile_healthcheck,
    dockerfile_instructions,
    k8s_by_kind,
    systemd_environment,
    systemd_exec_start,
    systemd_unit,
)

BIN = Path(sys.executable).parent
TOKEN = "a-test-token-not-a-secret"
READY_TIMEOUT_S = 90.0
STOP_TIMEOUT_S = 40.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def clean_env(extra: dict[str, str], tmp_path: Path) -> dict[str, str]:
    """This process's environment without any plansidecar setting, plus ``extra``."""
    env = {k: v for k, v in os.environ.items() if k not in cli_env_names("serve", "ping")}
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env.update(extra)
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")  # never the deploy target's /var/cache or /cache
    env["PLANSIDECAR_WORKERS"] = "1"  # the machine is shared; one worker proves the command
    return env


def ping_ok(command: list[str], env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=30)


class Running:
    def __init__(self, command: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        self.env = env
        self.proc = subprocess.Popen(command, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def wait_healthy(self) -> None:
        deadline = time.monotonic() + READY_TIMEOUT_S
        probe = ["plansidecar", "ping", "--host", "127.0.0.1", "--timeout-ms", "500"]
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"server exited {self.proc.returncode}: {self.log.read_text()}"
            if ping_ok(probe, self.env).returncode == 0:
                return
            time.sleep(0.2)
        raise AssertionError(f"no healthy ping within {READY_TIMEOUT_S} s: {self.log.read_text()}")

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
                raise AssertionError("SIGTERM did not stop the server") from None
        return self.proc.returncode


@pytest.fixture(scope="module")
def image_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Running]:
    """The image's ENTRYPOINT + CMD with the image's ENV (and a token, as `docker run -e` gives it)."""
    tmp_path = tmp_path_factory.mktemp("image")
    instructions = dockerfile_instructions()
    env = clean_env({**dockerfile_env(instructions), "PLANSIDECAR_HOST": "127.0.0.1",
                     "PLANSIDECAR_PORT": str(free_port()), "PLANSIDECAR_API_TOKEN": TOKEN}, tmp_path)
    server = Running(dockerfile_command(instructions), env, tmp_path / "server.log")
    try:
        server.wait_healthy()
        yield server
    finally:
        code = server.stop()
    assert code == 0, f"SIGTERM exit status {code}: {server.log.read_text()}"


def test_image_entrypoint_serves_and_its_healthcheck_passes(image_server: Running) -> None:
    check = ping_ok(dockerfile_healthcheck(dockerfile_instructions()), image_server.env)
    assert check.returncode == 0, check.stdout + check.stderr
    assert check.stdout.startswith("ok: panda")


def test_compose_and_k8s_probe_commands_pass_against_the_image_entrypoint(image_server: Running) -> None:
    (service,) = compose()["services"].values()
    assert service["healthcheck"]["test"][0] == "CMD"
    commands = [service["healthcheck"]["test"][1:]]
    (deployment,) = k8s_by_kind("Deployment")
    (container,) = deployment["spec"]["template"]["spec"]["containers"]
    commands += [container[p]["exec"]["command"] for p in ("startupProbe", "readinessProbe", "livenessProbe")]
    for command in commands:
        check = ping_ok(command, image_server.env)
        assert check.returncode == 0, (command, check.stdout + check.stderr)


def test_the_healthcheck_fails_when_the_token_is_wrong(image_server: Running) -> None:
    # So the probe really exercises auth: a pod with a mismatched secret never turns ready.
    env = {**image_server.env, "PLANSIDECAR_API_TOKEN": "wrong"}
    check = ping_ok(dockerfile_healthcheck(dockerfile_instructions()), env)
    assert check.returncode != 0 and "unauthorized" in check.stdout


def test_image_entrypoint_without_a_token_exits_with_one_clear_line(tmp_path: Path) -> None:
    instructions = dockerfile_instructions()
    # The image's own 0.0.0.0, which the server must refuse before binding anything.
    env = clean_env({**dockerfile_env(instructions), "PLANSIDECAR_PORT": str(free_port())}, tmp_path)
    proc = subprocess.run(dockerfile_command(instructions), env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    err = proc.stderr.strip()
    assert "without an api token" in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_systemd_exec_start_serves_and_stops_cleanly_on_sigterm(tmp_path: Path) -> None:
    unit = systemd_unit()
    command = systemd_exec_start(unit)
    assert command[0] == "/opt/plansidecar/bin/plansidecar"
    command[0] = str(BIN / "plansidecar")
    env = clean_env({**systemd_environment(unit), "PLANSIDECAR_PORT": str(free_port())}, tmp_path)
    server = Running(command, env, tmp_path / "unit.log")
    try:
        server.wait_healthy()
    finally:
        code = server.stop()
    assert code == 0, server.log.read_text()

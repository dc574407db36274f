"""Starting, refusing to start, probing and stopping a server from the command line."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest
from server_peers import free_port

PYTHON = [sys.executable, "-m", "plansidecar.service"]


def run_cli(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*PYTHON, *args], capture_output=True, text=True, timeout=timeout_s,
                          env={"PATH": "/usr/bin:/bin"})


def test_server_process_never_loads_the_planning_stack(plansidecar_server) -> None:
    maps = Path(f"/proc/{plansidecar_server.pid}/maps").read_text()
    for library in ("pinocchio", "ompl", "coal", "numpy", "toppra"):
        assert library not in maps, f"{library} is loaded in the server process"


def test_non_loopback_bind_without_token_is_refused() -> None:
    result = run_cli("serve", "--host", "0.0.0.0", "--port", str(free_port()), "--workers", "1")
    assert result.returncode == 2
    assert "--insecure" in result.stderr and "token" in result.stderr


@pytest.mark.parametrize("linger_ms", ["-1", "51", "nan"])
def test_a_worker_linger_outside_its_range_is_refused(linger_ms: str) -> None:
    result = run_cli("serve", "--port", str(free_port()), "--workers", "1", f"--worker-linger={linger_ms}")
    assert result.returncode == 2 and "--worker-linger must be in [0, 50] ms" in result.stderr


def test_unknown_robot_fails_to_start_with_a_reason() -> None:
    result = run_cli("serve", "--robot", "no_such_robot", "--port", str(free_port()), "--workers", "1")
    assert result.returncode == 1
    assert "no_such_robot" in result.stderr


def test_taken_port_fails_to_start(plansidecar_server) -> None:
    result = run_cli("serve", "--port", str(plansidecar_server.port), "--workers", "1")
    assert result.returncode == 1 and "cannot bind" in result.stderr


def test_serve_help_lists_every_option() -> None:
    result = run_cli("serve", "--help")
    for option in ("--host", "--port", "--workers", "--api-token", "--urdf", "--srdf", "--package-dir",
                   "--robot-config", "--group", "--max-queue", "--worker-linger", "--max-message-bytes", "--insecure",
                   "--curve-secret-key"):
        assert option in result.stdout


def test_ping_command_exits_0_for_a_healthy_server(plansidecar_server) -> None:
    result = run_cli("ping", "--port", str(plansidecar_server.port))
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.startswith("ok: panda") and "workers 2/2" in result.stdout


def test_ping_command_exits_1_when_nobody_answers() -> None:
    result = run_cli("ping", "--port", str(free_port()), "--timeout-ms", "300")
    assert result.returncode == 1 and "no reply" in result.stdout


def test_ping_command_exits_1_when_unauthorized(shared_server) -> None:
    server = shared_server("--workers", "1", token="ping-token")
    assert run_cli("ping", "--port", str(server.port)).returncode == 1
    assert run_cli("ping", "--port", str(server.port), "--token", "ping-token").returncode == 0


def test_idle_server_stops_on_sigterm_with_exit_0(server_factory) -> None:
    server = server_factory("--workers", "1")
    assert "plansidecar: serving panda on tcp://127.0.0.1:" in server.output()[0]
    worker_pids = server.worker_pids()
    assert len(worker_pids) == 1
    server.process.send_signal(signal.SIGTERM)
    assert server.process.wait(30) == 0
    assert not Path(f"/proc/{worker_pids[0]}").exists() or "zombie" in Path(
        f"/proc/{worker_pids[0]}/status").read_text()


def test_environment_variables_configure_the_server(server_factory) -> None:
    server = server_factory(env={"PLANSIDECAR_WORKERS": "1", "PLANSIDECAR_LOG_LEVEL": "warning"})
    assert server.ping()["workers"] == {"alive": 1, "total": 1}
    assert "plansidecar.request" not in server.output()[1]  # request lines are INFO

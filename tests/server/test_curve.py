"""A server run with --curve-secret-key: only CURVE peers holding its public key get through;
anyone else is dropped inside libzmq and the server keeps serving. keygen makes the keys and
ping finds them the way serve does."""

from __future__ import annotations

import stat
import subprocess
import sys
from pathlib import Path

import pytest
import zmq
from server_peers import Peer, free_port

SERVER_PUBLIC = "hnUo?[%FA6D-OdeM^%{o83foEupM=C{6.}F9gW)e"
SERVER_SECRET = "U76p4=)Tmtw!15{]JMM=r}Z}9{7HW&pq42!)t#8]"
"""Test-only keys, the same as tests/client/test_client_curve.py (one server per session)."""
CURVE_ARGS = ("--workers", "1", "--curve-secret-key", SERVER_SECRET)
DASHED_PUBLIC = "-9L$cN]zRazd^l/@0kdS8z%e{]XlQa2iNXanth1F"
"""A real public key that begins with '-', as one Z85 key in 85 does (argparse took it for an option)."""


@pytest.fixture(scope="module")
def curve_server(shared_server):
    return shared_server(*CURVE_ARGS)


def cli(*args: str, env: dict[str, str] | None = None, timeout_s: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "plansidecar.service", *args], capture_output=True, text=True,
                          timeout=timeout_s, env={"PATH": "/usr/bin:/bin", **(env or {})})


def test_plaintext_peer_gets_nothing_and_the_server_keeps_serving(curve_server) -> None:
    for kind in (zmq.REQ, zmq.DEALER):
        with Peer(curve_server.endpoint, kind) as plain:
            plain.send({"endpoint": "ping", "request_id": 1})
            with pytest.raises(TimeoutError):
                plain.receive(timeout_ms=500)
    assert curve_server.ping()["status"] == "ok"  # conftest's request speaks CURVE to this server


def test_plaintext_requests_never_reach_the_dispatcher(curve_server) -> None:
    before = curve_server.ping()["requests"]
    with Peer(curve_server.endpoint) as plain:
        for i in range(5):
            plain.send({"endpoint": "ping", "request_id": f"plain{i}"})
        with pytest.raises(TimeoutError):
            plain.receive(timeout_ms=300)
    assert curve_server.ping()["requests"] == before + 1  # only the second ping was counted


def test_serving_line_shows_the_public_key_never_the_secret(curve_server) -> None:
    stdout, stderr = curve_server.output()
    assert f"CURVE encrypted, server public key {SERVER_PUBLIC}" in stdout
    assert SERVER_SECRET not in stdout + stderr


def test_ping_command_needs_the_server_key(curve_server, tmp_path: Path) -> None:
    port = str(curve_server.port)
    assert cli("ping", "--port", port, "--timeout-ms", "500").returncode == 1
    assert cli("ping", "--port", port, "--curve-server-key", SERVER_PUBLIC).returncode == 0
    assert cli("ping", "--port", port, env={"PLANSIDECAR_CURVE_SERVER_KEY": SERVER_PUBLIC}).returncode == 0
    for wrong in (zmq.curve_keypair()[0].decode(), DASHED_PUBLIC):
        assert cli("ping", "--port", port, "--curve-server-key", wrong, "--timeout-ms", "500").returncode == 1


def test_ping_beside_the_server_derives_the_key_from_its_secret(curve_server, tmp_path: Path) -> None:
    secret_file = tmp_path / "secret"
    secret_file.write_text(SERVER_SECRET + "\n")  # a mounted Docker/Kubernetes secret: the bare key
    port = str(curve_server.port)
    assert cli("ping", "--port", port, env={"PLANSIDECAR_CURVE_SECRET_KEY_FILE": str(secret_file)}).returncode == 0
    assert cli("ping", "--port", port, env={"PLANSIDECAR_CURVE_SECRET_KEY": SERVER_SECRET}).returncode == 0


def test_keygen_writes_a_keypair_serve_and_ping_accept(server_factory, tmp_path: Path) -> None:
    made = cli("keygen", "--out", str(tmp_path), "--name", "site")
    assert made.returncode == 0, made.stderr
    public_file, secret_file = tmp_path / "site.key", tmp_path / "site.key_secret"
    assert stat.S_IMODE(secret_file.stat().st_mode) == 0o600
    assert "secret-key" not in public_file.read_text()
    assert cli("keygen", "--out", str(tmp_path), "--name", "site").returncode == 2  # no silent overwrite
    server = server_factory("--workers", "1", env={"PLANSIDECAR_CURVE_SECRET_KEY_FILE": str(secret_file)})
    public = public_file.read_text().split('"')[1]
    assert public in made.stdout and public in server.output()[0]
    assert cli("ping", "--port", str(server.port), "--curve-server-key", str(public_file)).returncode == 0


def test_keygen_prints_a_matching_pair() -> None:
    out = cli("keygen").stdout.splitlines()
    public, secret = (line.split(" = ", 1)[1] for line in out)
    assert zmq.curve_public(secret.encode()).decode() == public


@pytest.mark.parametrize("key", ["not-a-key", "x" * 39 + '"', SERVER_PUBLIC[:20], "-" + SERVER_SECRET[1:30]])
def test_serve_refuses_a_bad_curve_key_without_echoing_it(key: str) -> None:
    result = cli("serve", "--workers", "1", "--port", str(free_port()), "--curve-secret-key", key)
    assert result.returncode == 2 and "plansidecar serve: --curve-secret-key: " in result.stderr  # ours, not argparse's
    assert key not in result.stderr


def test_serve_refuses_a_public_only_certificate(tmp_path: Path) -> None:
    assert cli("keygen", "--out", str(tmp_path)).returncode == 0
    result = cli("serve", "--workers", "1", "--port", str(free_port()), "--curve-secret-key",
                 str(tmp_path / "server.key"))
    assert result.returncode == 2 and "only a public key" in result.stderr


def test_ping_reads_the_token_file(shared_server, tmp_path: Path) -> None:
    server = shared_server("--workers", "1", token="ping-token")  # the same server test_lifecycle uses
    token_file = tmp_path / "token"
    token_file.write_text("ping-token\n")
    port = str(server.port)
    assert cli("ping", "--port", port, env={"PLANSIDECAR_API_TOKEN_FILE": str(token_file)}).returncode == 0
    assert cli("ping", "--port", port, "--token-file", str(token_file)).returncode == 0
    token_file.write_text("wrong-token\n")
    assert cli("ping", "--port", port, "--token-file", str(token_file)).returncode == 1
    missing = cli("ping", "--port", port, "--token-file", str(tmp_path / "nope"))
    assert missing.returncode == 2 and "token file" in missing.stderr

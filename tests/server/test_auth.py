"""With a token configured, every request must carry it; the token never reaches the logs."""

from __future__ import annotations

import pytest
import zmq
from server_peers import Peer, error_code

TOKEN = "s3cret-token-for-tests-0123456789"


@pytest.fixture(scope="module")
def guarded(shared_server):
    return shared_server("--workers", "1", token=TOKEN)


@pytest.mark.parametrize("message", [
    {"endpoint": "ping"},
    {"endpoint": "ping", "api_token": "wrong"},
    {"endpoint": "ping", "api_token": TOKEN[:-1]},
    {"endpoint": "reset", "api_token": ""},
    {"endpoint": "plan", "api_token": "wrong", "data": {"target_joints": {"panda_joint1": 0.1}}},
])
def test_missing_or_wrong_token_is_unauthorized(guarded, message) -> None:
    with Peer(guarded.endpoint, zmq.REQ) as peer:
        reply = peer.call({**message, "request_id": "r"})
    assert reply == {"error": "unauthorized", "request_id": "r"}


def test_right_token_is_served(guarded) -> None:
    with Peer(guarded.endpoint) as peer:
        assert peer.call({"endpoint": "ping", "api_token": TOKEN})["status"] == "ok"
        assert peer.call({"endpoint": "reset", "api_token": TOKEN})["status"] == "ok"


def test_token_never_appears_in_the_logs(guarded) -> None:
    guarded.request({"endpoint": "ping"})
    guarded.request({"endpoint": "ping", "api_token": "a-wrong-guess"})
    stdout, stderr = guarded.output()
    assert "bad api token" in stderr
    assert TOKEN not in stdout + stderr and "a-wrong-guess" not in stdout + stderr


def test_repeated_bad_tokens_are_rate_limited(server_factory) -> None:
    server = server_factory("--workers", "1", token=TOKEN)
    with Peer(server.endpoint) as peer:
        codes = [error_code(peer.call({"endpoint": "ping", "api_token": f"guess{i}"})) for i in range(12)]
        assert codes[:10] == ["unauthorized"] * 10
        assert codes[10:] == ["rate_limited"] * 2
    with Peer(server.endpoint) as other_agent_on_the_same_host:
        assert other_agent_on_the_same_host.call({"endpoint": "ping", "api_token": TOKEN})["status"] == "ok"
        assert error_code(other_agent_on_the_same_host.call({"endpoint": "ping"})) == "rate_limited"
    assert server.output()[1].count("rate limiting") == 1


def test_token_from_environment_is_required(server_factory) -> None:
    server = server_factory("--workers", "1", env={"MOVEIT2_API_TOKEN": TOKEN})
    assert error_code(server.request({"endpoint": "ping"})) == "unauthorized"
    assert server.request({"endpoint": "ping", "api_token": TOKEN})["status"] == "ok"

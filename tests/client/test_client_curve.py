"""The client against a CURVE-encrypted server: encrypted calls work, nothing readable crosses
the wire, and a wrong key or a plaintext client fails with a timeout, never a hang."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator

import pytest
import zmq
from panda_states import READY

from plansidecar.client import AsyncPlannerClient, PlannerClient, PlannerPolicy, PlannerTimeoutError

SERVER_PUBLIC = "hnUo?[%FA6D-OdeM^%{o83foEupM=C{6.}F9gW)e"
SERVER_SECRET = "U76p4=)Tmtw!15{]JMM=r}Z}9{7HW&pq42!)t#8]"
"""A test-only keypair; tests/server/test_curve.py uses the same, so the session starts one server."""
CURVE_ARGS = ("--workers", "1", "--curve-secret-key", SERVER_SECRET)
TOKEN = "wire-visible-token-0123456789abcdef"
MARKER = "scene_marker_object_42"
"""An object id a plan sends in its world update: readable on a plaintext wire, not on CURVE."""


@pytest.fixture(scope="module")
def curve_server(shared_server):  # noqa: ANN001, ANN201
    return shared_server(*CURVE_ARGS)


class TcpRelay:
    """Forwards loopback TCP connections to ``upstream_port`` and keeps every byte it saw."""

    def __init__(self, upstream_port: int) -> None:
        self._upstream = upstream_port
        self.seen = bytearray()
        self._lock = threading.Lock()
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.port = self._listener.getsockname()[1]
        self._sockets: list[socket.socket] = [self._listener]
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                downstream, _ = self._listener.accept()
            except OSError:
                return
            upstream = socket.create_connection(("127.0.0.1", self._upstream))
            self._sockets += [downstream, upstream]
            for a, b in ((downstream, upstream), (upstream, downstream)):
                threading.Thread(target=self._pump, args=(a, b), daemon=True).start()

    def _pump(self, source: socket.socket, sink: socket.socket) -> None:
        while True:
            try:
                chunk = source.recv(65536)
                if not chunk:
                    break
                with self._lock:
                    self.seen += chunk
                sink.sendall(chunk)
            except OSError:
                break
        for s in (source, sink):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def close(self) -> None:
        for s in self._sockets:
            s.close()


@pytest.fixture
def relay_to() -> Iterator:
    relays: list[TcpRelay] = []

    def make(port: int) -> TcpRelay:
        relays.append(TcpRelay(port))
        return relays[-1]

    yield make
    for r in relays:
        r.close()


def plan_with_marker(client: PlannerClient) -> None:
    world = {"is_diff": False, "collision_objects": [
        {"id": MARKER, "pose": {"position": [2.0, 2.0, 2.0]}, "primitives": [{"type": "sphere", "dimensions": [0.1]}]}]}
    result = client.plan(READY, target_joints={"panda_joint1": 0.4}, world_update=world, scene="wire")
    assert result.success


def test_encrypted_client_pings_and_plans(curve_server) -> None:  # noqa: ANN001
    with PlannerClient(curve_server.endpoint, server_public_key=SERVER_PUBLIC) as client:
        assert client.ping()["status"] == "ok"
        result = client.plan(READY, target_joints={"panda_joint1": 0.3})
    assert result.success and result.positions[-1][0] == pytest.approx(0.3, abs=1e-3)


def test_token_and_scene_cross_the_wire_encrypted(curve_server, plansidecar_server, relay_to) -> None:  # noqa: ANN001
    plain, encrypted = relay_to(plansidecar_server.port), relay_to(curve_server.port)
    with PlannerClient(f"tcp://127.0.0.1:{plain.port}", api_token=TOKEN) as client:
        plan_with_marker(client)
    with PlannerClient(f"tcp://127.0.0.1:{encrypted.port}", api_token=TOKEN, server_public_key=SERVER_PUBLIC) as client:
        plan_with_marker(client)
    assert TOKEN.encode() in plain.seen and MARKER.encode() in plain.seen  # the relay does see plaintext
    assert len(encrypted.seen) > 1000
    assert TOKEN.encode() not in encrypted.seen and MARKER.encode() not in encrypted.seen
    assert b"panda_joint" not in encrypted.seen  # nor the reply


async def test_plaintext_client_times_out_against_a_curve_server_which_keeps_serving(curve_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(curve_server.endpoint, timeout_ms=800) as client:
        with pytest.raises(PlannerTimeoutError):
            await client.ping()
    async with AsyncPlannerClient(curve_server.endpoint, server_public_key=SERVER_PUBLIC) as client:
        assert (await client.ping())["status"] == "ok"


async def test_wrong_server_key_times_out_cleanly(curve_server) -> None:  # noqa: ANN001
    other_public, _ = zmq.curve_keypair()
    async with AsyncPlannerClient(curve_server.endpoint, timeout_ms=800, server_public_key=other_public) as client:
        with pytest.raises(PlannerTimeoutError):
            await client.ping()
        with pytest.raises(PlannerTimeoutError):  # the Lazy Pirate reconnect fails the same way
            await client.ping()
    async with AsyncPlannerClient(curve_server.endpoint, server_public_key=SERVER_PUBLIC) as client:
        assert (await client.ping())["status"] == "ok"


async def test_curve_client_cannot_talk_to_a_plaintext_server(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(plansidecar_server.endpoint, timeout_ms=800, server_public_key=SERVER_PUBLIC) as c:
        with pytest.raises(PlannerTimeoutError):
            await c.ping()


def test_a_given_client_keypair_is_used(curve_server) -> None:  # noqa: ANN001
    public, secret = zmq.curve_keypair()
    with PlannerClient(curve_server.endpoint, server_public_key=SERVER_PUBLIC, client_keypair=(public, secret)) as c:
        assert c.ping()["status"] == "ok"


def test_policy_takes_the_server_key(curve_server) -> None:  # noqa: ANN001
    policy = PlannerPolicy(port=curve_server.port, server_public_key=SERVER_PUBLIC)
    try:
        actions = policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.2})
    finally:
        policy.close()
    assert actions[-1]["panda_joint1"] == pytest.approx(0.2, abs=1e-3)


@pytest.mark.parametrize("kwargs, words", [
    ({"server_public_key": "too-short"}, "server_public_key"),
    ({"server_public_key": SERVER_PUBLIC[:-1] + "\""}, "server_public_key"),
    ({"server_public_key": 12345}, "server_public_key"),
    ({"client_keypair": zmq.curve_keypair()}, "needs server_public_key"),
    ({"server_public_key": SERVER_PUBLIC, "client_keypair": (SERVER_PUBLIC, SERVER_SECRET[::-1])}, "client_keypair"),
    ({"server_public_key": SERVER_PUBLIC, "client_keypair": (zmq.curve_keypair()[0], SERVER_SECRET)},
     "does not belong"),
])
def test_bad_keys_are_refused_when_the_client_is_made(kwargs, words: str) -> None:  # noqa: ANN001
    with pytest.raises(ValueError, match=words) as caught:
        AsyncPlannerClient(**kwargs)
    assert SERVER_SECRET not in str(caught.value)


def test_the_secret_key_is_not_in_the_clients_repr() -> None:
    public, secret = zmq.curve_keypair()
    client = AsyncPlannerClient(server_public_key=SERVER_PUBLIC, client_keypair=(public, secret))
    try:
        assert secret.decode() not in repr(client) and client.encrypted
    finally:
        client.close()

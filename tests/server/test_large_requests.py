"""Large bodies are decoded off the event loop: a peer sending megabytes (before any token is
checked) cannot stall ping or other clients, and a flood of them is answered -- once each,
with its own request_id -- instead of queueing without bound."""

from __future__ import annotations

import time

import msgpack
from server_peers import Peer, error_code

from plansidecar.service.server.offload import MAX_WAITING


def heavy_body(request_id: str, triangles: int) -> bytes:
    """A plan whose mesh has too many triangles: seconds of decoding, then invalid_request."""
    mesh = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2]] * triangles}
    return msgpack.packb({"endpoint": "plan", "request_id": request_id, "data": {
        "target_joints": {"panda_joint1": 0.1},
        "world_update": {"collision_objects": [{"id": "m", "meshes": [mesh]}]}}}, use_bin_type=True)


def heavy_ping(request_id: str) -> bytes:
    """A ping carrying a 4 MB payload: ~1.5 s of decoding, then answered on the spot."""
    return msgpack.packb({"endpoint": "ping", "request_id": request_id, "data": {"x": [[0, 1, 2]] * 1_000_000}},
                         use_bin_type=True)


def drain(peer: Peer) -> list[dict]:
    replies = []
    while peer.socket.poll(0):
        replies.append(msgpack.unpackb(peer.socket.recv_multipart()[-1]))
    return replies


def test_ping_is_answered_while_large_bodies_are_being_decoded(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as heavy, Peer(plansidecar_server.endpoint) as prober:
        for i in range(3):
            heavy.send(heavy_ping(f"heavy{i}"))
        time.sleep(0.2)  # the first is being decoded (~1.5 s) when the probe arrives
        assert prober.call({"endpoint": "ping", "request_id": "probe"})["request_id"] == "probe"
        assert drain(heavy) == [], "the probe waited for a large body to be decoded"
        late = [heavy.receive(60_000) for _ in range(3)]
    assert sorted(r["request_id"] for r in late) == ["heavy0", "heavy1", "heavy2"]
    assert all(r["status"] == "ok" for r in late)


def test_a_flood_of_large_bodies_gets_one_reply_each_with_its_own_request_id(plansidecar_server) -> None:
    count = 4 * MAX_WAITING
    with Peer(plansidecar_server.endpoint) as flood:
        for i in range(count):
            flood.send(heavy_body(f"flood{i}", 250_000))
        replies = [flood.receive(60_000) for _ in range(count)]
        time.sleep(0.2)
        assert drain(flood) == []
    assert sorted(r["request_id"] for r in replies) == sorted(f"flood{i}" for i in range(count))
    refused = [r for r in replies if "error" in r]
    assert refused and all(error_code(r) == "overloaded" for r in refused)
    assert all(r["success"] is False for r in replies if "error" not in r)
    assert plansidecar_server.ping()["status"] == "ok"

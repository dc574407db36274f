"""Both peer kinds on one ROUTER socket get their replies back in the envelope they sent."""

from __future__ import annotations

import zmq
from server_peers import Peer, packed, unpacked

PING = {"endpoint": "ping", "data": {}}


def test_req_peer_gets_its_reply(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint, zmq.REQ) as peer:
        reply = peer.call({**PING, "request_id": 7})
        assert reply["status"] == "ok" and reply["request_id"] == 7
        # A REQ socket only sends again after a reply arrived in the right envelope.
        assert peer.call({**PING, "request_id": "second"})["request_id"] == "second"


def test_dealer_peer_with_delimiter_gets_delimiter_back(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as peer:
        peer.send({**PING, "request_id": "with"}, delimiter=True)
        frames = peer.receive_frames()
        assert frames[0] == b"" and len(frames) == 2
        assert unpacked(frames[1])["request_id"] == "with"


def test_dealer_peer_without_delimiter_gets_bare_body(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as peer:
        peer.send({**PING, "request_id": "bare"}, delimiter=False)
        frames = peer.receive_frames()
        assert len(frames) == 1
        assert unpacked(frames[0])["request_id"] == "bare"


def test_request_without_id_gets_reply_without_id(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as peer:
        assert "request_id" not in peer.call(PING)


def test_concurrent_requests_on_one_dealer_each_get_their_own_id(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as peer:
        ids = [f"r{i}" for i in range(20)] + list(range(20))
        for rid in ids:
            peer.send({"endpoint": "ping" if isinstance(rid, int) else "reset", "request_id": rid})
        replies = [peer.receive() for _ in ids]
        assert sorted(map(str, (r["request_id"] for r in replies))) == sorted(map(str, ids))
        assert all(r["status"] == "ok" for r in replies)


def test_ping_reports_the_robot_and_the_pool(plansidecar_server) -> None:
    reply = plansidecar_server.ping()
    assert reply["robot"] == "panda"
    assert reply["default_group"] in reply["groups"]
    assert reply["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert reply["workers"] == {"alive": 2, "total": 2}
    assert reply["queued"] == 0 and reply["in_flight"] >= 0
    assert reply["uptime_s"] > 0 and isinstance(reply["version"], str)


def test_error_replies_echo_the_request_id(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as peer:
        reply = peer.call(packed({"endpoint": "teleport", "request_id": 99}))
        assert reply["request_id"] == 99 and reply["error"].startswith("unknown_endpoint")


def test_a_burst_larger_than_one_receive_batch_is_answered_whole(plansidecar_server) -> None:
    # The server reads its socket in batches (server.RECEIVE_BATCH) off an edge-triggered
    # ZMQ_FD: messages left after a batch, and those that arrive while replies go out, must
    # still be read although the descriptor never signals for them again.
    from plansidecar.service.server.server import RECEIVE_BATCH

    per_peer = 2 * RECEIVE_BATCH + 7
    peers = [Peer(plansidecar_server.endpoint) for _ in range(3)]
    try:
        for p, peer in enumerate(peers):
            for i in range(per_peer):
                peer.send({"endpoint": "ping" if i % 2 else "reset", "request_id": f"{p}-{i}"})
        for p, peer in enumerate(peers):
            replies = [peer.receive(timeout_ms=20_000) for _ in range(per_peer)]
            assert sorted(r["request_id"] for r in replies) == sorted(f"{p}-{i}" for i in range(per_peer))
            assert all(r["status"] == "ok" for r in replies)
    finally:
        for peer in peers:
            peer.close()

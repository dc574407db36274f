"""One structured log line per request, whatever the request was (issue 2)."""

from __future__ import annotations

import re

from server_peers import Peer
from slow_plans import quick_goal


def test_every_request_leaves_exactly_one_log_line_with_endpoint_code_and_duration(server_factory) -> None:
    server = server_factory("--workers", "1")
    with Peer(server.endpoint) as peer:
        peer.call({"endpoint": "ping", "request_id": "p1"})
        assert peer.call({"endpoint": "plan", "request_id": "q1", "data": quick_goal()}, 60_000)["success"]
        peer.send_frames([b"", b"\xc1 not msgpack"])
        peer.receive_frames()
        peer.call({"endpoint": "fly", "request_id": "u1"})
    server.stop()
    lines = [line for line in server.output()[1].splitlines() if " plansidecar.request request " in line]
    lines = lines[next(i for i, line in enumerate(lines) if "rid=p1" in line):]  # after the fixture's pings
    assert len(lines) == 4, lines
    ping, plan, garbage, unknown = lines
    assert "endpoint=ping" in ping and "code=ok" in ping and "rid=p1" in ping
    assert "endpoint=plan" in plan and "code=success" in plan and "rid=q1" in plan
    assert "code=malformed" in garbage
    assert "code=unknown_endpoint" in unknown and "rid=u1" in unknown
    assert all(re.search(r"total_ms=[0-9.]+", line) for line in lines)

"""Replies a plansidecar server never sends, from a scripted loopback peer: the client must say so."""

from __future__ import annotations

import asyncio

import pytest
from client_peers import ScriptedPeer, echoing, packed

from plansidecar.client import AsyncPlannerClient, PlannerConnectionError, PlannerTimeoutError


async def ping_through(reply) -> PlannerConnectionError:  # noqa: ANN001 - a client_peers.Reply
    with ScriptedPeer(reply) as peer:
        async with AsyncPlannerClient(peer.endpoint, timeout_ms=3000) as client:
            with pytest.raises(PlannerConnectionError) as caught:
                await client.ping()
    return caught.value


async def test_a_reply_that_is_not_msgpack_raises_connection_error() -> None:
    error = await ping_through(lambda request: b"HTTP/1.1 400 Bad Request\r\n")
    assert isinstance(error, ConnectionError)
    assert "not one msgpack value" in str(error) and "HTTP/1.1" in str(error)


async def test_a_reply_that_is_not_a_map_raises_connection_error() -> None:
    error = await ping_through(lambda request: packed([1, 2, 3]))
    assert "expected a msgpack map, got list" in str(error)


async def test_a_reply_without_request_id_raises_connection_error() -> None:
    error = await ping_through(lambda request: packed({"status": "ok"}))
    assert "request_id" in str(error)


async def test_a_plan_reply_of_the_wrong_shape_raises_connection_error() -> None:
    with ScriptedPeer(echoing({"success": True, "trajectory": "lots"})) as peer:
        async with AsyncPlannerClient(peer.endpoint, timeout_ms=3000) as client:
            with pytest.raises(PlannerConnectionError, match="trajectory"):
                await client.plan([0.0] * 7, "arm", target_joints={"panda_joint1": 0.1})


async def test_an_unreadable_reply_fails_every_call_waiting_on_that_socket_and_the_next_call_works() -> None:
    answered = []

    def reply(request: dict) -> bytes | None:
        answered.append(request["request_id"])
        if len(answered) < 3:
            return None  # hold the first two calls
        if len(answered) == 3:
            return b"\xc1garbage"
        return packed({"status": "ok", "request_id": request["request_id"]})

    with ScriptedPeer(reply) as peer:
        async with AsyncPlannerClient(peer.endpoint, timeout_ms=3000) as client:
            held = [asyncio.ensure_future(client.ping()) for _ in range(2)]
            while len(answered) < 2:
                await asyncio.sleep(0.01)
            results = await asyncio.gather(client.ping(), *held, return_exceptions=True)
            assert all(isinstance(r, PlannerConnectionError) for r in results)
            assert (await client.ping())["status"] == "ok"


async def test_a_silent_peer_gives_a_timeout_error() -> None:
    with ScriptedPeer(lambda request: None) as peer:
        async with AsyncPlannerClient(peer.endpoint, timeout_ms=150) as client:
            with pytest.raises(TimeoutError) as caught:
                await client.ping()
    assert isinstance(caught.value, PlannerTimeoutError)
    assert "150 ms" in str(caught.value)


async def test_requests_carry_the_req_style_empty_delimiter() -> None:
    with ScriptedPeer(echoing({"status": "ok"})) as peer:
        async with AsyncPlannerClient(peer.endpoint, timeout_ms=3000) as client:
            await client.ping()
    assert peer.envelopes == [[b""]]


async def test_replies_may_come_without_the_empty_delimiter_frame() -> None:
    with ScriptedPeer(echoing({"status": "ok"}), delimiter=False) as peer:
        async with AsyncPlannerClient(peer.endpoint, timeout_ms=3000) as client:
            assert (await client.ping())["status"] == "ok"

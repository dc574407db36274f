"""Constructing, closing and re-using clients; none of this needs a planning server."""

from __future__ import annotations

import asyncio
import threading

import pytest
from client_peers import ScriptedPeer

from plansidecar.client import (
    AsyncPlannerClient,
    InvalidRequestError,
    PlannerClient,
    PlannerConnectionError,
)
from plansidecar.client.endpoints import check_endpoint, tcp_endpoint

DEAD = "tcp://127.0.0.1:1"  # nothing listens on port 1


@pytest.mark.parametrize("endpoint", ["127.0.0.1:5556", "http://host:5556", "tcp://host", "tcp://host:port",
                                      "tcp://a/b:5556", "tcp://host:70000", 5556])
def test_endpoints_that_are_not_tcp_host_port_are_refused(endpoint: object) -> None:
    with pytest.raises(ValueError):
        AsyncPlannerClient(endpoint)


def test_ipv6_hosts_are_bracketed_and_ipc_endpoints_accepted() -> None:
    assert tcp_endpoint("::1", 5556) == "tcp://[::1]:5556"
    assert check_endpoint("tcp://[::1]:5556") == "tcp://[::1]:5556"
    assert check_endpoint("ipc:///tmp/plansidecar.sock") == "ipc:///tmp/plansidecar.sock"


def test_endpoint_and_endpoints_together_are_refused() -> None:
    with pytest.raises(ValueError, match="not both"):
        AsyncPlannerClient("tcp://127.0.0.1:5000", endpoints=["tcp://127.0.0.1:5001"])
    with pytest.raises(ValueError, match="endpoints"):
        AsyncPlannerClient(endpoints=[])


async def test_close_never_blocks_and_fails_the_waiting_calls() -> None:
    client = AsyncPlannerClient(DEAD, timeout_ms=60_000)
    calls = [asyncio.ensure_future(client.ping()) for _ in range(3)]
    await asyncio.sleep(0.05)
    client.close()
    results = await asyncio.wait_for(asyncio.gather(*calls, return_exceptions=True), 1.0)
    assert all(isinstance(r, PlannerConnectionError) for r in results)


async def test_a_call_on_a_closed_client_is_a_connection_error() -> None:
    async with AsyncPlannerClient(DEAD) as client:
        pass
    assert client.closed
    with pytest.raises(PlannerConnectionError, match="closed"):
        await client.ping()


async def test_a_request_larger_than_max_request_bytes_is_refused_before_sending(recorder: ScriptedPeer) -> None:
    async with AsyncPlannerClient(recorder.endpoint, max_request_bytes=1000) as client:
        world = {"collision_objects": [{"id": f"b{i}", "primitives": [{"type": "sphere", "dimensions": [0.1]}]}
                                       for i in range(40)]}
        with pytest.raises(InvalidRequestError, match="max_request_bytes"):
            await client.plan([0.0] * 7, "arm", target_joints={"j": 0.0}, world_update=world)
    assert recorder.requests == []


def test_one_async_client_serves_successive_asyncio_run_calls(recorder: ScriptedPeer) -> None:
    client = AsyncPlannerClient(recorder.endpoint, timeout_ms=3000)
    try:
        assert asyncio.run(client.ping())["status"] == "ok"
        assert asyncio.run(client.ping())["status"] == "ok"
    finally:
        client.close()


def test_an_async_client_used_from_a_second_running_loop_says_so(recorder: ScriptedPeer) -> None:
    client = AsyncPlannerClient(recorder.endpoint, timeout_ms=3000)
    first_loop_busy = threading.Event()
    release = threading.Event()

    async def hold() -> None:
        await client.ping()
        first_loop_busy.set()
        while not release.is_set():
            await asyncio.sleep(0.01)

    holder = threading.Thread(target=asyncio.run, args=(hold(),))
    holder.start()
    try:
        assert first_loop_busy.wait(5)
        with pytest.raises(RuntimeError, match="another running event loop"):
            asyncio.run(client.ping())
    finally:
        release.set()
        holder.join(5)
        client.close()


def test_the_blocking_client_is_shared_safely_by_many_threads(recorder: ScriptedPeer) -> None:
    results: list[str] = []
    with PlannerClient(recorder.endpoint, timeout_ms=5000) as client:
        threads = [threading.Thread(target=lambda: results.append(client.ping()["status"])) for _ in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(10)
    assert results == ["ok"] * 8
    assert len({r["request_id"] for r in recorder.requests}) == 8


def test_closing_the_blocking_client_stops_its_helper_thread(recorder: ScriptedPeer) -> None:
    before = {t.ident for t in threading.enumerate()}
    client = PlannerClient(recorder.endpoint, timeout_ms=3000)
    client.ping()
    client.close()
    client.close()  # idempotent
    assert not [t for t in threading.enumerate() if t.ident not in before and t.name == "plansidecar-client"]
    with pytest.raises(PlannerConnectionError, match="closed"):
        client.ping()


async def test_a_value_msgpack_cannot_encode_is_refused_before_sending(recorder: ScriptedPeer) -> None:
    async with AsyncPlannerClient(recorder.endpoint) as client:
        with pytest.raises(InvalidRequestError, match="encode"):
            await client.request("ping", {"note": {1, 2}})
    assert recorder.requests == []

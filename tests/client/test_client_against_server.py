"""AsyncPlannerClient against a real plansidecar server (panda, 2 workers, loopback)."""

from __future__ import annotations

import asyncio

import pytest
from panda_states import READY

from plansidecar.client import (
    AsyncPlannerClient,
    PlannerTimeoutError,
    PlanningError,
    PlanResult,
    ServerError,
)

POST = {"collision_objects": [{"id": "post", "primitives": [{"type": "box", "dimensions": [0.12, 0.12, 0.12]}],
                               "pose": {"position": [0.22, 0.22, 0.6]}}]}
"""A box in the straight path of joint1 0 -> 1.57 from READY: planning must go around it."""


def slow_plan(client: AsyncPlannerClient, seconds: float, **kwargs: object):  # noqa: ANN201 - a coroutine
    """A plan that keeps a worker busy for about ``seconds``: RRT* refines until its budget ends."""
    return client.plan(READY, "arm", target_joints={"panda_joint1": 1.57}, world_update=POST, scene="client_post",
                       planner_id="RRTstar", allowed_planning_time=seconds, raise_on_failure=False, **kwargs)


def last_joint1(result: PlanResult) -> float:
    return result.trajectory[-1][1 + result.joint_names.index("panda_joint1")]


async def test_ping_returns_the_servers_health_map(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(plansidecar_server.endpoint) as client:
        health = await client.ping()
    assert health["status"] == "ok" and health["robot"] == "panda"


async def test_plan_returns_typed_rows_joint_names_and_timings(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(plansidecar_server.endpoint) as client:
        result = await client.plan(READY, "arm", target_joints={"panda_joint1": 0.6})
    assert result.success and result.code == "success"
    assert result.joint_names[0] == "panda_joint1" and len(result.joint_names) == 7
    assert all(len(row) == 8 for row in result.trajectory)
    assert result.times_s[0] == 0.0 and result.times_s == sorted(set(result.times_s))
    assert result.positions[0] == pytest.approx(READY)
    assert last_joint1(result) == pytest.approx(0.6, abs=1e-3)
    assert result.planning_time_s is not None and result.timings


async def test_a_plan_with_the_seed_a_result_reports_repeats_that_result(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(plansidecar_server.endpoint) as client:
        first = await client.plan(READY, "arm", target_joints={"panda_joint1": 1.57}, world_update=POST,
                                  scene="client_seed")
        assert isinstance(first.seed, int)
        again = await client.plan(READY, "arm", target_joints={"panda_joint1": 1.57}, scene="client_seed",
                                  seed=first.seed)
    assert again.seed == first.seed and again.trajectory == first.trajectory
    assert PlanResult.from_reply({"success": False, "seed": True}).seed is None  # not an int seed


async def test_a_failed_plan_raises_planning_error_with_its_status_code(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(plansidecar_server.endpoint) as client:
        with pytest.raises(PlanningError) as caught:
            await client.plan(READY, "arm", target_joints={"panda_joint1": 5.0})
        assert caught.value.code == "goal_out_of_bounds" and isinstance(caught.value, RuntimeError)
        result = await client.plan(READY, "arm", target_joints={"panda_joint1": 5.0}, raise_on_failure=False)
    assert not result.success and result.code == "goal_out_of_bounds" and result.trajectory == []


async def test_an_error_reply_raises_server_error_with_its_code(shared_server) -> None:  # noqa: ANN001
    server = shared_server("--workers", "1", token="client-test-token")
    async with AsyncPlannerClient(server.endpoint, api_token="wrong") as client:
        with pytest.raises(ServerError) as caught:
            await client.ping()
    assert caught.value.code == "unauthorized" and isinstance(caught.value, RuntimeError)
    async with AsyncPlannerClient(server.endpoint, api_token="client-test-token") as client:
        assert (await client.ping())["status"] == "ok"


async def test_concurrent_plans_on_one_client_each_get_their_own_reply(plansidecar_server) -> None:  # noqa: ANN001
    targets = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2]
    async with AsyncPlannerClient(plansidecar_server.endpoint) as client:
        results = await asyncio.gather(*(client.plan(READY, "arm", target_joints={"panda_joint1": t})
                                         for t in targets))
    assert [round(last_joint1(r), 3) for r in results] == targets


async def test_a_ping_is_not_held_up_by_a_slow_plan_on_the_same_client(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(plansidecar_server.endpoint) as client:
        plan = asyncio.ensure_future(slow_plan(client, 3.0))
        await asyncio.sleep(0.2)
        assert (await client.ping())["status"] == "ok"
        assert not plan.done()
        await plan


async def test_a_timed_out_call_raises_and_the_next_call_on_the_client_succeeds(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(plansidecar_server.endpoint, timeout_ms=300) as client:
        with pytest.raises(TimeoutError) as caught:
            await slow_plan(client, 2.0)
        assert isinstance(caught.value, PlannerTimeoutError)
        result = await client.plan(READY, "arm", target_joints={"panda_joint1": 0.3}, timeout_ms=15_000)
    assert result.success and last_joint1(result) == pytest.approx(0.3, abs=1e-3)


async def test_a_late_reply_is_dropped_and_never_reaches_another_call(shared_server) -> None:  # noqa: ANN001
    # One worker: the queued plan is answered strictly after the slow one, so the slow plan's
    # late reply arrives on the retired socket while the queued call still waits there.
    server = shared_server("--workers", "1")
    async with AsyncPlannerClient(server.endpoint, timeout_ms=20_000) as client:
        slow = asyncio.ensure_future(slow_plan(client, 1.5, timeout_ms=400))
        await asyncio.sleep(0.1)
        queued = asyncio.ensure_future(client.plan(READY, "arm", target_joints={"panda_joint1": 0.7}))
        with pytest.raises(PlannerTimeoutError):
            await slow
        health = await client.ping()  # on a fresh socket, while the slow plan's reply is pending
        result = await queued
        assert health["status"] == "ok" and "trajectory" not in health
        assert result.success and last_joint1(result) == pytest.approx(0.7, abs=1e-3)
        assert client.late_replies == 1
        assert client.in_flight == 0


async def test_endpoints_spread_calls_over_several_servers(plansidecar_server, shared_server) -> None:  # noqa: ANN001
    other = shared_server("--workers", "1")
    before = [(await _requests(s.endpoint)) for s in (plansidecar_server, other)]
    async with AsyncPlannerClient(endpoints=[plansidecar_server.endpoint, other.endpoint]) as client:
        await client.ping()  # both connections up before the round-robin counts
        await asyncio.sleep(0.2)
        await asyncio.gather(*(client.ping() for _ in range(10)))
    after = [(await _requests(s.endpoint)) for s in (plansidecar_server, other)]
    assert all(a - b >= 3 for a, b in zip(after, before, strict=True))


async def test_a_dead_endpoint_among_several_gets_no_calls(plansidecar_server) -> None:  # noqa: ANN001
    async with AsyncPlannerClient(endpoints=["tcp://127.0.0.1:1", plansidecar_server.endpoint],
                                  timeout_ms=5000) as client:
        replies = await asyncio.gather(*(client.ping() for _ in range(6)))
    assert all(r["status"] == "ok" for r in replies)


async def _requests(endpoint: str) -> int:
    async with AsyncPlannerClient(endpoint) as probe:
        return int((await probe.ping())["requests"])

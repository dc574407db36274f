"""Busy workers, a full queue, a killed worker, a vanished client and SIGTERM: every request
still gets exactly one reply and the server keeps serving (issues 2 and 7)."""

from __future__ import annotations

import os
import signal

import pytest
import zmq
from server_peers import Peer, error_code, status_code, wait_until
from slow_plans import caged_goal, quick_goal


def running(server, n: int) -> bool:
    return server.ping()["in_flight"] == n


def test_ping_answers_while_a_plan_occupies_every_worker(plansidecar_server) -> None:
    server = plansidecar_server
    total = server.ping()["workers"]["total"]
    with Peer(server.endpoint) as peer:
        for i in range(total):
            peer.send({"endpoint": "plan", "request_id": i, "data": caged_goal(2.0, scene=f"busy{i}")})
        wait_until(lambda: running(server, total), what="every worker planning")
        reply = server.ping()
        assert reply["status"] == "ok" and reply["in_flight"] == total
        assert reply["workers"] == {"alive": total, "total": total}
        answers = sorted((peer.receive(30_000) for _ in range(total)), key=lambda r: r["request_id"])
    assert [a["request_id"] for a in answers] == list(range(total))
    assert all(status_code(a) == "timed_out" and a["success"] is False for a in answers)


@pytest.fixture
def one_worker(shared_server):
    """One worker and one queue slot, shared by the tests below (each leaves it idle)."""
    server = shared_server("--workers", "1", "--max-queue", "1")
    wait_until(lambda: (lambda p: p["in_flight"] == 0 and p["workers"]["alive"] == 1)(server.ping()))
    return server


def test_plans_beyond_the_queue_are_refused_overloaded_at_once(one_worker) -> None:
    with Peer(one_worker.endpoint) as peer:
        peer.send({"endpoint": "plan", "request_id": "running", "data": caged_goal(1.0)})
        wait_until(lambda: running(one_worker, 1))
        peer.send({"endpoint": "plan", "request_id": "queued", "data": quick_goal()})
        wait_until(lambda: one_worker.ping()["queued"] == 1)
        peer.send({"endpoint": "plan", "request_id": "refused", "data": quick_goal()})
        first = peer.receive()
        assert first["request_id"] == "refused" and error_code(first) == "overloaded"
        later = {r["request_id"]: r for r in (peer.receive(30_000), peer.receive(30_000))}
    assert status_code(later["running"]) == "timed_out"
    assert later["queued"]["success"] is True
    assert one_worker.request({"endpoint": "plan", "data": quick_goal()})["success"] is True


def test_worker_killed_mid_plan_answers_worker_died_and_the_queue_proceeds(one_worker) -> None:
    (worker,) = one_worker.worker_pids()
    with Peer(one_worker.endpoint) as peer:
        peer.send({"endpoint": "plan", "request_id": "victim", "data": caged_goal(5.0)})
        wait_until(lambda: running(one_worker, 1))
        peer.send({"endpoint": "plan", "request_id": "next", "data": quick_goal()})
        wait_until(lambda: one_worker.ping()["queued"] == 1)
        os.kill(worker, signal.SIGKILL)
        victim = peer.receive()
        assert victim == {"error": "internal_error:worker_died", "request_id": "victim"}
        after = peer.receive(60_000)  # waits for the replacement worker to load the robot
        assert after["request_id"] == "next" and after["success"] is True
    assert one_worker.ping()["workers"] == {"alive": 1, "total": 1}
    assert worker not in one_worker.worker_pids()


def test_client_that_vanishes_mid_plan_leaves_nothing_behind(one_worker) -> None:
    peer = Peer(one_worker.endpoint)
    peer.send({"endpoint": "plan", "data": caged_goal(0.5)})
    wait_until(lambda: running(one_worker, 1))
    peer.close()
    wait_until(lambda: (lambda p: p["in_flight"] == 0 and p["queued"] == 0)(one_worker.ping()))
    assert one_worker.request({"endpoint": "plan", "data": quick_goal()})["success"] is True


def test_sigterm_answers_the_plan_in_flight_then_exits_0(server_factory) -> None:
    server = server_factory("--workers", "1")
    with Peer(server.endpoint, zmq.REQ) as planner:
        planner.send({"endpoint": "plan", "request_id": "in-flight", "data": caged_goal(1.5)})
        wait_until(lambda: running(server, 1))
        server.process.send_signal(signal.SIGTERM)
        wait_until(lambda: "error" in server.request({"endpoint": "ping"}), what="shutting_down replies")
        assert error_code(server.request({"endpoint": "plan", "data": quick_goal()})) == "shutting_down"
        reply = planner.receive(30_000)
    assert reply["request_id"] == "in-flight" and status_code(reply) == "timed_out"
    assert server.process.wait(30) == 0
    assert "nanobind" not in server.output()[1]


def test_hung_worker_is_answered_timed_out_at_the_deadline_and_replaced(server_factory) -> None:
    server = server_factory("--workers", "1", "--deadline-margin", "0.5")
    (worker,) = server.worker_pids()
    with Peer(server.endpoint) as peer:
        peer.send({"endpoint": "plan", "request_id": "hung", "data": caged_goal(1.0)})
        wait_until(lambda: running(server, 1))
        os.kill(worker, signal.SIGSTOP)  # it can no longer answer, however long we wait
        reply = peer.receive(30_000)
    assert reply["request_id"] == "hung" and status_code(reply) == "timed_out" and "replaced" in reply["status"]
    assert server.request({"endpoint": "plan", "data": quick_goal()}, timeout_ms=60_000)["success"] is True
    assert worker not in server.worker_pids()


def test_second_sigterm_forces_exit_and_still_answers_the_plan_in_flight(server_factory) -> None:
    server = server_factory("--workers", "1")
    with Peer(server.endpoint, zmq.REQ) as planner:
        planner.send({"endpoint": "plan", "request_id": "cut", "data": caged_goal(10.0)})
        wait_until(lambda: running(server, 1))
        server.process.send_signal(signal.SIGTERM)
        wait_until(lambda: "error" in server.request({"endpoint": "ping"}), what="shutting_down replies")
        server.process.send_signal(signal.SIGTERM)
        reply = planner.receive(5_000)
    assert reply == {"error": "shutting_down:server stopped before the plan finished", "request_id": "cut"}
    assert server.process.wait(10) == 1

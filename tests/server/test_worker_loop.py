"""A worker answers each job before it frees what the job evicted, error or not.

The worker's loop (``worker_main._serve``) runs in a thread here with a real pipe and a real
planning core; the spy only records the order of the core's calls and the pipe's sends.
"""

from __future__ import annotations

import threading
from multiprocessing import Pipe
from typing import Any

import pytest
from panda_states import READY

import plansidecar.service.planning as planning
from plansidecar.protocol import parse_plan
from plansidecar.service.planning import PlanJob, RobotSpec
from plansidecar.service.scenes import SceneSnapshot
from plansidecar.service.server import worker_main


class Recorder:
    """A core or a pipe end, passed through, with each call it sees appended to ``events``."""

    def __init__(self, inner: Any, events: list[str], watched: dict[str, Any]) -> None:
        self._inner, self._events, self._watched = inner, events, watched

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._inner, name)
        label = self._watched.get(name)
        if label is None:
            return value

        def call(*args: Any) -> Any:
            self._events.append(label(*args) if callable(label) else label)
            return value(*args)
        return call


@pytest.fixture(scope="module")
def real_core():
    return planning.load_core(RobotSpec("panda"))


def _run_worker(core, jobs: list[Any], monkeypatch, linger_s: float = 0.0) -> tuple[list[str], list[tuple]]:
    events: list[str] = []
    spy = Recorder(core, events, {"plan": "plan", "release": "release", "reset": "reset"})
    monkeypatch.setattr(planning, "load_core", lambda spec: spy)
    server_end, worker_end = Pipe()
    pipe = Recorder(worker_end, events, {"send": lambda message: f"send {message[0]}"})
    thread = threading.Thread(target=worker_main._serve, args=(pipe, RobotSpec("panda"), 0, linger_s), daemon=True)
    thread.start()
    answers = [server_end.recv()]
    for job_id, job in enumerate(jobs):
        server_end.send(("plan", job_id, 1, job))
        answers.append(server_end.recv())
    server_end.send(("stop",))
    thread.join(timeout=30)
    assert not thread.is_alive()
    return events, answers


def _job(seed: int) -> PlanJob:
    request = parse_plan({"joint_state": READY, "target_joints": {"panda_joint1": 0.3 * seed}})
    return PlanJob(request, SceneSnapshot(f"scene-{seed}", 0), None, seed, 2.0)


def test_each_reply_is_sent_before_the_core_frees_anything(real_core, monkeypatch) -> None:
    events, answers = _run_worker(real_core, [_job(1), _job(2), _job(3)], monkeypatch)
    assert [a[0] for a in answers] == ["ready", "done", "done", "done"]
    assert all(a[2]["success"] for a in answers[1:])
    assert events == ["send ready", *["plan", "send done", "release"] * 3]


def test_a_job_that_raises_is_answered_and_then_released(real_core, monkeypatch) -> None:
    events, answers = _run_worker(real_core, [None, _job(1)], monkeypatch)
    assert answers[1][:2] == ("error", 0) and answers[2][0] == "done"  # the worker kept serving
    assert events == ["send ready", "plan", "send error", "release", "plan", "send done", "release"]


def test_a_lingering_worker_takes_its_next_job_and_its_stop_while_it_polls(real_core, monkeypatch) -> None:
    # a linger far longer than the exchange: every job and the stop arrive while it polls
    events, answers = _run_worker(real_core, [_job(1), _job(2)], monkeypatch, linger_s=5.0)
    assert [a[0] for a in answers] == ["ready", "done", "done"]
    assert events == ["send ready", *["plan", "send done", "release"] * 2]

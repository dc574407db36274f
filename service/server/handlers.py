"""What each endpoint does once a request is decoded and authorized.

``ping`` and ``reset`` are answered on the event loop from the server's own state. ``plan``
is validated here (so a bad request never costs a worker), its world update is applied to the
named scene all or nothing, and the job goes to the pool with the scene snapshot, the last
known robot state and the seed (the request's own, or this episode's next one).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import metadata
from typing import Any

from plansidecar.protocol import (
    ErrorCode,
    PlanStatus,
    ProtocolError,
    code_of,
    error_reply,
    parse_plan,
    parse_seed,
    plan_failure,
)

from ..planning.api import PlanJob, RobotInfo
from ..scenes import SceneStore
from .config import ServerConfig
from .episode import Episode
from .offload import Offload
from .state import ServerState
from .workers import PoolClosed, PoolOverloaded, WorkerPool


def package_version() -> str:
    try:
        return metadata.version("plansidecar")
    except metadata.PackageNotFoundError:
        return "unknown"


@dataclass(slots=True)
class Answer:
    reply: dict[str, Any]
    facts: dict[str, Any] = field(default_factory=dict)
    """Extra fields for the request's log line (timings, worker, planner)."""
    body: bytes | None = None
    """The packed reply when a worker packed it; ``reply`` then holds only its summary."""


class Handlers:
    def __init__(self, config: ServerConfig, pool: WorkerPool, info: RobotInfo, state: ServerState) -> None:
        self._config = config
        self._pool = pool
        self._info = info
        self._state = state
        self._version = package_version()
        self.scenes = SceneStore((*info.link_names, info.base_link))
        self.episode = Episode(info)

    def ping(self) -> Answer:
        info = self._info
        default = info.group(None)
        return Answer({
            "status": "ok",
            "version": self._version,
            "robot": info.name,
            "base_link": info.base_link,
            "groups": [g.name for g in info.groups],
            "default_group": info.default_group,
            "joint_names": list(default.joint_names) if default else list(info.joint_names),
            "workers": {"alive": self._pool.alive, "total": self._pool.size},
            "in_flight": self._pool.running,
            "queued": self._pool.queued,
            "uptime_s": round(self._state.uptime_s, 3),
            "scenes": len(self.scenes),
            "requests": self._state.requests,
        })

    def reset(self, data: Mapping[str, Any]) -> Answer:
        try:
            seed = parse_seed(data)
        except ProtocolError as exc:
            return Answer(error_reply(exc.code, exc.detail))
        self.episode.reset(seed)
        return Answer({"status": "ok"}, {"seeded": seed is not None, "epoch": self.episode.epoch})

    async def plan(self, data: Mapping[str, Any], offload: Offload | None = None) -> Answer:
        """``offload``: validate on its helper thread (a large request must not stall the loop)."""
        try:
            request = await offload.run(parse_plan, data) if offload is not None else parse_plan(data)
        except ProtocolError as exc:
            return Answer(plan_failure(exc.code, exc.detail))
        group = self._info.group(request.planning_group)
        if group is None:
            names = ", ".join(g.name for g in self._info.groups)
            return Answer(plan_failure(PlanStatus.UNKNOWN_PLANNING_GROUP,
                                       f"{request.planning_group!r}; this robot has {names}"))
        if not self._pool.accepting():
            # Refused before the world update, so a refused request changes nothing.
            return Answer(self._overloaded())
        try:
            scene = (self.scenes.update(request.scene, request.world_update) if request.world_update
                     else self.scenes.get(request.scene))
        except ProtocolError as exc:
            return Answer(plan_failure(exc.code, exc.detail))
        known = self.episode.observe_request(request.scene, group.name, request.joint_state)
        start_state = self.episode.robot_state(request.scene) if known else None
        budget_s = self._config.budget_s(request.allowed_planning_time)
        epoch = self.episode.epoch
        # The scene now holds the update; the worker needs it only once (half the pickled job).
        planned = replace(request, world_update=None) if request.world_update else request
        seed = request.seed if request.seed is not None else self.episode.next_seed()
        job = PlanJob(planned, scene, start_state, seed, budget_s)
        try:
            future = self._pool.submit(job, epoch, budget_s + self._config.deadline_margin_s)
        except PoolOverloaded as exc:
            return Answer(error_reply(ErrorCode.OVERLOADED, str(exc)))
        except PoolClosed:
            return Answer(error_reply(ErrorCode.SHUTTING_DOWN))
        result = await future
        if result.reply.get("success"):
            self.episode.observe_end(request.scene, epoch, result.end_state)
        facts: dict[str, Any] = {
            "group": group.name, "scene": request.scene, "planner": request.planner_id,
            "budget_s": budget_s, "queue_ms": 1000 * result.queue_s, "run_ms": 1000 * result.run_s,
            "worker": result.worker,
        }
        facts.update({f"core_{k}": v for k, v in result.log.items() if isinstance(v, int | float | str | bool)})
        return Answer(result.reply, facts, result.body)

    def _overloaded(self) -> dict[str, Any]:
        if self._pool.stopping:
            return error_reply(ErrorCode.SHUTTING_DOWN)
        return error_reply(ErrorCode.OVERLOADED,
                           f"{self._pool.queued} plans queued for {self._pool.size} workers")


def reply_code(reply: Mapping[str, Any]) -> str:
    """The code a reply carries, for logs and counters."""
    if "error" in reply:
        return code_of(str(reply["error"]))
    return code_of(str(reply.get("status", "ok")))

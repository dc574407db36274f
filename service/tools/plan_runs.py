"""Running one ``plan`` request: in this process on the planning core, or on a running server.

Both paths return the reply map exactly as the server would send it, so the trajectory file
and the summary do not care which one ran.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..planning.api import RobotInfo, RobotSpec
from .progress import Progress
from .robot_spec import spec_label

DEFAULT_PLANNING_TIME_S = 5.0
"""The server's default budget for a request without allowed_planning_time."""

REPLY_MARGIN_S = 10.0
"""Waited beyond the planning budget for a remote reply (setup, time parameterization, queue)."""


class PlanRunError(RuntimeError):
    """The plan could not be run at all (no robot, no server, refused); one line for the user."""


@dataclass(slots=True)
class PlanRun:
    reply: dict[str, Any]
    info: RobotInfo | None
    """The robot the plan was made for, when known here (always in process)."""
    spec: RobotSpec | None
    where: str
    """``in process`` or the server's endpoint."""
    group: str | None = None
    """The planning group asked for (None: the robot's default)."""


def in_process(spec: RobotSpec, data: dict[str, Any], seed: int) -> PlanRun:
    """Load the robot, apply the world to a fresh scene, and plan once (what one worker does)."""
    from plansidecar.protocol import PlanStatus, ProtocolError, parse_plan, plan_failure

    from ..planning import RobotSpecError, load_core
    from ..planning.api import PlanJob
    from ..scenes import SceneStore

    with Progress(f"loading robot {spec_label(spec)}"):
        try:
            core = load_core(spec)
        except RobotSpecError as exc:
            raise PlanRunError(str(exc)) from None
    info = core.info
    request = parse_plan(data)
    if info.group(request.planning_group) is None:
        names = ", ".join(g.name for g in info.groups)
        reply = plan_failure(PlanStatus.UNKNOWN_PLANNING_GROUP, f"{request.planning_group!r}; this robot has {names}")
        return PlanRun(reply, info, spec, "in process")
    scenes = SceneStore((*info.link_names, info.base_link))
    try:
        scene = scenes.update(request.scene, request.world_update) if request.world_update \
            else scenes.get(request.scene)
    except ProtocolError as exc:
        return PlanRun(plan_failure(exc.code, exc.detail), info, spec, "in process")
    budget_s = request.allowed_planning_time or DEFAULT_PLANNING_TIME_S
    job = PlanJob(request, scene, tuple(info.home), seed, budget_s)
    with Progress(f"planning (budget {budget_s:g} s)"):
        try:
            outcome = core.plan(job)
        except Exception as exc:  # noqa: BLE001 - the server answers internal_error here; so do we, in one line
            raise PlanRunError(f"internal_error in the planning core ({type(exc).__name__}: {exc}); "
                               "please report it with the command line") from None
    return PlanRun(dict(outcome.reply), info, spec, "in process")


def remote(endpoint: str, api_token: str | None, data: dict[str, Any], timeout_ms: int | None,
           expect_robot: str | None = None) -> tuple[PlanRun, dict[str, Any]]:
    """Ping, then plan on the server at ``endpoint``; returns the run and the ping reply.

    With ``expect_robot``, a server running another robot is refused before anything is planned.
    """
    from plansidecar.client import PlannerClient, PlannerTimeoutError, PlanSidecarError, ServerError

    budget_s = float(data.get("allowed_planning_time") or DEFAULT_PLANNING_TIME_S)
    plan_timeout_ms = timeout_ms or int(1000 * (budget_s + REPLY_MARGIN_S))
    ping_timeout_ms = min(timeout_ms or 5000, 5000)
    try:
        client = PlannerClient(endpoint, timeout_ms=plan_timeout_ms, api_token=api_token)
    except ValueError as exc:
        raise PlanRunError(str(exc)) from None
    try:
        with Progress(f"connecting to {endpoint}"):
            health = client.ping(timeout_ms=ping_timeout_ms)
        served = health.get("robot")
        if expect_robot and served and served != expect_robot:
            raise PlanRunError(f"the server at {endpoint} plans for {served!r}, not {expect_robot!r}")
        with Progress(f"planning on {endpoint} (budget {budget_s:g} s)"):
            reply = client.request("plan", data)
    except PlannerTimeoutError as exc:
        raise PlanRunError(f"no reply from {endpoint} within {exc.timeout_ms} ms; is `plansidecar serve` "
                           "running there?") from None
    except ServerError as exc:
        hint = " (pass --token or set PLANSIDECAR_API_TOKEN)" if exc.code == "unauthorized" else ""
        raise PlanRunError(f"server at {endpoint} refused: {exc.error}{hint}") from None
    except PlanSidecarError as exc:
        raise PlanRunError(f"{endpoint}: {exc}") from None
    finally:
        client.close()
    return PlanRun(dict(reply), None, None, endpoint), health

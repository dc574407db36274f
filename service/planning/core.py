"""The planning core a worker process runs: one robot, many plan jobs."""

from __future__ import annotations

from plansidecar.protocol import PlanStatus, plan_failure

from .api import PlanJob, PlanOutcome, RobotInfo, RobotSpec
from .model import Kinematics, load_kinematics


class Core:
    """Implements :class:`~.api.PlanningCore` for one loaded robot."""

    def __init__(self, kinematics: Kinematics) -> None:
        self.kinematics = kinematics
        self.info: RobotInfo = kinematics.info

    def plan(self, job: PlanJob) -> PlanOutcome:
        return PlanOutcome(plan_failure(PlanStatus.PLANNING_FAILED, "not_implemented"))

    def reset(self) -> None:
        pass


def load(spec: RobotSpec) -> Core:
    from .robots import resolve

    return Core(load_kinematics(resolve(spec)))

"""Helpers the planning tests share: robot specs, job building, an independent dense checker.

The dense checker shares no code with the core's checker: it loads the URDF's exact collision
meshes with Pinocchio, adds the test's boxes itself, checks every link pair that is neither
adjacent nor disabled, and samples straight segments between rows at 0.005 rad.
"""
from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from plansidecar.protocol import parse_plan, parse_world_update
from plansidecar.service.planning import PlanJob, RobotSpec
from plansidecar.service.scenes import SceneSnapshot, apply_update

DATA = Path(__file__).resolve().parents[1] / "data"
MBM_PANDA = RobotSpec(None, urdf=str(DATA / "mbm_panda" / "panda.urdf"), srdf=str(DATA / "mbm_panda" / "panda.srdf"),
                      package_dirs=(str(DATA / "mbm_panda"),))


def scene_of(core, world: dict | None, name: str = "default") -> SceneSnapshot:
    scene = SceneSnapshot(name, 0)
    if world is None:
        return scene
    return apply_update(scene, parse_world_update(world), core.info.link_names)


def job(core, data: dict, world: dict | None = None, seed: int = 1, start_state=None, budget_s: float = 2.0,
        scene: SceneSnapshot | None = None) -> PlanJob:
    return PlanJob(parse_plan(data), scene or scene_of(core, world), start_state, seed, budget_s)


def mbm_job(core, problem: dict) -> PlanJob:
    """The arm plan of one MBM subset problem (tests/data/mbm_subset.json), its world replacing the scene."""
    names = core.kinematics.group("panda_arm").info.joint_names
    return job(core, {"joint_state": [problem["start"][n] for n in names], "target_joints": problem["goal"],
                      "planning_group": "panda_arm"}, {**problem["world"], "is_diff": False})


def mbm_checker(core, problem: dict):
    """(group, start, goal, the core's checker for the problem's scene): arm states in group order."""
    group = core.kinematics.group("panda_arm")
    j = mbm_job(core, problem)
    checker = core._checker(j, group, core._start_state(j, j.request, group))
    names = group.info.joint_names
    return (group, np.array([problem["start"][n] for n in names]), np.array([problem["goal"][n] for n in names]),
            checker)


def row_poses(core, reply: dict, frame: int | None = None) -> list[pin.SE3]:
    """World pose of ``frame`` (default: the default group's tip) at every trajectory row.

    Computed with a fresh Pinocchio pass over the rows, not with anything the core computed.
    """
    kin = core.kinematics
    group = kin.group(None)
    frame = group.tip_frame if frame is None else frame
    data = kin.model.createData()
    out = []
    for row in reply["trajectory"]:
        q = np.array(core.info.home)
        q[group.q_index] = row[1:]
        pin.framesForwardKinematics(kin.model, data, q)
        out.append(pin.SE3(data.oMf[frame]))
    return out


def box(obj_id: str, size: tuple[float, float, float], xyz: tuple[float, float, float]) -> dict:
    return {"id": obj_id, "primitives": [{"type": "box", "dimensions": list(size)}],
            "primitive_poses": [{"position": list(xyz), "orientation": [0, 0, 0, 1]}]}


class DenseChecker:
    """Exact-mesh reference check of trajectories, written independently of the core."""

    def __init__(self, core, boxes: list[dict] = ()) -> None:
        kin = core.kinematics
        self.model = kin.model
        self.group_index = core.kinematics.group(None).q_index
        self.geom = pin.buildGeomFromUrdfString(self.model, kin.urdf_text, pin.COLLISION,
                                                package_dirs=list(kin.files.package_dirs))
        n = self.geom.ngeoms
        link = [self.model.frames[o.parentFrame].name for o in self.geom.geometryObjects]
        disabled = {frozenset(p) for p in kin.srdf.disabled_pairs}
        for i in range(n):
            for j in range(i + 1, n):
                oi, oj = self.geom.geometryObjects[i], self.geom.geometryObjects[j]
                parents = {self.model.parents[oi.parentJoint], oi.parentJoint}
                adjacent = oj.parentJoint in parents or oi.parentJoint == self.model.parents[oj.parentJoint]
                if oi.parentJoint != oj.parentJoint and not adjacent and frozenset((link[i], link[j])) not in disabled \
                        and frozenset((link[i], link[j])) not in core.robot.disabled_links:
                    self.geom.addCollisionPair(pin.CollisionPair(i, j))
        for b in boxes:
            size = b["primitives"][0]["dimensions"]
            xyz = b["primitive_poses"][0]["position"]
            idx = self.geom.addGeometryObject(pin.GeometryObject(b["id"], 0, 0, pin.SE3(np.eye(3), np.array(xyz)),
                                                                 coal.Box(*size)))
            for k in range(n):
                self.geom.addCollisionPair(pin.CollisionPair(k, idx))
        self.data = self.model.createData()
        self.gdata = pin.GeometryData(self.geom)

    def collides(self, q_full: np.ndarray) -> bool:
        return pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q_full, True)

    def trajectory_collides(self, core, rows: list[list[float]], q_fixed: np.ndarray, step: float = 0.005) -> bool:
        q = np.array([r[1:] for r in rows])
        idx = core.kinematics.group(None).q_index
        for a, b in zip(q[:-1], q[1:], strict=True):
            n = max(1, int(np.ceil(np.max(np.abs(b - a)) / step)))
            for t in np.linspace(0.0, 1.0, n + 1):
                full = q_fixed.copy()
                full[idx] = a + t * (b - a)
                if self.collides(full):
                    return True
        return False

"""Helpers for the sphere tests: real robots (the MBM panda copy in tests/data,
example-robot-data), MBM scenes as obstacles, and a coal reference check per pair."""

from __future__ import annotations

import json
import sysconfig
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from plansidecar.service.planning.spheres import Obstacle

DATA = Path(__file__).resolve().parents[1] / "data"
MBM_PANDA = DATA / "mbm_panda"
ERD_SHARE = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"
ERD_ROBOTS = ERD_SHARE / "example-robot-data" / "robots"


@dataclass
class Robot:
    model: pin.Model
    geometry: pin.GeometryModel
    self_pairs: list[tuple[int, int]]
    """Geometry index pairs left after the SRDF (or every pair on different joints)."""

    def random_states(self, n: int, seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        return rng.uniform(self.model.lowerPositionLimit, self.model.upperPositionLimit, (n, self.model.nq))


def load_robot(urdf: Path, package_dirs: list[str], srdf: Path | None = None) -> Robot:
    model = pin.buildModelFromUrdf(str(urdf))
    geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=package_dirs)
    geometry.addAllCollisionPairs()
    if srdf is not None:
        pin.removeCollisionPairs(model, geometry, str(srdf))
    objects = geometry.geometryObjects
    pairs = [(int(p.first), int(p.second)) for p in geometry.collisionPairs
             if objects[p.first].parentJoint != objects[p.second].parentJoint]
    return Robot(model, geometry, pairs)


def with_hulls(robot: Robot) -> tuple[Robot, list[coal.CollisionGeometry]]:
    """The robot with every link's convex hull in place of its mesh (what the core checks
    against the world), and the hulls."""
    hulls = []
    for o in robot.geometry.geometryObjects:
        o.geometry.buildConvexHull(True, "Qt")
        hulls.append(o.geometry.convex)
    geometry = robot.geometry.copy()
    for o, hull in zip(geometry.geometryObjects, hulls, strict=True):
        o.geometry = hull
    return Robot(robot.model, geometry, []), hulls


def mbm_scene(name: str) -> tuple[list[Obstacle], list[dict]]:
    """The first problem's world of an MBM scenario as obstacles, and all its problems."""
    problems = json.loads((DATA / "mbm" / f"{name}.json").read_text())["problems"]
    return scene_obstacles(problems[0]["world"]), problems


def scene_obstacles(world: dict) -> list[Obstacle]:
    out = []
    for obj in world["collision_objects"]:
        for prim, pose in zip(obj["primitives"], obj["primitive_poses"], strict=True):
            x, y, z, w = pose["orientation"]
            m = np.eye(4)
            m[:3, :3] = pin.Quaternion(w, x, y, z).normalized().matrix()
            m[:3, 3] = pose["position"]
            out.append(Obstacle(prim["type"], tuple(prim["dimensions"]), m))
    return out


def problem_state(model: pin.Model, joints: dict) -> np.ndarray:
    q = pin.neutral(model)
    for name, value in joints.items():
        if model.existJointName(name):
            j = model.joints[model.getJointId(name)]
            q[j.idx_q] = value
    return q


def coal_shape(o: Obstacle) -> coal.CollisionGeometry:
    d = o.dimensions
    return {"box": lambda: coal.Box(*d), "sphere": lambda: coal.Sphere(d[0]),
            "cylinder": lambda: coal.Cylinder(d[1], d[0]), "cone": lambda: coal.Cone(d[1], d[0]),
            "capsule": lambda: coal.Capsule(d[1], d[0])}[o.kind]()


class CoalReference:
    """Exact contact per pair with coal: body geometries at their placements vs obstacles."""

    def __init__(self, robot: Robot, obstacles: list[Obstacle], bodies: list[coal.CollisionGeometry] | None = None):
        self.robot = robot
        self.data = robot.model.createData()
        self.gdata = pin.GeometryData(robot.geometry)
        self.bodies = bodies or [o.geometry for o in robot.geometry.geometryObjects]
        self.shapes = [coal_shape(o) for o in obstacles]
        self.poses = [coal.Transform3s(o.pose[:3, :3], o.pose[:3, 3]) for o in obstacles]
        self.request = coal.CollisionRequest()

    def _collide(self, g1, t1, g2, t2) -> bool:
        result = coal.CollisionResult()
        return coal.collide(g1, t1, g2, t2, self.request, result) > 0

    def contacts(self, q: np.ndarray, self_pairs: list[tuple[int, int]]) -> tuple[set, set]:
        """({(body, obstacle)}, {(body_a, body_b)}) in contact at q."""
        pin.updateGeometryPlacements(self.robot.model, self.data, self.robot.geometry, self.gdata, q)
        placed = [coal.Transform3s(m.rotation, m.translation) for m in self.gdata.oMg]
        world = {(b, k) for b, g in enumerate(self.bodies) for k, s in enumerate(self.shapes)
                 if self._collide(g, placed[b], s, self.poses[k])}
        own = {(a, b) for a, b in self_pairs if self._collide(self.bodies[a], placed[a], self.bodies[b], placed[b])}
        return world, own

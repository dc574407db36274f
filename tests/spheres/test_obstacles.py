"""Obstacle distances are exact for each primitive kind, and composite obstacles (meshes,
octree voxels) converted from coal keep every contact."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from sphere_reference import Robot, coal_shape

from plansidecar.service.planning.spheres import (
    HIT_INSIDE,
    HIT_OBSTACLE,
    Obstacle,
    SphereChecker,
    obstacle_from_coal,
)
from plansidecar.service.planning.spheres.kernels import primitive_hit
from plansidecar.service.planning.spheres.obstacles import pack_obstacles

SHAPES = [("box", (0.3, 0.2, 0.1)), ("sphere", (0.15,)), ("cylinder", (0.3, 0.1)), ("capsule", (0.2, 0.08)),
          ("cone", (0.3, 0.12))]


@pytest.mark.parametrize(("kind", "dims"), SHAPES)
def test_ball_primitive_test_agrees_with_coal_distance(kind: str, dims: tuple) -> None:
    rng = np.random.default_rng(3)
    pose = np.eye(4)
    pose[:3, :3] = pin.Quaternion(*rng.normal(size=4)).normalized().matrix()
    pose[:3, 3] = (0.1, -0.2, 0.3)
    o = Obstacle(kind, dims, pose)
    packed = pack_obstacles([o])
    shape, where = coal_shape(o), coal.Transform3s(pose[:3, :3], pose[:3, 3])
    disagreements = 0
    for _ in range(400):
        p = pose[:3, 3] + rng.uniform(-0.35, 0.35, 3)
        r = rng.uniform(0.001, 0.05)
        result = coal.DistanceResult()
        d = coal.distance(coal.Sphere(r), coal.Transform3s(np.eye(3), p), shape, where, coal.DistanceRequest(), result)
        ours = primitive_hit(packed.kind, packed.dims, packed.rot, packed.pos, 0, p, r)
        if abs(d) > 1e-6:  # away from grazing contact the answers must be identical
            disagreements += ours != (d <= 0)
    assert disagreements == 0


def test_coal_shapes_convert_to_the_moveit_dimensions() -> None:
    pose = np.eye(4)
    assert obstacle_from_coal(coal.Box(0.1, 0.2, 0.3), pose).dimensions == pytest.approx((0.1, 0.2, 0.3))
    assert obstacle_from_coal(coal.Cylinder(0.05, 0.4), pose).dimensions == pytest.approx((0.4, 0.05))
    assert obstacle_from_coal(coal.Capsule(0.05, 0.4), pose).dimensions == pytest.approx((0.4, 0.05))
    assert obstacle_from_coal(coal.Cone(0.05, 0.4), pose).dimensions == pytest.approx((0.4, 0.05))


def test_a_bad_obstacle_is_refused_naming_its_index() -> None:
    with pytest.raises(ValueError, match="obstacle 1"):
        pack_obstacles([Obstacle("sphere", (0.1,)), Obstacle("box", (0.1, -1.0, 0.1))])


def _contacts(robot: Robot, geometry: coal.CollisionGeometry, pose: np.ndarray, q: np.ndarray) -> set[int]:
    data, gdata = robot.model.createData(), pin.GeometryData(robot.geometry)
    pin.updateGeometryPlacements(robot.model, data, robot.geometry, gdata, q)
    where = coal.Transform3s(pose[:3, :3], pose[:3, 3])
    out = set()
    for b, obj in enumerate(robot.geometry.geometryObjects):
        m = gdata.oMg[b]
        if coal.collide(obj.geometry, coal.Transform3s(m.rotation, m.translation), geometry, where,
                        coal.CollisionRequest(), coal.CollisionResult()):
            out.add(b)
    return out


def _bodies_hit(checker: SphereChecker, q: np.ndarray) -> set[int]:
    return {int(a) for k, a, _ in checker.state_hits(q) if k in (HIT_OBSTACLE, HIT_INSIDE)}


def test_mesh_and_octree_obstacles_from_coal_keep_every_contact(mbm_panda: Robot, mbm_spheres) -> None:
    rng = np.random.default_rng(8)
    # a bumpy sheet (mesh) and a cloud of points (octree) in front of the arm
    xs, ys = np.meshgrid(np.linspace(0.2, 0.7, 6), np.linspace(-0.4, 0.4, 8), indexing="ij")
    vertices = np.stack([xs.ravel(), ys.ravel(), 0.4 + 0.05 * rng.normal(size=xs.size)], 1)
    tris = [(i * 8 + j, i * 8 + j + 1, (i + 1) * 8 + j) for i in range(5) for j in range(7)]
    tris += [(i * 8 + j + 1, (i + 1) * 8 + j + 1, (i + 1) * 8 + j) for i in range(5) for j in range(7)]
    sheet = coal.BVHModelOBBRSS()
    sheet.beginModel(len(tris), len(vertices))
    sheet.addVertices(vertices)
    sheet.addTriangles(np.array(tris, np.int64))
    sheet.endModel()
    cloud = coal.makeOctree(rng.uniform([0.3, -0.5, 0.0], [0.7, 0.5, 0.8], (300, 3)), 0.04)
    contacts = 0
    for geometry in (sheet, cloud):
        checker = SphereChecker(mbm_spheres, [], [obstacle_from_coal(geometry, np.eye(4))])
        for q in mbm_panda.random_states(150, 21):
            truth = _contacts(mbm_panda, geometry, np.eye(4), q)
            contacts += len(truth)
            assert truth <= _bodies_hit(checker, q)
    assert contacts > 20


def test_primitives_pack_the_same_on_the_fast_path_as_on_the_general_one(monkeypatch: pytest.MonkeyPatch) -> None:
    from plansidecar.service.planning.spheres import obstacles

    rng = np.random.default_rng(0)
    worlds = []
    for _ in range(40):
        world = []
        for _ in range(int(rng.integers(1, 12))):
            kind, dims = SHAPES[int(rng.integers(len(SHAPES)))]
            pose = None
            if rng.random() > 0.2:
                pose = np.eye(4)
                pose[:3, :3] = pin.Quaternion(*rng.normal(size=4)).normalized().matrix()
                pose[:3, 3] = rng.normal(size=3)
            world.append(Obstacle(kind, tuple(d * rng.uniform(0.5, 2) for d in dims), pose))
        worlds.append(world)
    fast = [pack_obstacles(w) for w in worlds]
    monkeypatch.setattr(obstacles, "_pack_primitives", lambda _: None)
    for world, packed in zip(worlds, fast, strict=True):
        general = pack_obstacles(world)
        for name, a, b in zip(packed._fields, packed, general, strict=True):
            if isinstance(a, np.ndarray):
                assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), name
            else:
                assert a == b, name

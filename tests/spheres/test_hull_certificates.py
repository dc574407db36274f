"""The kernels' hull certificates against coal: a pair they drop is apart, a certain contact is one.

Link hulls (the bodies the core checks against the world) among random boxes and cylinders
near the arm. The same trees without hull data give the sphere-only answer, so the pairs the
certificates drop are exactly the difference between the two checkers.
"""

from __future__ import annotations

import dataclasses

import coal
import numpy as np
import pinocchio as pin
from sphere_reference import Robot, coal_shape, with_hulls
from test_conservative import random_obstacles

from plansidecar.service.planning.checker import EXACT_MARGIN_M
from plansidecar.service.planning.spheres import (
    HIT_CERTAIN,
    Obstacle,
    SphereChecker,
    load_robot_spheres,
)
from plansidecar.service.planning.spheres.kernels import HULL_MARGIN_M


def hull_robot(mbm_panda: Robot, sphere_cache) -> tuple[Robot, list[coal.CollisionGeometry], object]:
    robot, hulls = with_hulls(mbm_panda)
    return robot, hulls, load_robot_spheres(robot.model, robot.geometry, cache_dir=sphere_cache)


def test_dropped_pairs_are_apart_and_certain_contacts_are_contacts(mbm_panda: Robot, sphere_cache) -> None:
    robot, hulls, spheres = hull_robot(mbm_panda, sphere_cache)
    assert spheres.hull_count.min() >= 4  # every link hull carries its vertices
    no_hulls = dataclasses.replace(spheres, hull_count=np.zeros_like(spheres.hull_count))
    rng = np.random.default_rng(3)
    data, gdata = robot.model.createData(), pin.GeometryData(robot.geometry)
    dropped = certain = 0
    for s in range(16):
        obstacles = [o for o in random_obstacles(rng, 12) if o.kind in ("box", "cylinder")]
        shapes = [coal_shape(o) for o in obstacles]
        poses = [coal.Transform3s(o.pose[:3, :3], o.pose[:3, 3]) for o in obstacles]
        with_cert, without = SphereChecker(spheres, [], obstacles), SphereChecker(no_hulls, [], obstacles)
        for q in robot.random_states(150, 40 + s):
            rows = with_cert.state_hits(q)
            kept = {(int(a), int(b)) for _, a, b in rows}
            pin.updateGeometryPlacements(robot.model, data, robot.geometry, gdata, q)
            placed = [coal.Transform3s(m.rotation, m.translation) for m in gdata.oMg]
            for a, b in {(int(a), int(b)) for _, a, b in without.state_hits(q)} - kept:
                result = coal.DistanceResult()
                coal.distance(hulls[a], placed[a], shapes[b], poses[b], coal.DistanceRequest(), result)
                assert result.min_distance > HULL_MARGIN_M - 1e-9, (s, tuple(q), a, b)
                dropped += 1
            for _, a, b in (r for r in rows if r[0] == HIT_CERTAIN):
                # contact as the checker means it: closer than its exact margin (GJK may prove
                # a hull within 1e-5 m of a solid, a vertex inside one proves overlap)
                result = coal.DistanceResult()
                coal.distance(hulls[a], placed[a], shapes[b], poses[b], coal.DistanceRequest(), result)
                assert result.min_distance < EXACT_MARGIN_M, (s, tuple(q), a, b, result.min_distance)
                certain += 1
    print(f"\n{dropped} sphere-hit pairs dropped by a separating plane, {certain} certain contacts")
    assert dropped > 50 and certain > 50  # both certificates really ran


def test_voxels_and_mesh_spheres_never_give_a_certain_contact(mbm_panda: Robot, sphere_cache) -> None:
    # their primitives bound the obstacle (a voxel's cube is its largest leaf; a mesh triangle's
    # sphere) instead of being its shape, so a vertex inside one proves nothing
    robot, _, spheres = hull_robot(mbm_panda, sphere_cache)
    rng = np.random.default_rng(5)
    q = robot.random_states(1, 9)[0]
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    gdata = pin.GeometryData(robot.geometry)
    pin.updateGeometryPlacements(robot.model, data, robot.geometry, gdata, q)
    near = np.array([gdata.oMg[k].translation for k in range(robot.geometry.ngeoms)])
    voxels = Obstacle("voxels", (0.05,), None, points=near + rng.normal(0, 0.01, near.shape))
    tri = np.array([[0, 1, 2]])
    meshes = [Obstacle("mesh", (), None, points=np.array([c, c + [0.05, 0, 0], c + [0, 0.05, 0]]), triangles=tri)
              for c in near]
    rows = SphereChecker(spheres, [], [voxels, *meshes]).state_hits(q)
    assert len(rows) > 0
    assert not (rows[:, 0] == HIT_CERTAIN).any()
    # the same cubes as box obstacles are exact shapes: there the hull corners inside them count
    boxes = []
    for c in voxels.points:
        pose = np.eye(4)
        pose[:3, 3] = c
        boxes.append(Obstacle("box", (0.05, 0.05, 0.05), pose))
    assert (SphereChecker(spheres, [], boxes).state_hits(q)[:, 0] == HIT_CERTAIN).any()


def test_only_solid_convex_bodies_get_hull_data() -> None:
    from plansidecar.service.planning.spheres.robot import hull_of

    vertices, planes = hull_of(coal.Box(0.2, 0.4, 0.6))
    assert len(vertices) == 8 and len(planes) == 6
    assert np.allclose(np.abs(vertices).max(axis=0), [0.1, 0.2, 0.3])
    assert np.allclose(planes[:, 3], [0.1, 0.2, 0.3, 0.1, 0.2, 0.3])  # every face plane bounds the corners
    inflated = coal.Box(0.2, 0.4, 0.6)
    inflated.setSweptSphereRadius(0.01)  # bigger than its corners: no plane through them bounds it
    assert len(hull_of(inflated)[0]) == 0
    assert len(hull_of(coal.Sphere(0.1))[0]) == 0
    mesh = coal.BVHModelOBBRSS()  # a surface for coal, not a solid
    mesh.beginModel(1, 3)
    mesh.addVertices(np.eye(3))
    mesh.addTriangles(np.array([[0, 1, 2]]))
    mesh.endModel()
    assert len(hull_of(mesh)[0]) == 0


def test_a_planner_check_stops_at_a_certain_contact_and_otherwise_reports_every_row(mbm_panda: Robot,
                                                                                    sphere_cache) -> None:
    # UNTIL_CERTAIN (the planner's checks) against ALL_ROWS on the same states: the same rows
    # up to a certain one, which ends the state; without one, every row.
    from plansidecar.service.planning.spheres import flat
    from plansidecar.service.planning.spheres.kernels import ALL_ROWS, UNTIL_CERTAIN

    robot, _, spheres = hull_robot(mbm_panda, sphere_cache)
    rng = np.random.default_rng(11)
    stopped = full = 0
    for s in range(8):
        # every kind: spheres, capsules and cones get no hull test, so their rows stay undecided
        # (GJK decides nearly every box and cylinder the spheres meet)
        obstacles = random_obstacles(rng, 12)
        checker = SphereChecker(spheres, [], obstacles)
        hits = np.zeros_like(checker._hits)
        for q in robot.random_states(100, 70 + s):
            q = np.ascontiguousarray(q)
            every = flat.check_states_flat(*checker._flat, q[None, :], ALL_ROWS, False, hits)
            every_rows = hits[:every[2]].copy()
            _, _, n = flat.check_states_flat(*checker._flat, q[None, :], UNTIL_CERTAIN, False, hits)
            rows = hits[:n]
            assert np.array_equal(rows, every_rows[:n])
            certain = np.flatnonzero(every_rows[:, 0] == HIT_CERTAIN)
            if len(certain):
                assert n == certain[0] + 1  # the first certain row ends it
                stopped += n < len(every_rows)
            else:
                assert n == len(every_rows)
                full += n > 0
            one = flat.state_hits_flat(*checker._flat, q, checker._hits, checker._flag1, checker._row_state)
            assert one == (-1 if len(certain) else len(every_rows))
    assert stopped > 10 and full > 5  # both cases really ran

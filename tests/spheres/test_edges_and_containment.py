"""Edges and polylines are scanned at the promised step in bisection order; obstacles or
bodies wholly inside one another are reported even where coal's mesh check sees nothing."""

from __future__ import annotations

import numpy as np
import pytest
from sphere_reference import CoalReference, mbm_scene, problem_state

from plansidecar.service.planning.spheres import (
    HIT_INSIDE,
    HIT_OBSTACLE,
    Obstacle,
    SphereChecker,
    load_robot_spheres,
)
from plansidecar.service.planning.spheres.kernels import bisection_order, polyline_steps
from plansidecar.service.planning.spheres.pair_tables import build_pair_tables


def test_bisection_order_visits_every_interior_index_once_middle_first() -> None:
    for n in (2, 3, 7, 64, 101):
        order = bisection_order(n)
        assert sorted(order.tolist()) == list(range(1, n))
        assert order[0] == n // 2


def test_no_joint_moves_more_than_the_step_between_scanned_states(mbm_panda, mbm_spheres) -> None:
    checker = SphereChecker(mbm_spheres, [], [])
    qa, qb = mbm_panda.random_states(2, 4)
    steps = polyline_steps(np.stack([qa, qb]), 0.01)
    result = checker.scan(np.stack([qa, qb]), 0.01, include_first=True)
    assert result.clear and result.total == steps[0] + 1
    assert np.abs(qb - qa).max() / steps[0] <= 0.01 + 1e-12


@pytest.fixture(scope="module")
def box_scene(mbm_panda, mbm_spheres, sphere_cache):
    obstacles, problems = mbm_scene("box")
    tables = build_pair_tables(mbm_panda.model, mbm_panda.geometry, mbm_panda.self_pairs, 0.05, sphere_cache)
    checker = SphereChecker(mbm_spheres, mbm_panda.self_pairs, obstacles, pair_tables=tables)
    return checker, CoalReference(mbm_panda, obstacles), problems


def test_an_edge_is_clear_only_when_every_dense_state_is_free_for_coal(mbm_panda, box_scene) -> None:
    checker, reference, problems = box_scene
    rng = np.random.default_rng(9)
    starts = [problem_state(mbm_panda.model, p["start"]) for p in problems[:10]]
    verdicts = {True: 0, False: 0}
    for qa in starts:
        for _ in range(3):
            qb = qa + rng.uniform(-0.6, 0.6, qa.shape)
            qb = np.clip(qb, mbm_panda.model.lowerPositionLimit, mbm_panda.model.upperPositionLimit)
            clear = checker.edge_clear(qa, qb, 0.01).clear
            n = int(np.ceil(np.abs(qb - qa).max() / 0.01))
            dense = qa + np.linspace(0, 1, n + 1)[1:, None] * (qb - qa)
            collides = any(any(reference.contacts(q, mbm_panda.self_pairs)) for q in dense)
            assert not (clear and collides)
            verdicts[clear] += 1
    assert verdicts[True] and verdicts[False]  # both kinds of edge were exercised


def test_motion_valid_hands_each_sphere_hit_to_the_exact_check_until_one_is_confirmed(mbm_panda, box_scene) -> None:
    checker, reference, problems = box_scene
    qa = problem_state(mbm_panda.model, problems[0]["start"])
    qb = problem_state(mbm_panda.model, problems[0]["goal"])
    asked: list[np.ndarray] = []

    def confirm(q: np.ndarray, hits: np.ndarray) -> bool:
        asked.append(q)
        assert len(hits)
        return any(reference.contacts(q, mbm_panda.self_pairs))

    valid = checker.motion_valid(qa, qb, 0.01, confirm)
    n = int(np.ceil(np.abs(qb - qa).max() / 0.01))
    dense = qa + np.linspace(0, 1, n + 1)[1:, None] * (qb - qa)
    truly_free = not any(any(reference.contacts(q, mbm_panda.self_pairs)) for q in dense)
    assert valid == truly_free
    assert 0 < len(asked) <= n
    if not valid:
        assert any(reference.contacts(asked[-1], mbm_panda.self_pairs))


def _link_interior_point(spheres, body: int) -> np.ndarray:
    # a grid cell in the middle of the body's marked cells
    dims = spheres.grid_dims[body]
    cells = spheres.grid_cells[spheres.grid_offset[body]: spheres.grid_offset[body] + dims.prod()].reshape(dims)
    marked = np.argwhere(cells)
    centre = marked[len(marked) // 2]
    return spheres.grid_origin[body] + (centre + 0.5) * spheres.grid_cell_m[body]


def test_an_obstacle_wholly_inside_a_link_is_reported_though_coal_meshes_miss_it(mbm_panda, mbm_spheres) -> None:
    q = mbm_panda.random_states(1, 0)[0]
    link5 = 5
    import pinocchio as pin

    data, gdata = mbm_panda.model.createData(), pin.GeometryData(mbm_panda.geometry)
    pin.updateGeometryPlacements(mbm_panda.model, data, mbm_panda.geometry, gdata, q)
    # the centroid of link5's volume: a tiny sphere there touches no triangle of the mesh
    v = np.array(mbm_panda.geometry.geometryObjects[link5].geometry.vertices())
    centre_local = 0.5 * (v.min(0) + v.max(0))
    pose = np.eye(4)
    pose[:3, 3] = gdata.oMg[link5].act(centre_local)
    obstacle = Obstacle("sphere", (0.002,), pose)
    world, _ = CoalReference(mbm_panda, [obstacle]).contacts(q, [])
    assert (link5, 0) not in world  # coal treats the mesh as its surface
    hits = SphereChecker(mbm_spheres, [], [obstacle]).state_hits(q)
    assert [int(k) for k, a, b in hits if a == link5] == [HIT_INSIDE]


def test_a_robot_wholly_inside_a_huge_box_is_reported(mbm_panda, mbm_spheres) -> None:
    hits = SphereChecker(mbm_spheres, [], [Obstacle("box", (5.0, 5.0, 5.0), np.eye(4))]).state_hits(
        mbm_panda.random_states(1, 0)[0])
    assert {int(a) for k, a, b in hits if k == HIT_OBSTACLE} == set(range(mbm_spheres.n_bodies))


def test_allowed_obstacle_body_pairs_are_never_reported(mbm_panda, mbm_spheres) -> None:
    box = Obstacle("box", (5.0, 5.0, 5.0), np.eye(4))
    allowed = [(0, b) for b in range(mbm_spheres.n_bodies) if b != 3]
    hits = SphereChecker(mbm_spheres, [], [box], allowed).state_hits(mbm_panda.random_states(1, 0)[0])
    assert [int(a) for _, a, _ in hits] == [3]


def test_every_level_of_every_tree_contains_sampled_surface_points(mbm_panda, mbm_spheres) -> None:
    rng = np.random.default_rng(0)
    for body, obj in enumerate(mbm_panda.geometry.geometryObjects):
        g = obj.geometry
        v = np.array(g.vertices())
        tris = np.array([[g.tri_indices(i)[k] for k in range(3)] for i in range(g.num_tris)])
        w = rng.dirichlet(np.ones(3), 400)
        t = tris[rng.integers(len(tris), size=400)]
        points = np.einsum("nk,nkd->nd", w, v[t])
        nodes = np.arange(len(mbm_spheres.node_radius))
        first = mbm_spheres.body_root[body]
        last = mbm_spheres.body_root[body + 1] if body + 1 < mbm_spheres.n_bodies else len(nodes)
        for level in range(3):
            mine = nodes[first:last][mbm_spheres.node_level[first:last] == level]
            d = np.linalg.norm(points[:, None, :] - mbm_spheres.node_center[mine][None], axis=2)
            assert (d <= mbm_spheres.node_radius[mine][None]).any(axis=1).all(), (obj.name, level)


def test_trees_are_read_back_from_the_disk_cache_unchanged(mbm_panda, mbm_spheres, sphere_cache) -> None:
    from plansidecar.service.planning.spheres import robot as robot_module

    robot_module._MEMORY.clear()
    again = load_robot_spheres(mbm_panda.model, mbm_panda.geometry, cache_dir=sphere_cache)
    assert np.array_equal(again.node_radius, mbm_spheres.node_radius)
    assert np.array_equal(again.grid_cells, mbm_spheres.grid_cells)
    assert len(list(sphere_cache.glob("*.npz"))) >= mbm_spheres.n_bodies - 1  # the fingers share one tree


def test_scans_reuse_their_buffers_without_carrying_anything_over(mbm_panda, box_scene) -> None:
    # The entry points share one set of scratch buffers per checker. A state with a single
    # obstacle row, scanned twice: a stamp left by the first call (it marks an obstacle already
    # reported for a body at a state) would hide that row from the second at the same position.
    checker, _reference, problems = box_scene
    single = None
    for p in problems[:12]:
        qa = problem_state(mbm_panda.model, p["start"])
        qb = problem_state(mbm_panda.model, p["goal"])
        for t in np.linspace(0.0, 1.0, 60):
            q = qa + t * (qb - qa)
            hits = checker.state_hits(q)
            if len(hits) == 1 and hits[0, 0] in (HIT_OBSTACLE, HIT_INSIDE):
                single = q
                break
        if single is not None:
            break
    assert single is not None, "the box scene has a state touching one obstacle with one body"
    twice = np.stack([single, single])
    scans = [checker.scan(twice, 0.01, True) for _ in range(3)]
    assert all(r.positions.tolist() == [0] for r in scans)  # found at waypoint 0 every time
    assert all(np.array_equal(r.hits, scans[0].hits) for r in scans)
    assert all(np.array_equal(checker.state_hits(single), scans[0].hits) for _ in range(3))
    # the one-state entry point the planner's state checks use shares the same buffers
    from plansidecar.service.planning.spheres import flat

    for _ in range(3):
        n = flat.state_hits_flat(*checker._flat, np.ascontiguousarray(single), checker._hits, checker._flag1,
                                 checker._row_state)
        assert n == 1 and np.array_equal(checker._hits[:1], scans[0].hits)
    # the work buffers live in the robot part, which checkers of other scenes share
    other = SphereChecker(checker.robot, checker._pairs, [], robot_part=checker.robot_part)
    assert other.scan(twice, 0.01, True).positions.tolist() == []  # no obstacles there
    assert checker.scan(twice, 0.01, True).positions.tolist() == [0]


def test_a_segment_longer_than_the_bisection_buffers_is_still_scanned_state_by_state(mbm_panda, box_scene) -> None:
    from plansidecar.service.planning.spheres.kernels import _ORDER_MAX

    checker, _reference, problems = box_scene
    qa = problem_state(mbm_panda.model, problems[0]["start"])
    qb = problem_state(mbm_panda.model, problems[0]["goal"])
    step = float(np.abs(qb - qa).max()) / (_ORDER_MAX + 500)
    n = int(polyline_steps(np.stack([qa, qb]), step)[0])
    assert n > _ORDER_MAX
    result = checker.scan(np.stack([qa, qb]), step, True, max_hit_states=n + 1)
    assert result.total == n + 1
    dense = qa + np.linspace(0, 1, n + 1)[:, None] * (qb - qa)
    hit_states = checker.states_maybe_colliding(dense).maybe_colliding
    assert len(result.positions) == int(hit_states.sum())  # every hit state found, each once
    assert len(set(result.positions.tolist())) == len(result.positions)

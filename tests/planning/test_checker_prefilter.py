"""The core's checker with the sphere prefilter scanning edges answers exactly as meshes alone."""

from __future__ import annotations

import numpy as np
from planning_support import box, job, mbm_checker

from plansidecar.service.planning.checker import Checker


def _checkers(core, problem):
    group, start, _goal, scanning = mbm_checker(core, problem)
    meshes = Checker(core.kinematics, scanning.world, group, scanning.q_fixed, None)
    return group, start, scanning, meshes


def test_loaded_cores_check_with_the_sphere_prefilter(mbm_panda, panda):
    assert mbm_panda.prefilter_factory is not None and panda.prefilter_factory is not None


def test_scanned_edges_states_and_paths_agree_with_mesh_only_checks(mbm_panda, mbm_problems):
    rng = np.random.default_rng(7)
    disagreements, colliding = [], 0
    for problem in mbm_problems[:4]:
        group, start, scanning, meshes = _checkers(mbm_panda, problem)
        assert scanning._scanner is not None
        for k in range(40):
            a = np.clip(start + rng.normal(0, 0.4, 7) if k % 2 else rng.uniform(group.lower, group.upper),
                        group.lower, group.upper)
            b = np.clip(a + rng.uniform(-1, 1, 7) * rng.uniform(0.05, 1.0), group.lower, group.upper)
            path = np.array([a, (a + b) / 2 + rng.normal(0, 0.05, 7), b]).clip(group.lower, group.upper)
            pairs = [(scanning.motion_valid(a, b), meshes.motion_valid(a, b)),
                     (scanning.state_valid(b), meshes.state_valid(b)),
                     (scanning.path_valid(path), meshes.path_valid(path)),
                     (scanning.states_valid(path), meshes.states_valid(path))]
            disagreements += [(k, i) for i, (x, y) in enumerate(pairs) if x != y]
            colliding += not pairs[0][1]
    assert disagreements == []
    assert colliding > 20  # the scenes are cluttered enough that a broken confirm would show


def test_states_with_more_hit_rows_than_the_buffer_holds_are_decided_by_every_pair(mbm_panda, mbm_problems,
                                                                                   monkeypatch):
    # A hit whose rows overflow the kernel's buffer is incomplete: it may miss the one pair that
    # touches, so the exact check must look at every pair, not only the rows it got. With a
    # one-row buffer every hit is incomplete (checking only its row disagrees with the meshes).
    import functools

    from plansidecar.service.planning.spheres import prefilter as prefilter_module

    monkeypatch.setattr(prefilter_module, "SphereChecker",
                        functools.partial(prefilter_module.SphereChecker, max_hits=1))
    incomplete = []
    confirms = Checker._confirms

    def spy(self, hit):
        incomplete.append(not hit.complete)
        return confirms(self, hit)

    monkeypatch.setattr(Checker, "_confirms", spy)
    rng = np.random.default_rng(11)
    disagreements = []
    for problem in mbm_problems[:3]:
        group, start, scanning, meshes = _checkers(mbm_panda, problem)
        assert scanning._scanner is not None and scanning._scanner.checker._hits.shape[0] == 1
        for k in range(30):
            a = np.clip(start + rng.normal(0, 0.4, 7), group.lower, group.upper)
            b = np.clip(a + rng.uniform(-0.5, 0.5, 7), group.lower, group.upper)
            pairs = [(scanning.state_valid(a), meshes.state_valid(a)),
                     (scanning.motion_valid(a, b), meshes.motion_valid(a, b))]
            disagreements += [(k, i) for i, (x, y) in enumerate(pairs) if x != y]
    assert disagreements == []
    assert sum(incomplete) > 5  # the tiny buffer did overflow, and those hits were decided anyway


def _ompl_state(problem, q):
    s = problem.si.allocState()
    for i, v in enumerate(q):
        s[i] = float(v)
    return s


def test_the_planners_ompl_callbacks_agree_with_mesh_only_checks(mbm_panda, mbm_problems):
    # OMPL's isValid and checkMotion copy each state into the checker's rows by generated code
    # and call kernels bound once per checker: the answers must be the meshes', in either step.
    from plansidecar.service.planning.planner import OmplProblem

    rng = np.random.default_rng(5)
    disagreements, colliding = [], 0
    for problem in mbm_problems[4:7]:
        group, start, scanning, meshes = _checkers(mbm_panda, problem)
        ompl = OmplProblem(scanning, seed=3)
        validator = ompl.si.getMotionValidator()
        for k in range(60):
            a = np.clip(start + rng.normal(0, 0.4, 7) if k % 2 else rng.uniform(group.lower, group.upper),
                        group.lower, group.upper)
            b = np.clip(a + rng.uniform(-1, 1, 7) * rng.uniform(0.05, 1.0), group.lower, group.upper)
            sa, sb = _ompl_state(ompl, a), _ompl_state(ompl, b)
            pairs = [(ompl.si.isValid(sb), meshes.state_valid(b)),
                     (validator.checkMotion(sa, sb), meshes.motion_valid(a, b))]
            with scanning.tentative_motions(0.04), meshes.tentative_motions(0.04):
                pairs.append((validator.checkMotion(sa, sb), meshes.motion_valid(a, b)))
            disagreements += [(k, i) for i, (x, y) in enumerate(pairs) if x != y]
            colliding += not pairs[1][1]
    assert disagreements == []
    assert colliding > 20


def test_generated_callbacks_copy_every_joint_into_its_column():
    # A group whose joints sit in scattered columns of the full state (here 4, 0 and 2 of 6).
    from ompl import base as ob

    from plansidecar.service.planning.checker import RowChecks
    from plansidecar.service.planning.planner import ompl_callbacks

    columns = np.array([4, 0, 2])
    state_row, edge_rows = np.full(6, -1.0), np.full((2, 6), -1.0)
    seen: list[np.ndarray] = []
    checks = RowChecks(state_row, edge_rows, columns, lambda: seen.append(state_row.copy()) or True,
                       lambda: seen.append(edge_rows.copy()) or False)
    is_valid, check_motion = ompl_callbacks(checks)
    si = ob.SpaceInformation(ob.RealVectorStateSpace(3))
    s1, s2 = si.allocState(), si.allocState()
    for i, (x, y) in enumerate(zip((0.1, 0.2, 0.3), (1.1, 1.2, 1.3), strict=True)):
        s1[i], s2[i] = x, y
    assert is_valid(s1) is True and check_motion(s1, s2) is False
    np.testing.assert_array_equal(seen[0], [0.2, -1, 0.3, -1, 0.1, -1])
    np.testing.assert_array_equal(seen[1], [[0.2, -1, 0.3, -1, 0.1, -1], [1.2, -1, 1.3, -1, 1.1, -1]])


def test_a_reused_checkers_rows_take_the_new_fixed_joints(panda):
    # The core reuses a scene's checker and resets q_fixed; the callbacks hold its row buffers,
    # so the joints outside the group (the fingers) must change in those same buffers.
    j = job(panda, {"joint_state": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], "target_joints": {"panda_joint1": 1.0}},
            {"is_diff": False, "collision_objects": [box("post", (0.05, 0.05, 0.3), (0.4, 0.3, 0.3))]})
    group = panda.kinematics.group(None)
    scanning = panda._checker(j, group, panda._start_state(j, j.request, group))
    checks = scanning.row_checks
    q = scanning.q_fixed.copy()
    outside = np.setdiff1d(np.arange(len(q)), checks.columns)
    assert len(outside) > 0
    q[outside] += 0.01
    scanning.q_fixed = q
    assert scanning.row_checks is checks
    np.testing.assert_array_equal(checks.state_row[outside], q[outside])
    np.testing.assert_array_equal(checks.edge_rows[:, outside], [q[outside], q[outside]])


def test_ompl_callbacks_of_a_constrained_checker_keep_its_own_test(mbm_panda, mbm_problems):
    # A ConstrainedChecker hands every attribute it lacks to its inner Checker: the planner must
    # not take the inner checker's rows for it, or OMPL would plan without the constraint.
    from plansidecar.service.planning.constraints import ConstrainedChecker
    from plansidecar.service.planning.planner import OmplProblem

    group, start, scanning, _meshes = _checkers(mbm_panda, mbm_problems[0])
    assert scanning.state_valid(start)
    below = ConstrainedChecker(scanning, lambda qs: qs[:, 0] < start[0] - 0.1)
    ompl = OmplProblem(below, seed=1)
    lower = start.copy()
    lower[0] -= 0.2
    assert not ompl.si.isValid(_ompl_state(ompl, start)) and ompl.si.isValid(_ompl_state(ompl, lower))
    assert not ompl.si.getMotionValidator().checkMotion(_ompl_state(ompl, lower), _ompl_state(ompl, start))


def test_a_checker_the_planner_used_is_freed_by_reference_count_alone(mbm_panda, mbm_problems):
    # The core frees retired scenes after each reply by dropping them; its checker, the callbacks
    # bound to it and the OMPL space kept for it must go then, not at some later GC pass.
    import gc
    import weakref

    from plansidecar.service.planning import planner

    group, start, scanning, _meshes = _checkers(mbm_panda, mbm_problems[2])
    goal = np.array([mbm_problems[2]["goal"][f"panda_joint{i}"] for i in range(1, 8)])
    gc.collect()
    gc.disable()
    try:
        checker = Checker(mbm_panda.kinematics, scanning.world, group, scanning.q_fixed,
                          mbm_panda.prefilter_factory(mbm_panda.kinematics, scanning.world))
        assert checker.state_valid(start) and not checker.motion_valid(start, goal)
        with checker.tentative_motions(0.04):
            assert planner.OmplProblem(checker, seed=2).plan(start, [goal], "RRTConnect", 1.0).path is not None
        alive, spaces = weakref.ref(checker), len(planner._spaces)
        del checker
        assert alive() is None and len(planner._spaces) == spaces - 1
    finally:
        gc.enable()

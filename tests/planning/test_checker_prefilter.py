"""The core's checker with the sphere prefilter scanning edges answers exactly as meshes alone."""

from __future__ import annotations

import numpy as np
from planning_support import mbm_checker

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

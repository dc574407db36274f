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

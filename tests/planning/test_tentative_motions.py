"""Plans whose first attempt checks motions at a coarse step are certified at the fine one.

A 2 cm pole stands across the straight joint-1 sweep of the panda: states 0.8 rad apart step
over it, states 0.01 rad apart do not. With the first attempt's step set that coarse, the
straight motion looks free to the planner; the trajectory returned must still go around it.
"""

from __future__ import annotations

import numpy as np
from planning_support import DenseChecker, box, job

from plansidecar.service.planning import core as core_module

POLE = box("pole", (0.02, 0.02, 0.25), (0.33, 0.0, 0.55))
START = [-1.2, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
DATA = {"joint_state": START, "target_joints": {"panda_joint1": 1.2}}
COARSE_RAD = 0.8


def _pole_checker(panda):
    j = job(panda, DATA, {"is_diff": False, "collision_objects": [POLE]})
    group = panda.kinematics.group(None)
    return panda._checker(j, group, panda._start_state(j, j.request, group))


def _straight():
    a = np.array(START)
    b = a.copy()
    b[0] = 1.2
    return a, b


def test_a_coarse_step_steps_over_the_pole_only_inside_the_block(panda):
    checker = _pole_checker(panda)
    a, b = _straight()
    assert not checker.motion_valid(a, b)
    with checker.tentative_motions(COARSE_RAD):
        assert checker.motion_valid(a, b)
        assert not checker.path_valid(np.stack([a, b]))  # paths are always checked at the fine step
    assert not checker.motion_valid(a, b)
    try:
        with checker.tentative_motions(COARSE_RAD):
            raise RuntimeError
    except RuntimeError:
        pass
    assert not checker.motion_valid(a, b)


def test_the_straight_motion_the_coarse_attempt_found_is_refused_once_and_replanned(panda, monkeypatch):
    a, b = _straight()
    dense = DenseChecker(panda, [POLE])
    home = np.array(panda.info.home)
    assert dense.trajectory_collides(panda, [[0.0, *a], [1.0, *b]], home), "the pole must block the straight motion"
    straight_timings = []
    real_gate = core_module.gate

    def gate(times, q, checker, vmax, amax):
        straight_timings.append(bool(np.allclose(q[:, 1:], a[1:])))  # only joint 1 moves
        return real_gate(times, q, checker, vmax, amax)

    monkeypatch.setattr(core_module, "PLANNING_STEP_RAD", COARSE_RAD)
    monkeypatch.setattr(core_module, "gate", gate)
    out = panda.plan(job(panda, DATA, {"is_diff": False, "collision_objects": [POLE]}))
    assert out.reply["success"], out.reply["status"]
    assert not dense.trajectory_collides(panda, out.reply["trajectory"], home)
    # the coarse attempt's straight path was timed once; the failed certification skipped the
    # rest of the timing ladder (two more timings of a path that cannot pass)
    assert straight_timings[0] and straight_timings.count(True) == 1

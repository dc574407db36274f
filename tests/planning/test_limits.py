"""Every returned trajectory respects position, velocity and acceleration limits (many random goals)."""

from __future__ import annotations

import numpy as np
from planning_support import job

from plansidecar.service.planning.gate import ACCELERATION_TOLERANCE, VELOCITY_TOLERANCE


def test_random_goals_give_trajectories_inside_every_limit(panda):
    rng = np.random.default_rng(2024)
    group = panda.kinematics.group(None)
    vmax, amax = group.velocity, group.acceleration
    successes = 0
    for k in range(12):
        goal = rng.uniform(group.lower, group.upper)
        scale = float(rng.choice([1.0, 0.5, 0.1]))
        data = {"target_joints": dict(zip(group.info.joint_names, map(float, goal), strict=True)),
                "max_velocity_scaling_factor": scale, "max_acceleration_scaling_factor": scale,
                "sample_dt": float(rng.choice([0.01, 0.02, 0.05])), "allowed_planning_time": 0.5}
        out = panda.plan(job(panda, data, seed=k))
        if not out.reply["success"]:
            assert out.reply["status"].split(":")[0] in ("goal_in_collision", "timed_out", "planning_failed")
            continue
        successes += 1
        rows = np.array(out.reply["trajectory"])
        t, q = rows[:, 0], rows[:, 1:]
        assert np.all(q >= group.lower) and np.all(q <= group.upper)
        dt = np.diff(t)
        vel = np.diff(q, axis=0) / dt[:, None]
        assert np.all(np.abs(vel) <= vmax * scale * (1 + VELOCITY_TOLERANCE))
        acc = 2 * np.diff(vel, axis=0) / (dt[:-1] + dt[1:])[:, None]
        assert np.all(np.abs(acc) <= amax * scale * (1 + ACCELERATION_TOLERANCE))
    assert successes >= 6

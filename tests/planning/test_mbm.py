"""MotionBenchMaker problems (a subset copied into tests/data) solved and checked independently."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from planning_support import job, scene_of

from plansidecar.service.scenes import SceneSnapshot


def _reference_collides(core, scene: SceneSnapshot, rows) -> bool:
    """Exact meshes vs the scene's primitives, rows interpolated at 0.005 rad (independent of the core)."""
    from plansidecar.service.planning.scene_geometry import object_shapes

    kin = core.kinematics
    geom = pin.buildGeomFromUrdfString(kin.model, kin.urdf_text, pin.COLLISION,
                                       package_dirs=list(kin.files.package_dirs))
    n = geom.ngeoms
    for obj in scene.objects:
        for shape, pose in object_shapes(obj):
            idx = geom.addGeometryObject(pin.GeometryObject(obj.id, 0, 0, pose, shape))
            for k in range(n):
                geom.addCollisionPair(pin.CollisionPair(k, idx))
    data, gdata = kin.model.createData(), pin.GeometryData(geom)
    q = np.array([r[1:] for r in rows])
    for a, b in zip(q[:-1], q[1:], strict=True):
        steps = max(1, int(np.ceil(np.max(np.abs(b - a)) / 0.005)))
        for t in np.linspace(0, 1, steps + 1):
            if pin.computeCollisions(kin.model, data, geom, gdata, a + t * (b - a), True):
                return True
    return False


def test_mbm_problems_are_solved_without_collision_or_limit_violation(mbm_panda, mbm_problems):
    names = mbm_panda.info.group("panda_arm").joint_names
    vmax = np.array(mbm_panda.info.velocity_limits)
    for i, problem in enumerate(mbm_problems):
        scene = scene_of(mbm_panda, {**problem["world"], "is_diff": False}, name=f"mbm{i}")
        data = {"joint_state": [problem["start"][j] for j in names], "target_joints": problem["goal"],
                "planning_group": "panda_arm", "allowed_planning_time": 1.0}
        out = mbm_panda.plan(job(mbm_panda, data, scene=scene, seed=i))
        assert out.reply["success"], (problem["id"], out.reply["status"])
        rows = out.reply["trajectory"]
        q = np.array([r[1:] for r in rows])
        np.testing.assert_array_equal(q[-1], [problem["goal"][j] for j in names])
        vel = np.diff(q, axis=0) / np.diff([r[0] for r in rows])[:, None]
        assert np.all(np.abs(vel) <= vmax * 1.01), problem["id"]
        assert not _reference_collides(mbm_panda, scene, rows), problem["id"]

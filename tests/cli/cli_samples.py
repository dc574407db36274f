"""Sample trajectories for the file tools (plot, view), in the format `plan -o` writes."""

from __future__ import annotations

import math

from plansidecar.service.tools.trajectory_file import JointLimits, TrajectoryFile

PANDA_ARM = [f"panda_joint{i}" for i in range(1, 8)]
PANDA_READY = [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
TABLE_WORLD = {
    "is_diff": False,
    "collision_objects": [
        {"id": "table", "primitives": [{"type": "box", "dimensions": [0.6, 1.0, 0.05]}],
         "primitive_poses": [{"position": [0.6, 0.0, 0.3], "orientation": [0, 0, 0, 1]}]},
        {"id": "can", "primitives": [{"type": "cylinder", "dimensions": [0.12, 0.03]}],
         "primitive_poses": [{"position": [0.5, 0.2, 0.4]}]},
    ],
    "attached_collision_objects": [
        {"link_name": "panda_hand", "object": {"id": "tool", "primitives": [{"type": "sphere", "dimensions": [0.03]}],
                                              "primitive_poses": [{"position": [0.0, 0.0, 0.1]}]}},
    ],
}


def smooth_panda_motion(rows: int = 121, duration_s: float = 2.0) -> TrajectoryFile:
    """A rest-to-rest move of joints 1, 2 and 4 (cosine ramp) from the panda's ready pose."""
    delta = [0.6, 0.3, 0.0, 0.4, 0.0, 0.0, 0.0]
    trajectory = []
    for k in range(rows):
        t = duration_s * k / (rows - 1)
        s = 0.5 - 0.5 * math.cos(math.pi * t / duration_s)
        trajectory.append([t, *(q + s * d for q, d in zip(PANDA_READY, delta, strict=True))])
    return TrajectoryFile(
        reply={"success": True, "status": "success", "trajectory": trajectory, "joint_names": PANDA_ARM,
               "timings": {"planning_s": 0.01}},
        robot={"name": "panda", "urdf": None, "srdf": None, "package_dirs": [], "config": None,
               "default_group": None},
        group="arm",
        limits=JointLimits(position=[(-2.8973, 2.8973)] * 7, velocity=[2.175] * 7, acceleration=[5.0] * 7),
        world_update=TABLE_WORLD,
    )


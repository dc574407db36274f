"""A real planning request that cannot succeed and so runs until its time budget ends.

The goal (the home pose turned -2.5 rad about joint 1) puts the hand inside a closed cage of
six boxes. The arm links may pass through the cage walls (allowed collisions), the hand and
fingers may not; so the goal state is collision-free, yet no motion brings the hand in from
outside, and RRTConnect searches until the budget is spent. Tests use it to keep workers busy
for a known while without any test-only code in the server.
"""

from __future__ import annotations

from typing import Any

HOME = [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
CAGE_CENTRE_M = (-0.246, -0.184, 0.54)
"""Where the hand's centre is at the goal (forward kinematics of the goal state)."""
CAGE_HALF_M = 0.17
WALL_M = 0.02
ARM_LINKS = [f"panda_link{i}" for i in range(9)]


def _walls() -> list[dict[str, Any]]:
    cx, cy, cz = CAGE_CENTRE_M
    outer = 2 * (CAGE_HALF_M + WALL_M)
    offset = CAGE_HALF_M + WALL_M / 2
    walls = []
    for axis, name in ((0, "x"), (1, "y"), (2, "z")):
        for sign, side in ((-1, "lo"), (1, "hi")):
            size = [outer, outer, outer]
            size[axis] = WALL_M
            position = [cx, cy, cz]
            position[axis] += sign * offset
            walls.append({"id": f"cage_{name}{side}", "header": {"frame_id": "panda_link0"},
                          "pose": {"position": position, "orientation": [0.0, 0.0, 0.0, 1.0]},
                          "primitives": [{"type": "box", "dimensions": size}]})
    return walls


def caged_goal(allowed_planning_time_s: float, scene: str = "cage") -> dict[str, Any]:
    """``plan`` data for a request that runs about ``allowed_planning_time_s`` and fails."""
    walls = _walls()
    return {
        "joint_state": HOME,
        "target_joints": {"panda_joint1": -2.5, **{f"panda_joint{i + 2}": v for i, v in enumerate(HOME[1:])}},
        "allowed_planning_time": allowed_planning_time_s,
        "planner_id": "RRTConnect",
        "scene": scene,
        "world_update": {
            "is_diff": False,
            "collision_objects": walls,
            "allowed_collisions": [[w["id"], link] for w in walls for link in ARM_LINKS],
        },
    }


def quick_goal(scene: str = "quick") -> dict[str, Any]:
    """``plan`` data for a short free-space motion that succeeds."""
    return {"joint_state": HOME, "target_joints": {"panda_joint1": 0.4}, "scene": scene,
            "world_update": {"is_diff": False, "collision_objects": []}}

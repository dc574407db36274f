"""Turning trajectory rows ``[t, q0, ..., qN]`` into strands-robots action dicts.

The time column is dropped (the runner schedules timing); each remaining column is keyed by
an action key, chosen in this order:

1. the ``robot_state_keys`` the caller declared, when a row is exactly that wide;
2. the ``joint_names`` the server sent with the plan, each passed through ``joint_name_map``
   (a plan covers its group, often narrower than the robot's declared keys);
3. ``joint_<i>``, when the server named no joints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from .errors import UnusablePlanError


def action_keys(
    width: int,
    joint_names: Sequence[str],
    robot_state_keys: Sequence[str] = (),
    joint_name_map: Mapping[str, str] | None = None,
) -> list[str]:
    """The key of each of ``width`` joint columns; UnusablePlanError when none is sound."""
    if robot_state_keys and len(robot_state_keys) == width:
        return list(robot_state_keys)
    if not joint_names:
        return [f"joint_{i}" for i in range(width)]
    if any(not name.strip() for name in joint_names) or len(set(joint_names)) != len(joint_names):
        raise UnusablePlanError(f"the plan reply names its joints {list(joint_names)!r}: blank or repeated names")
    if len(joint_names) != width:
        raise UnusablePlanError(
            f"the plan reply names {len(joint_names)} joints {list(joint_names)!r} for rows of "
            f"{width} joint values; the names cannot say which joint each column commands"
        )
    mapping = joint_name_map or {}
    keys = [mapping.get(name, name) for name in joint_names]
    first_source: dict[str, str] = {}
    for name, key in zip(joint_names, keys, strict=True):
        if key in first_source:
            raise UnusablePlanError(
                f"joint_name_map maps planner joints {first_source[key]!r} and {name!r} onto one "
                f"action key {key!r}; each column needs a distinct key"
            )
        first_source[key] = name
    return keys


def actions_from_trajectory(
    trajectory: Sequence[Sequence[float]],
    joint_names: Sequence[str],
    robot_state_keys: Sequence[str] = (),
    joint_name_map: Mapping[str, str] | None = None,
) -> list[dict[str, float]]:
    """One action dict per row; UnusablePlanError for a plan that would command nothing."""
    if not trajectory:
        raise UnusablePlanError(
            "the server reported success but returned no waypoint; a plan that commands nothing "
            "is a planning failure, not a no-op"
        )
    keys_by_width: dict[int, list[str]] = {}
    actions = []
    for index, row in enumerate(trajectory):
        if len(row) < 2:
            raise UnusablePlanError(
                f"trajectory row {index} carries no joint value ({list(row)!r}); rows are "
                "[t, q0, ..., qN], and a waypoint without a position commands nothing"
            )
        width = len(row) - 1
        if width not in keys_by_width:
            keys_by_width[width] = action_keys(width, joint_names, robot_state_keys, joint_name_map)
        actions.append({k: float(v) for k, v in zip(keys_by_width[width], row[1:], strict=True)})
    return actions

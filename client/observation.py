"""Reading a start state (joint positions) out of a strands-robots observation dict.

One state arrives in two shapes: the flat ``observation.state`` vector a direct caller passes
(list, tuple or numpy array), and the per-joint scalars simulators emit (``obs["joint1"]``),
each usually followed by a ``"joint1.vel"`` velocity companion. numpy is never imported:
arrays are read through their ``tolist()``.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

STATE_KEY = "observation.state"
VELOCITY_SUFFIX = ".vel"


def _is_scalar_number(value: Any) -> bool:
    # numbers.Real also covers numpy scalars (numpy registers them); bool is not a position.
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def without_velocity_companions(keys: Sequence[str]) -> list[str]:
    """Drop ``<joint>.vel`` where ``<joint>`` itself is present; a lone ``x.vel`` is kept."""
    present = set(keys)
    return [k for k in keys if not (k.endswith(VELOCITY_SUFFIX) and k[: -len(VELOCITY_SUFFIX)] in present)]


def scalar_joint_keys(observation: Mapping[str, Any], robot_state_keys: Sequence[str] = ()) -> list[str]:
    """The per-joint keys that form the state vector, in vector order.

    The declared ``robot_state_keys`` when the observation carries every one of them (used as
    declared: naming ``elbow.vel`` there is a choice, not noise); otherwise every numeric
    scalar in the observation's insertion order, minus velocity companions.
    """
    declared = list(robot_state_keys)
    if declared and all(k in observation for k in declared):
        return declared
    return without_velocity_companions([k for k, v in observation.items() if _is_scalar_number(v)])


def joint_state_from_observation(
    observation: Mapping[str, Any], robot_state_keys: Sequence[str] = ()
) -> list[float] | None:
    """The start state as plain floats, or None when the observation carries no state.

    Raises TypeError or ValueError when a value cannot be read as a number; the caller decides
    whether that degrades to None or refuses.
    """
    flat = observation.get(STATE_KEY)
    if flat is not None:
        tolist = getattr(flat, "tolist", None)
        values = tolist() if callable(tolist) else flat
        if isinstance(values, str | bytes | Mapping) or not isinstance(values, Iterable):
            raise TypeError(f"{STATE_KEY} must be a list of numbers, got {type(flat).__name__}")
        return [float(v) for v in values] or None
    keys = scalar_joint_keys(observation, robot_state_keys)
    return [float(observation[k]) for k in keys] or None

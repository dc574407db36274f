"""Per-episode state the server keeps between plans: seed sequence, epoch, robot states.

``reset(seed=S)`` starts an episode: the k-th plan after it gets seed ``derive_seed(S, k)``,
so the same requests after the same reset plan the same trajectories; without a seed the
episode gets a random one. Each reset bumps ``epoch``; workers drop their per-episode caches
when a job carries a new epoch. The last known robot state is kept per scene name (one agent
per scene), in model order, and forgotten on reset like the rest of the episode.
"""

from __future__ import annotations

import hashlib
import secrets
from collections import OrderedDict
from collections.abc import Sequence

from plansidecar.protocol.limits import MAX_SCENES

from ..planning.api import RobotInfo


def derive_seed(base: int, k: int) -> int:
    """A 31-bit seed (fits every RNG API) that depends only on (base, k)."""
    digest = hashlib.blake2b(f"{base}:{k}".encode(), digest_size=4).digest()
    return int.from_bytes(digest, "little") & 0x7FFFFFFF


class Episode:
    def __init__(self, info: RobotInfo, seed: int | None = None) -> None:
        self._info = info
        self._index = {name: i for i, name in enumerate(info.joint_names)}
        self.epoch = 0
        self._base = seed if seed is not None else secrets.randbits(32)
        self._plans = 0
        self._states: OrderedDict[str, tuple[float, ...]] = OrderedDict()

    def reset(self, seed: int | None) -> None:
        self.epoch += 1
        self._base = seed if seed is not None else secrets.randbits(32)
        self._plans = 0
        self._states.clear()

    def next_seed(self) -> int:
        seed = derive_seed(self._base, self._plans)
        self._plans += 1
        return seed

    def robot_state(self, scene: str) -> tuple[float, ...]:
        """Model order; the robot's home until a request or a plan tells otherwise."""
        return self._states.get(scene, self._info.home)

    def observe_request(self, scene: str, group: str | None, joint_state: Sequence[float] | None) -> bool:
        """Remember what a request says the robot is at: every joint, or its group's joints.

        False when ``joint_state`` fits neither (the worker refuses it; nothing kept).
        """
        if joint_state is None:
            return True
        if len(joint_state) == len(self._info.joint_names):
            self._store(scene, tuple(joint_state))
            return True
        info = self._info.group(group)
        if info is None or len(joint_state) != len(info.joint_names):
            return False
        state = list(self.robot_state(scene))
        for name, value in zip(info.joint_names, joint_state, strict=True):
            state[self._index[name]] = value
        self._store(scene, tuple(state))
        return True

    def observe_end(self, scene: str, epoch: int, end_state: Sequence[float] | None) -> None:
        """A finished plan's final state (dropped when a reset came in between)."""
        if end_state is not None and epoch == self.epoch and len(end_state) == len(self._info.joint_names):
            self._store(scene, tuple(float(v) for v in end_state))

    def _store(self, scene: str, state: tuple[float, ...]) -> None:
        self._states[scene] = state
        self._states.move_to_end(scene)
        while len(self._states) > MAX_SCENES:
            self._states.popitem(last=False)

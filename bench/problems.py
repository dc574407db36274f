"""The MotionBenchMaker problems in bench/data/mbm, and the subsets the harness runs.

Light on purpose (no Pinocchio, no coal): the concurrency suite's client processes unpickle
these problems, and a client should carry what an agent's would, pyzmq + msgpack.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

DATA_DIR = Path(__file__).resolve().parent / "data"
MBM_DIR = DATA_DIR / "mbm"
ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
SCENARIOS = ("bookshelf_small", "box", "table_pick")


@dataclass(frozen=True, slots=True)
class Problem:
    id: str
    scenario: str
    group: str
    start: tuple[float, ...]
    """The 7 arm joints, radians (the fingers in the file are fixed on the MBM panda)."""
    goal: tuple[float, ...]
    world: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "scenario": self.scenario, "group": self.group, "joint_names": list(ARM_JOINTS),
                "start": list(self.start), "goal": list(self.goal), "world": self.world}


def joint_vector(values: Mapping[str, float], names: Sequence[str] = ARM_JOINTS) -> list[float]:
    return [float(values[n]) for n in names]


def load_scenario(scenario: str, directory: Path = MBM_DIR) -> list[Problem]:
    raw = json.loads((directory / f"{scenario}.json").read_text())
    return [Problem(p["id"], scenario, p.get("group", "panda_arm"), tuple(joint_vector(p["start"])),
                    tuple(joint_vector(p["goal"])), p["world"]) for p in raw["problems"]]


def select(per_scenario: int | None = None, scenarios: Sequence[str] = SCENARIOS) -> list[Problem]:
    """The first ``per_scenario`` problems of each scenario spread evenly over it (None: all)."""
    chosen: list[Problem] = []
    for scenario in scenarios:
        problems = load_scenario(scenario)
        if per_scenario is not None and per_scenario < len(problems):
            stride = len(problems) / per_scenario
            problems = [problems[int(i * stride)] for i in range(per_scenario)]
        chosen += problems
    return chosen

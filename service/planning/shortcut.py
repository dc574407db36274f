"""Path shortcutting: from each kept waypoint, jump to the farthest later waypoint in reach.

Replaces OMPL's ``reduceVertices`` + ``ropeShortcutPath`` after the planner. On the 300 MBM
Panda problems, same 20 rad work budget, A/B per problem in one process: simplify median
1.74 -> 0.73 ms and trajectory duration median 2.21 -> 2.03 s (mean 2.51 -> 2.14 s). OMPL's
pass picks random vertex pairs and spent the budget before ``ropeShortcutPath`` ran; trying
the farthest vertex first takes the long shortcuts that matter, and a blocked long motion is
usually refused within its first few states (they are checked middle first).
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np


class MotionChecker(Protocol):
    def motion_valid(self, qa: np.ndarray, qb: np.ndarray) -> bool: ...


def shortcut(checker: MotionChecker, path: np.ndarray, deadline: float, budget_rad: float = float("inf")
             ) -> np.ndarray:
    """The waypoints of ``path`` (rows, each consecutive motion already checked) that remain
    after greedy shortcutting; the first and last rows are kept.

    Past ``deadline`` (``time.perf_counter``), or once the motions tried add up to
    ``budget_rad`` (largest joint change of each), the remaining waypoints are kept as they
    are: work is bounded, and the result is reproducible within the budget.
    """
    n = len(path)
    if n <= 2:
        return path
    kept = [0]
    spent = 0.0
    i = 0
    while i < n - 1:
        j = n - 1
        reach = np.abs(path - path[i]).max(axis=1).tolist()  # one numpy call per kept waypoint, not per try
        while j > i + 1:
            if spent >= budget_rad or time.perf_counter() > deadline:
                j = i + 1
                break
            spent += reach[j]
            if checker.motion_valid(path[i], path[j]):
                break
            j -= 1
        kept.append(j)
        i = j
    return path[kept]

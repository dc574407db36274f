"""Counters shared by the parts of a running server (read by ``ping`` and the logs)."""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field


@dataclass(slots=True)
class ServerState:
    started_at: float = field(default_factory=time.monotonic)
    """time.monotonic() at startup."""
    requests: int = 0
    """Requests answered (every kind, refused ones included)."""
    by_code: Counter[str] = field(default_factory=Counter)
    """Replies by status or error code."""
    plan_tasks: set[object] = field(default_factory=set)
    """Plan requests accepted and not answered yet (asyncio tasks)."""

    @property
    def uptime_s(self) -> float:
        return time.monotonic() - self.started_at

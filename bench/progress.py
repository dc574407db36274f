"""A one-line progress bar on stderr (no dependency; silent when stderr is not a terminal
except for a line every 10 %)."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int, label: str) -> None:
        self.total = max(total, 1)
        self.label = label
        self.done = 0
        self.failed = 0
        self._start = time.monotonic()
        self._tty = sys.stderr.isatty()
        self._last_decile = -1

    def step(self, ok: bool = True) -> None:
        self.done += 1
        self.failed += not ok
        if self._tty:
            width = 30
            filled = int(width * self.done / self.total)
            bar = "#" * filled + "." * (width - filled)
            sys.stderr.write(f"\r{self.label:<18} [{bar}] {self.done}/{self.total} "
                             f"failed {self.failed} {time.monotonic() - self._start:6.1f} s")
            sys.stderr.flush()
        else:
            decile = 10 * self.done // self.total
            if decile != self._last_decile:
                self._last_decile = decile
                sys.stderr.write(f"{self.label}: {self.done}/{self.total} failed {self.failed} "
                                 f"({time.monotonic() - self._start:.1f} s)\n")

    def close(self) -> None:
        if self._tty:
            sys.stderr.write("\n")
            sys.stderr.flush()

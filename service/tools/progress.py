"""Progress on stderr for steps that take seconds (loading a robot, planning).

On a terminal the line ticks with the elapsed time; elsewhere (pipes, CI logs, tests) the
step is announced once, so captured output stays one line per step.
"""

from __future__ import annotations

import sys
import threading
import time
from types import TracebackType
from typing import TextIO

TICK_S = 0.2


class Progress:
    """``with Progress("planning"):`` -- shows ``planning ... 1.4 s`` while the block runs."""

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.elapsed_s = 0.0
        self._start = 0.0
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        self._live = bool(getattr(self.stream, "isatty", lambda: False)())

    def __enter__(self) -> Progress:
        self._start = time.monotonic()
        if self._live:
            self._thread = threading.Thread(target=self._tick, name="progress", daemon=True)
            self._thread.start()
        else:
            print(f"{self.label} ...", file=self.stream, flush=True)
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.elapsed_s = time.monotonic() - self._start
        self._done.set()
        if self._thread is not None:
            self._thread.join()
            end = "done" if kind is None else "failed"
            self.stream.write(f"\r{self.label} ... {end} ({self.elapsed_s:.1f} s)\x1b[K\n")
            self.stream.flush()

    def _tick(self) -> None:
        while not self._done.wait(TICK_S):
            self.stream.write(f"\r{self.label} ... {time.monotonic() - self._start:.1f} s\x1b[K")
            self.stream.flush()

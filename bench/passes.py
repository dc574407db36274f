"""How the server's passes over the MBM problems are cut up and spread through mplib's run.

The server plans the 300 problems in ~3 s and mplib in ~2 min, and this VM's speed drifts by
up to 2x within a minute. Whole passes spread between a few mplib segments still sampled a
few 3 s windows against mplib's minutes (runs 35-38: one pass at 10.8 ms median, the other
two at 6.6 ms). Cut into parts, one after every mplib segment, the server's plans are taken
across the same minutes as mplib's, which is what a ratio of the two medians assumes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")

PARTS_PER_PASS = 2
"""Parts each server pass is cut into when mplib runs: 3 passes give 6 parts between 5 mplib
segments (~25 s each), every part ~150 plans (~1.5 s)."""


@dataclass(frozen=True, slots=True)
class Part(Generic[T]):
    pass_number: int
    """1 for the first pass over the problems."""
    problems: list[T]
    """A contiguous slice of the problems, in order; a pass's parts together are all of them."""


def contiguous_chunks(items: Sequence[T], count: int) -> list[list[T]]:
    """``items`` in order, cut into at most ``count`` contiguous chunks of equal size but the
    last (fewer when there are fewer items than chunks; one empty chunk for no items)."""
    if count < 1:
        raise ValueError("count must be >= 1")
    size = max(1, -(-len(items) // count))
    return [list(items[i:i + size]) for i in range(0, len(items), size)] or [[]]


def server_parts(problems: Sequence[T], passes: int, parts_per_pass: int) -> list[Part[T]]:
    """``passes`` passes over ``problems``, each cut into ``parts_per_pass`` contiguous parts."""
    if passes < 1 or parts_per_pass < 1:
        raise ValueError("passes and parts_per_pass must be >= 1")
    slices = contiguous_chunks(problems, parts_per_pass)
    return [Part(k, s) for k in range(1, passes + 1) for s in slices]


def run_in_segments(items: Sequence[T], segments: int, run: Callable[[list[T]], None],
                    between: Callable[[], None]) -> None:
    """``run`` each of up to ``segments`` contiguous chunks of ``items`` in order, with
    ``between()`` after every chunk but the last (mplib's run, with server parts between)."""
    chunks = [c for c in contiguous_chunks(items, segments) if c]
    for k, chunk in enumerate(chunks):
        run(chunk)
        if k < len(chunks) - 1:
            between()


IN_PROCESS_PROBE = "in-process core"
"""The speed probe's label before the in-process core's run."""


def part_label(number: int) -> str:
    """The speed probe's label before server part ``number`` (1-based, in run order)."""
    return f"server part {number}"

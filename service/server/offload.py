"""Decoding and validating large request bodies on one helper thread, off the event loop.

A body near the message limit costs about a second of pure-Python work to decode, depth-check
and validate (a 4 MB mesh of 10^6 triangles: ~1.5 s to decode alone). On the event loop that
would stall ``ping`` and every other client -- and decoding happens before the token is checked,
so any peer could do it. On a helper thread the loop keeps running: the GIL is handed over
every few milliseconds while the helper runs Python code.

One thread, and at most :data:`MAX_WAITING` large bodies held at once: past that a large body is
answered ``overloaded`` at once (its ``request_id`` read by a cheap skip-parse), so a flood of big
messages costs bounded memory and never queues without limit.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

import msgpack

from plansidecar.protocol import request_id_of
from plansidecar.protocol.limits import MAX_ARRAY_LEN, MAX_STR_LEN

T = TypeVar("T")

LARGE_BODY_BYTES = 64 * 1024
"""Bodies above this are decoded off the loop (worst case ~25 ms of work at this size)."""
MAX_WAITING = 8
"""Large bodies being decoded or waiting for the helper thread; one more is ``overloaded``."""


class Offload:
    def __init__(self) -> None:
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plansidecar-decode")
        self.waiting = 0

    @property
    def full(self) -> bool:
        return self.waiting >= MAX_WAITING

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        """``fn(*args)`` on the helper thread."""
        self.waiting += 1
        try:
            return await asyncio.get_running_loop().run_in_executor(self._executor, fn, *args)
        finally:
            self.waiting -= 1

    def close(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)


def peek_request_id(body: bytes) -> Any:
    """The ``request_id`` of a msgpack map body without building its other values (None if unreadable)."""
    unpacker = msgpack.Unpacker(raw=False, max_buffer_size=len(body) + 1, max_str_len=MAX_STR_LEN,
                                max_bin_len=MAX_STR_LEN, max_array_len=MAX_ARRAY_LEN,
                                max_map_len=MAX_ARRAY_LEN, max_ext_len=0)
    unpacker.feed(body)
    try:
        for _ in range(unpacker.read_map_header()):
            if unpacker.unpack() == "request_id":
                return request_id_of({"request_id": unpacker.unpack()})
            unpacker.skip()
    except (ValueError, TypeError, msgpack.UnpackException, StopIteration):
        return None
    return None

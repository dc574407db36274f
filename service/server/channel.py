"""The server's end of a worker pipe, read and written without ever blocking the event loop.

A worker writes each answer with ``Connection.send`` (a 4-byte length header, then the
pickle) in blocking mode. On the server side the descriptor must be non-blocking, because
the event loop watches it; but then ``Connection.recv`` can meet an empty pipe halfway
through a large answer and raise ``BlockingIOError`` — which looked like a dead worker and
got live workers killed (bench/RESULTS.md records the strace). So this end keeps its own
buffers: it reads whatever bytes are there, hands over only whole messages, and queues
writes that the pipe cannot take yet behind ``add_writer``. The framing is exactly
``multiprocessing.connection``'s, so the worker keeps using a plain ``Connection``.

Pickle crosses this pipe only between the server and the worker processes it spawned.
"""

from __future__ import annotations

import asyncio
import os
import pickle
import struct
from collections.abc import Callable
from multiprocessing.connection import Connection
from multiprocessing.reduction import ForkingPickler
from typing import Any

_READ_CHUNK = 1 << 20


def frame(payload: bytes) -> bytes:
    """``payload`` with the length header ``Connection.recv_bytes`` expects."""
    if len(payload) > 0x7FFFFFFF:
        return struct.pack("!iQ", -1, len(payload)) + payload
    return struct.pack("!i", len(payload)) + payload


class WorkerChannel:
    def __init__(self, conn: Connection, loop: asyncio.AbstractEventLoop,
                 on_message: Callable[[Any], None], on_closed: Callable[[str], None]) -> None:
        self._conn = conn
        self._fd = conn.fileno()
        self._loop = loop
        self._on_message = on_message
        self._on_closed = on_closed
        self._inbox = bytearray()
        self._outbox = bytearray()
        self._writing = False
        self.open = True
        os.set_blocking(self._fd, False)
        loop.add_reader(self._fd, self.drain)

    def send(self, message: Any) -> None:
        self.send_bytes(ForkingPickler.dumps(message))

    def send_bytes(self, payload: bytes) -> None:
        if not self.open:
            raise BrokenPipeError("worker channel is closed")
        self._outbox += frame(payload)
        self._flush()

    def drain(self) -> None:
        """Read what the pipe holds and deliver every complete message, in order."""
        eof = False
        while self.open:
            try:
                chunk = os.read(self._fd, _READ_CHUNK)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                eof = True
                break
            if not chunk:
                eof = True
                break
            self._inbox += chunk
        while self.open:
            message = self._next_message()
            if message is None:
                break
            self._on_message(pickle.loads(message))
        if eof and self.open:
            self._on_closed("pipe closed")

    def close(self) -> None:
        if not self.open:
            return
        self.open = False
        self._loop.remove_reader(self._fd)
        if self._writing:
            self._loop.remove_writer(self._fd)
            self._writing = False
        self._conn.close()

    def _next_message(self) -> bytes | None:
        if len(self._inbox) < 4:
            return None
        (size,) = struct.unpack_from("!i", self._inbox)
        start = 4
        if size == -1:
            if len(self._inbox) < 12:
                return None
            (size,) = struct.unpack_from("!Q", self._inbox, 4)
            start = 12
        end = start + size
        if len(self._inbox) < end:
            return None
        message = bytes(self._inbox[start:end])
        del self._inbox[:end]
        return message

    def _flush(self) -> None:
        while self._outbox and self.open:
            try:
                written = os.write(self._fd, self._outbox)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self._on_closed("pipe broke on send")
                return
            del self._outbox[:written]
        if not self.open:
            return
        if self._outbox and not self._writing:
            self._loop.add_writer(self._fd, self._flush)
            self._writing = True
        elif not self._outbox and self._writing:
            self._loop.remove_writer(self._fd)
            self._writing = False

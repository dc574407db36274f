"""The server's end of a worker pipe delivers whole messages, however the bytes arrive.

Regression: ``Connection.recv`` on the loop's non-blocking descriptor raised
``BlockingIOError`` halfway through answers larger than the pipe buffer, and the pool took
that for a dead worker and killed it (6 of 200 MBM plans).
"""

from __future__ import annotations

import asyncio
import multiprocessing
from multiprocessing.connection import Connection

import uvloop

from plansidecar.service.server.channel import WorkerChannel

MESSAGES = 400
SIZE = 40_000  # bytes, larger than a socket pipe's buffer


def _echo_sizes_then_stream(conn: Connection) -> None:
    job = conn.recv()
    conn.send(("got", len(job)))
    for i in range(MESSAGES):
        conn.send((i, b"x" * SIZE))
    conn.close()


async def _exchange() -> tuple[list[object], list[str]]:
    ctx = multiprocessing.get_context("spawn")
    parent, child = ctx.Pipe(duplex=True)
    process = ctx.Process(target=_echo_sizes_then_stream, args=(child,), daemon=True)
    process.start()
    child.close()
    loop = asyncio.get_running_loop()
    received: list[object] = []
    closed: list[str] = []
    done = loop.create_future()

    def on_closed(reason: str) -> None:
        closed.append(reason)
        channel.close()
        done.set_result(None)

    channel = WorkerChannel(parent, loop, received.append, on_closed)
    channel.send(b"j" * 5_000_000)  # far larger than the pipe takes in one write
    await asyncio.wait_for(done, 60)
    process.join(10)
    return received, closed


def test_large_messages_in_both_directions_arrive_whole_and_in_order() -> None:
    received, closed = uvloop.run(_exchange())
    assert received[0] == ("got", 5_000_000)
    streamed = received[1:]
    assert [m[0] for m in streamed] == list(range(MESSAGES))
    assert all(len(m[1]) == SIZE for m in streamed)
    assert closed == ["pipe closed"]

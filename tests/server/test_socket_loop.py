"""The server's socket loop on ZMQ_FD, on real sockets and uvloop: ZMQ_FD is edge-triggered, so
a message must be read even when a send (not the descriptor) was the last to see it arrive."""

from __future__ import annotations

import asyncio
import time

import uvloop
import zmq
from server_peers import free_port

from plansidecar.service.server.config import ServerConfig
from plansidecar.service.server.server import Server


class _Recorder:
    """Stands in for the dispatcher: the loop under test only has to hand messages over."""

    def __init__(self) -> None:
        self.bodies: list[bytes] = []
        self.identity = b""

    def on_message(self, frames: list[zmq.Frame]) -> None:
        self.identity = frames[0].bytes
        self.bodies.append(frames[-1].bytes)

    def close(self) -> None:
        pass


async def _until(condition, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        await asyncio.sleep(0.01)
    return condition()


def test_a_message_whose_arrival_a_send_took_in_is_still_read() -> None:
    port = free_port()
    server = Server(ServerConfig(port=port))
    recorder = _Recorder()
    peer = zmq.Context.instance().socket(zmq.DEALER)
    peer.setsockopt(zmq.LINGER, 0)

    async def scenario() -> None:
        server._bind()
        server._dispatcher = recorder  # type: ignore[assignment]
        server._start_receiving()
        try:
            peer.connect(f"tcp://127.0.0.1:{port}")
            peer.send_multipart([b"", b"first"])
            assert await _until(lambda: recorder.bodies == [b"first"])
            # The loop does not run while the second message arrives; the send that comes next
            # takes in the command announcing it, and the descriptor never signals for it. (The
            # reply goes to a peer that is gone, so ZMQ drops it and no later command from the
            # I/O thread wakes the descriptor by chance.)
            peer.send_multipart([b"", b"second"])
            time.sleep(0.3)
            server._send([b"a-peer-that-left", b"", b"reply"])
            assert await _until(lambda: recorder.bodies == [b"first", b"second"], 3.0), recorder.bodies
        finally:
            await server._close()

    try:
        uvloop.run(scenario())
    finally:
        peer.close(0)

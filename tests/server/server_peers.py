"""Raw ZMQ peers for server tests: the two socket kinds real clients use, sending exact frames."""

from __future__ import annotations

from typing import Any

import msgpack
import zmq


def packed(value: Any) -> bytes:
    return msgpack.packb(value, use_bin_type=True)


def unpacked(body: bytes) -> Any:
    return msgpack.unpackb(body, raw=False)


class Peer:
    """A REQ or DEALER socket connected to a server; closed by ``with`` or ``close()``."""

    def __init__(self, endpoint: str, kind: int = zmq.DEALER) -> None:
        self.socket = zmq.Context.instance().socket(kind)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(endpoint)

    def send_frames(self, frames: list[bytes]) -> None:
        self.socket.send_multipart(frames)

    def send(self, message: Any, delimiter: bool = True) -> None:
        """A msgpack body; DEALER peers add REQ's empty delimiter when ``delimiter``."""
        body = message if isinstance(message, bytes) else packed(message)
        if self.socket.type == zmq.REQ:
            self.socket.send(body)
        else:
            self.socket.send_multipart([b"", body] if delimiter else [body])

    def receive_frames(self, timeout_ms: int = 10_000) -> list[bytes]:
        if not self.socket.poll(timeout_ms, zmq.POLLIN):
            raise TimeoutError(f"no reply within {timeout_ms} ms")
        return self.socket.recv_multipart()

    def receive(self, timeout_ms: int = 10_000) -> dict[str, Any]:
        return unpacked(self.receive_frames(timeout_ms)[-1])

    def call(self, message: Any, timeout_ms: int = 10_000, delimiter: bool = True) -> dict[str, Any]:
        self.send(message, delimiter)
        return self.receive(timeout_ms)

    def close(self) -> None:
        self.socket.close(0)

    def __enter__(self) -> Peer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def error_code(reply: dict[str, Any]) -> str:
    return str(reply["error"]).split(":", 1)[0]


def status_code(reply: dict[str, Any]) -> str:
    return str(reply["status"]).split(":", 1)[0]


def free_port() -> int:
    """A TCP port nobody listens on right now (nothing is sent to it by this call)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(condition, timeout_s: float = 20.0, what: str = "condition") -> None:
    """Poll ``condition()`` (every 20 ms) until true; AssertionError after ``timeout_s``."""
    import time

    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not reached within {timeout_s} s")
        time.sleep(0.02)

"""A scripted ZMQ ROUTER peer on loopback, for the replies a real plansidecar server never sends.

The real server answers every well-formed request with a well-formed reply, so the client's
handling of garbage bytes, non-map values, replies without request_id, or a "successful" plan
with an empty trajectory can only be exercised against a peer that sends them. It is a real
socket on 127.0.0.1; it also records every request it receives, which is how tests show that
a refused request was never sent.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import msgpack
import zmq

Reply = Callable[[dict[str, Any]], bytes | None]
"""request map -> reply body (None: send nothing)."""


def packed(reply: Any) -> bytes:
    return msgpack.packb(reply, use_bin_type=True)


def echoing(fields: dict[str, Any]) -> Reply:
    """Answer each request with ``fields`` plus the request's own request_id."""
    return lambda request: packed({**fields, "request_id": request.get("request_id")})


class ScriptedPeer:
    def __init__(self, reply: Reply, *, delimiter: bool = True) -> None:
        """``delimiter=False`` answers ``[identity, body]``, dropping the request's empty frame."""
        self._reply = reply
        self._delimiter = delimiter
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.ROUTER)
        self._socket.setsockopt(zmq.LINGER, 0)
        port = self._socket.bind_to_random_port("tcp://127.0.0.1")
        self.endpoint = f"tcp://127.0.0.1:{port}"
        self.port = port
        self.requests: list[dict[str, Any]] = []
        self.envelopes: list[list[bytes]] = []
        """The frames between the identity and the body of each request."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        poller = zmq.Poller()
        poller.register(self._socket, zmq.POLLIN)
        while not self._stop.is_set():
            if not poller.poll(20):
                continue
            frames = self._socket.recv_multipart()
            request = msgpack.unpackb(frames[-1], raw=False)
            self.requests.append(request)
            self.envelopes.append(frames[1:-1])
            body = self._reply(request)
            if body is not None:
                envelope = frames[:-1] if self._delimiter else frames[:1]
                self._socket.send_multipart([*envelope, body])

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self._socket.close(linger=0)
        self._context.term()

    def __enter__(self) -> ScriptedPeer:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

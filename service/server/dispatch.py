"""From ROUTER frames to exactly one reply: decode, authorize, route, answer, log.

Every message that reaches the server is answered once, with the envelope it came with --
also a malformed, unauthorized or refused one, because a REQ peer that misses one reply is
stuck for good. The reply echoes ``request_id`` whenever one can be read, even from a request
refused for another field.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from typing import Any

import zmq

from plansidecar.protocol import (
    Envelope,
    ErrorCode,
    ProtocolError,
    decode,
    encode,
    error_reply,
    parse_request,
    request_id_of,
    split_frames,
)

from . import log
from .auth import TokenGate
from .handlers import Answer, Handlers, reply_code
from .offload import LARGE_BODY_BYTES, Offload, peek_request_id
from .reply_body import with_request_id
from .state import ServerState

logger = logging.getLogger("plansidecar.dispatch")

SendReply = Callable[[list[bytes]], None]


class Dispatcher:
    def __init__(self, handlers: Handlers, gate: TokenGate, state: ServerState, send: SendReply,
                 max_message_bytes: int) -> None:
        self._handlers = handlers
        self._gate = gate
        self._state = state
        self._send = send
        self._max_bytes = max_message_bytes
        self._offload = Offload()
        self.closing = False
        """Set on shutdown: new requests are answered ``shutting_down``."""

    def on_message(self, frames: list[zmq.Frame]) -> None:
        """Answer one ROUTER message (ping and reset now; plan, and any large body, from a task)."""
        received_at = time.monotonic()
        peer_address = _peer_address(frames[0])
        incoming = split_frames([f.bytes for f in frames])
        facts: dict[str, Any] = {"peer": log.peer_id(incoming.envelope.identity),
                                 "bytes": sum(len(f) for f in frames[1:])}
        if incoming.body is None:
            after = len(frames) - len(incoming.envelope.routing)
            self._finish(incoming.envelope, error_reply(
                ErrorCode.MALFORMED, f"expected one body frame after the envelope, got {after}"),
                None, received_at, facts)
            return
        if len(incoming.body) > LARGE_BODY_BYTES:
            self._on_large(incoming.envelope, incoming.body, peer_address, received_at, facts)
            return
        try:
            value = decode(incoming.body, self._max_bytes)
        except ProtocolError as exc:
            self._finish(incoming.envelope, error_reply(exc.code, exc.detail), None, received_at, facts)
            return
        self._route(incoming.envelope, value, peer_address, received_at, facts, large=False)

    def _on_large(self, envelope: Envelope, body: bytes, peer_address: str | None, received_at: float,
                  facts: dict[str, Any]) -> None:
        """Decode a large body on the helper thread, then route it as any other (see :mod:`.offload`)."""
        if self._offload.full:
            self._finish(envelope, error_reply(ErrorCode.OVERLOADED, "too many large requests being decoded"),
                         peek_request_id(body), received_at, facts)
            return

        async def decode_then_route() -> None:
            try:
                value = await self._offload.run(decode, body, self._max_bytes)
            except ProtocolError as exc:
                self._finish(envelope, error_reply(exc.code, exc.detail), peek_request_id(body), received_at, facts)
                return
            except asyncio.CancelledError:
                self._finish(envelope, error_reply(ErrorCode.SHUTTING_DOWN), peek_request_id(body), received_at,
                             facts)
                raise
            self._route(envelope, value, peer_address, received_at, facts, large=True)

        self._track(decode_then_route())

    def _route(self, envelope: Envelope, value: Any, peer_address: str | None, received_at: float,
               facts: dict[str, Any], large: bool) -> None:
        request_id = request_id_of(value)
        try:
            request = parse_request(value)
        except ProtocolError as exc:
            self._finish(envelope, error_reply(exc.code, exc.detail), request_id, received_at, facts)
            return
        facts["endpoint"] = request.endpoint
        verdict = self._gate.check(request.api_token, peer_address or facts["peer"])
        if verdict != "ok":
            reply = (error_reply(ErrorCode.UNAUTHORIZED) if verdict == "unauthorized"
                     else error_reply(ErrorCode.RATE_LIMITED, "too many bad api tokens; retry later"))
            self._finish(envelope, reply, request_id, received_at, facts)
        elif self.closing:
            self._finish(envelope, error_reply(ErrorCode.SHUTTING_DOWN), request_id, received_at, facts)
        elif request.endpoint == "ping":
            self._finish(envelope, self._handlers.ping().reply, request_id, received_at, facts)
        elif request.endpoint == "reset":
            answer = self._handlers.reset(request.data)
            self._finish(envelope, answer.reply, request_id, received_at, {**facts, **answer.facts})
        else:
            self._track(self._plan(envelope, request.data, request_id, received_at, facts,
                                   self._offload if large else None))

    def _track(self, coro: Any) -> None:
        """Run ``coro`` as a task that shutdown waits for (it owes a peer its one reply)."""
        task = asyncio.get_running_loop().create_task(coro)
        self._state.plan_tasks.add(task)
        task.add_done_callback(self._state.plan_tasks.discard)

    async def _plan(self, envelope: Envelope, data: Any, request_id: Any, received_at: float,
                    facts: dict[str, Any], offload: Offload | None) -> None:
        try:
            answer = await self._handlers.plan(data, offload)
        except asyncio.CancelledError:
            answer = Answer(error_reply(ErrorCode.SHUTTING_DOWN))
            self._finish(envelope, answer.reply, request_id, received_at, facts)
            raise
        except Exception:  # noqa: BLE001 - a bug answers internal_error; the server keeps serving
            logger.exception("plan handler failed")
            answer = Answer(error_reply(ErrorCode.INTERNAL_ERROR, "server"))
        self._finish(envelope, answer.reply, request_id, received_at, {**facts, **answer.facts}, answer.body)

    def close(self) -> None:
        self._offload.close()

    def _finish(self, envelope: Envelope, reply: dict[str, Any], request_id: Any, received_at: float,
                facts: dict[str, Any], packed: bytes | None = None) -> None:
        """``packed``: the reply as a worker packed it (``reply`` is then only its summary)."""
        if request_id is not None:
            reply = {**reply, "request_id": request_id}
        try:
            if packed is None:
                body = encode(reply)
            else:
                body = packed if request_id is None else with_request_id(packed, request_id)
        except (TypeError, ValueError):
            logger.exception("reply not encodable")
            body = encode({**error_reply(ErrorCode.INTERNAL_ERROR, "reply_not_encodable"),
                           **({"request_id": request_id} if request_id is not None else {})})
        self._send(envelope.reply(body))
        code = reply_code(reply)
        self._state.requests += 1
        self._state.by_code[code] += 1
        facts.setdefault("endpoint", None)
        log.request_line({"endpoint": facts.pop("endpoint") or "-", "code": code, "rid": request_id,
                          "total_ms": 1000 * (time.monotonic() - received_at), **facts})


def _peer_address(frame: zmq.Frame) -> str | None:
    try:
        return frame.get("Peer-Address")
    except (zmq.ZMQError, AttributeError):
        return None

"""The running server: ``startup()``, ``main_loop()``, ``shutdown()``, as uvicorn does it.

Signal handlers only set ``should_exit`` (a second signal sets ``force_exit``). Shutdown then
answers every new request ``shutting_down``, waits (bounded) for the accepted plans, answers
those still open ``shutting_down``, stops the workers, and flushes the socket.
"""

from __future__ import annotations

import asyncio
import logging
import signal
import sys

import zmq

from plansidecar.protocol import ErrorCode, encode, error_reply, split_frames

from . import realtime
from .auth import TokenGate
from .config import ConfigError, ServerConfig
from .dispatch import Dispatcher
from .handlers import Handlers
from .preempt_tick import PreemptTick, PreemptTickError
from .state import ServerState
from .workers import WorkerPool, WorkerStartError

logger = logging.getLogger("plansidecar.server")

SEND_LINGER_MS = 1000
"""How long closing the socket may wait to flush replies already queued."""
RECEIVE_BATCH = 64
"""Messages taken per wake-up before the loop runs its other callbacks (worker answers, timers)."""


class Server:
    def __init__(self, config: ServerConfig) -> None:
        self.config = config
        self.state = ServerState()
        self.should_exit = False
        self.force_exit = False
        self._exit = asyncio.Event()
        self._force = asyncio.Event()
        self._context: zmq.Context[zmq.Socket[bytes]] | None = None
        self._socket: zmq.Socket[bytes] | None = None
        self._pool: WorkerPool | None = None
        self._tick: PreemptTick | None = None
        self._dispatcher: Dispatcher | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._reading = False
        self._drain_scheduled = False

    async def serve(self) -> int:
        """Run until SIGTERM/SIGINT; 0 after a clean drain, 1 if startup failed or exit was forced."""
        self._install_signal_handlers()
        try:
            await self.startup()
        except (ConfigError, WorkerStartError) as exc:
            print(f"plansidecar serve: {exc}", file=sys.stderr)
            await self._close()
            return 1
        await self.main_loop()
        await self.shutdown()
        return 1 if self.force_exit else 0

    async def startup(self) -> None:
        config = self.config
        config.validate()
        if not config.loopback and not config.api_token:
            logger.warning("serving %s without an api token (--insecure): anyone who reaches it may plan",
                           config.endpoint)
        self._bind_maybe_realtime()  # before loading workers, so a taken port fails at once
        self._start_preempt_tick()  # likewise a missing privilege
        self._pool = WorkerPool(config.robot, config.worker_count, config.max_queue, log_level=config.log_level,
                                linger_s=config.worker_linger_ms / 1000,
                                on_dispatch=self._tick.busy if self._tick is not None else None)
        info = await self._pool.start(config.worker_start_timeout_s)
        handlers = Handlers(config, self._pool, info, self.state)
        gate = TokenGate(config.api_token, config.bad_token_limit, config.bad_token_window_s)
        self._dispatcher = Dispatcher(handlers, gate, self.state, self._send, config.max_message_bytes)
        self._start_receiving()
        curve = config.curve_public_key
        print(f"plansidecar: serving {info.name} on {config.endpoint} with {config.worker_count} workers"
              f"{' (api token required)' if gate.enabled else ''}"
              f"{f' (CURVE encrypted, server public key {curve})' if curve else ''}", flush=True)
        logger.info("ready robot=%s endpoint=%s workers=%d max_queue=%d auth=%s curve=%s realtime_priority=%d "
                    "preempt_tick_ms=%g", info.name, config.endpoint, config.worker_count, config.max_queue,
                    gate.enabled, curve is not None, config.realtime_priority, config.preempt_tick_ms)

    async def main_loop(self) -> None:
        await self._exit.wait()

    async def shutdown(self) -> None:
        logger.info("shutting down: %d plan requests in flight", len(self.state.plan_tasks))
        if self._dispatcher is not None:
            self._dispatcher.closing = True
        pending = set(self.state.plan_tasks)
        if pending and not self.force_exit:
            drained = asyncio.gather(*pending, return_exceptions=True)
            force = asyncio.ensure_future(self._force.wait())
            await asyncio.wait({drained, force}, timeout=self.config.shutdown_timeout_s,
                               return_when=asyncio.FIRST_COMPLETED)
            force.cancel()
        if self._pool is not None:
            # Whatever is still open gets its one reply now.
            self._pool.fail_all(error_reply(ErrorCode.SHUTTING_DOWN, "server stopped before the plan finished"))
        if self.state.plan_tasks:
            await asyncio.wait(set(self.state.plan_tasks), timeout=1.0)
        await self._close()
        logger.info("stopped after %d requests", self.state.requests)

    def handle_exit(self, signum: int) -> None:
        if self.should_exit:
            self.force_exit = True
            self._force.set()
        self.should_exit = True
        self._exit.set()
        logger.info("received %s%s", signal.Signals(signum).name, " again: forcing exit" if self.force_exit else "")

    # -- parts ----------------------------------------------------------------------------------------

    def _install_signal_handlers(self) -> None:
        loop = asyncio.get_running_loop()
        for signum in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(signum, self.handle_exit, signum)

    def _bind_maybe_realtime(self) -> None:
        """Bind; with --realtime-priority the ZMQ I/O threads start (at bind) under SCHED_RR,
        and so does this, the event loop's thread, without passing it to the workers."""
        priority = self.config.realtime_priority
        if not priority:
            self._bind()
            return
        try:
            realtime.apply_to_threads(priority, self._bind)
        except realtime.RealtimeError as exc:
            raise ConfigError(f"--realtime-priority {priority}: {exc}") from exc

    def _start_preempt_tick(self) -> None:
        period_ms = self.config.preempt_tick_ms
        if not period_ms:
            return
        try:
            self._tick = PreemptTick.start(period_ms, lambda: self._pool.running if self._pool is not None else 0)
        except PreemptTickError as exc:
            raise ConfigError(f"--preempt-tick {period_ms:g}: {exc}") from exc

    def _bind(self) -> None:
        config = self.config
        self._context = zmq.Context()
        sock = self._context.socket(zmq.ROUTER)
        sock.setsockopt(zmq.ROUTER_MANDATORY, 0)  # a reply to a vanished peer is dropped, not an error
        sock.setsockopt(zmq.MAXMSGSIZE, config.max_message_bytes)
        sock.setsockopt(zmq.LINGER, SEND_LINGER_MS)
        if config.ipv6:
            sock.setsockopt(zmq.IPV6, 1)
        if config.curve_secret_key is not None:
            # Encrypts every connection; a peer without our public key fails the handshake inside
            # libzmq and never reaches the dispatcher. No ZAP handler: any client keypair may
            # connect, the api token still says who may plan.
            sock.curve_server = True
            sock.curve_secretkey = config.curve_secret_key.encode("ascii")
        try:
            sock.bind(config.endpoint)
        except zmq.ZMQError as exc:
            sock.close(0)
            raise ConfigError(f"cannot bind {config.endpoint}: {exc}") from exc
        self._socket = sock

    # A plain socket driven by the loop's reader on its ZMQ_FD, not zmq.asyncio: the futures
    # and event bookkeeping of zmq.asyncio were a third of the event loop's busy samples under
    # load (py-spy; ~10 % of its CPU per plan, bench/RESULTS.md session 8). ZMQ_FD is
    # edge-triggered: it signals when the socket's events change, so every wake-up reads until
    # EAGAIN, and every send (which takes in the commands that announce new messages, leaving
    # the FD quiet) checks for messages left unread.

    def _start_receiving(self) -> None:
        assert self._socket is not None
        self._loop = asyncio.get_running_loop()
        self._loop.add_reader(self._socket.FD, self._drain)
        self._reading = True
        self._schedule_drain()  # messages that arrived before the reader was added

    def _stop_receiving(self) -> None:
        if self._reading and self._loop is not None and self._socket is not None:
            self._loop.remove_reader(self._socket.FD)
        self._reading = False

    def _schedule_drain(self) -> None:
        if not self._drain_scheduled and self._loop is not None:
            self._drain_scheduled = True
            self._loop.call_soon(self._drain)

    def _send(self, frames: list[bytes]) -> None:
        sock = self._socket
        if sock is None or sock.closed:
            return
        try:
            # ROUTER never blocks a send: without ROUTER_MANDATORY a full or vanished peer's
            # reply is dropped by ZMQ.
            sock.send_multipart(frames, zmq.NOBLOCK)
        except zmq.ZMQError as exc:
            logger.warning("reply not sent: %s", exc)
        if self._reading and sock.getsockopt(zmq.EVENTS) & zmq.POLLIN:
            self._schedule_drain()

    def _drain(self) -> None:
        """Dispatch what the socket holds (up to RECEIVE_BATCH, then yield to the loop)."""
        self._drain_scheduled = False
        sock = self._socket
        assert self._dispatcher is not None
        for _ in range(RECEIVE_BATCH):
            if not self._reading or sock is None or sock.closed:
                return
            try:
                frames = sock.recv_multipart(zmq.NOBLOCK, copy=False)
            except zmq.Again:
                return
            except zmq.ZMQError as exc:
                logger.warning("receive failed: %s", exc)
                return
            try:
                self._dispatcher.on_message(frames)
            except Exception:  # noqa: BLE001 - a bug must still leave the peer one reply
                logger.exception("dispatch failed")
                envelope = split_frames([f.bytes for f in frames]).envelope
                self._send(envelope.reply(encode(error_reply(ErrorCode.INTERNAL_ERROR, "server"))))
        self._schedule_drain()  # more may be waiting: the FD will not signal for them again

    async def _close(self) -> None:
        self._stop_receiving()
        if self._dispatcher is not None:
            self._dispatcher.close()
        if self._pool is not None:
            await self._pool.stop(2.0)
        if self._tick is not None:
            self._tick.close()
        if self._socket is not None:
            await asyncio.sleep(0)  # callbacks due this tick still send their replies
            self._socket.close(SEND_LINGER_MS)
        if self._context is not None:
            self._context.term()

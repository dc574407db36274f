"""A pool of worker processes, each planning one job at a time, fed from a bounded queue.

Each worker is a spawned process joined to the server by a pipe the event loop watches
(``loop.add_reader``), so the pool can kill and replace one worker without disturbing the
others -- which a ``concurrent.futures`` pool cannot. Every job settles exactly once:

* the worker answers -> its reply;
* its deadline passes first -> ``timed_out``, and the worker is killed and replaced (a plan
  that overruns must not pin a worker forever);
* the worker dies -> ``internal_error:worker_died``, and it is replaced.

A replaced worker's pipe is closed before anything else, so a late answer from it is never
read, let alone delivered. Message formats on the pipe: :mod:`.worker_main`.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
import multiprocessing
import os
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.process import BaseProcess
from multiprocessing.reduction import ForkingPickler
from typing import Any

from plansidecar.protocol import ErrorCode, PlanStatus, error_reply, plan_failure

from ..planning.api import PlanJob, RobotInfo, RobotSpec
from . import worker_main
from .channel import WorkerChannel

logger = logging.getLogger("plansidecar.workers")

MAX_RESTART_DELAY_S = 30.0
"""Longest wait before restarting a worker that keeps dying while loading."""


ONE_THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
"""Native thread pools each worker limits to one thread (unless the operator set them).

There is one worker per core already; a worker's BLAS threads only contend with the other
workers (OpenBLAS threads spin while waiting). Measured on 2 cores, 480 MBM plans: one client
28.3 -> 34.8 plans/s, median latency 18.6 -> 16.0 ms.
"""


class PoolOverloaded(Exception):
    """The queue is full; the request is refused at once."""


class PoolClosed(Exception):
    """The pool is stopping and takes no new jobs."""


class WorkerStartError(RuntimeError):
    """The workers could not load the robot (bad spec, missing files) in time."""


@dataclass(slots=True)
class PoolResult:
    reply: dict[str, Any]
    """The wire reply (without request_id); only its summary when ``body`` is set."""
    end_state: tuple[float, ...] | None = None
    log: dict[str, Any] = field(default_factory=dict)
    worker: int | None = None
    queue_s: float = 0.0
    """Seconds between submit and a worker taking the job."""
    run_s: float = 0.0
    """Seconds the worker had the job."""
    body: bytes | None = None
    """The whole reply as the worker packed it (see :mod:`.reply_body`)."""


@dataclass(eq=False, slots=True)
class _Ticket:
    job_id: int
    job: PlanJob
    epoch: int
    deadline_s: float
    """Seconds a worker may hold the job."""
    future: asyncio.Future[PoolResult]
    queued_at: float
    started_at: float | None = None
    timer: asyncio.TimerHandle | None = None
    worker: int | None = None

    def settle(self, result: PoolResult) -> None:
        if self.timer is not None:
            self.timer.cancel()
        if self.future.done():
            return  # cancelled by the server (force exit); nobody waits for it
        now = time.monotonic()
        started = self.started_at if self.started_at is not None else now
        result.queue_s = started - self.queued_at
        result.run_s = now - started
        result.worker = self.worker
        self.future.set_result(result)


@dataclass(eq=False, slots=True)
class _Worker:
    index: int
    process: BaseProcess
    channel: WorkerChannel | None = None
    open: bool = True
    """False once the pipe is closed: nothing more is read from this worker."""
    ready: bool = False
    was_ready: bool = False
    ticket: _Ticket | None = None


class WorkerPool:
    def __init__(self, spec: RobotSpec, size: int, max_queue: int, *, log_level: str = "INFO",
                 linger_s: float = 0.0, on_dispatch: Callable[[], None] | None = None) -> None:
        self._spec = spec
        self._on_dispatch = on_dispatch
        """Called each time a worker takes a job (the preempt tick's switch)."""
        self._linger_s = linger_s
        self._size = size
        self._max_queue = max_queue
        self._log_level = log_level
        self._ctx = multiprocessing.get_context("spawn")
        for name in ONE_THREAD_ENV:  # read by the spawned workers when they load numpy & co
            os.environ.setdefault(name, "1")
        self._workers: list[_Worker | None] = [None] * size
        self._queue: deque[_Ticket] = deque()
        self._ids = itertools.count(1)
        self._restart_delay_s = [1.0] * size
        self._restarts: dict[int, asyncio.TimerHandle] = {}
        self._stopping = False
        self._start_failure: str | None = None
        self.info: RobotInfo | None = None
        self.replaced = 0
        """Workers replaced after dying or overrunning (for ping and the logs)."""

    # -- facts for ping -------------------------------------------------------------------------

    @property
    def size(self) -> int:
        return self._size

    @property
    def alive(self) -> int:
        return sum(1 for w in self._workers if w is not None and w.open and w.ready)

    @property
    def running(self) -> int:
        return sum(1 for w in self._workers if w is not None and w.ticket is not None)

    @property
    def queued(self) -> int:
        return len(self._queue)

    @property
    def stopping(self) -> bool:
        return self._stopping

    def accepting(self) -> bool:
        """Whether a submit now would be taken (checked before a request changes any scene)."""
        return not self._stopping and (self._idle() is not None or len(self._queue) < self._max_queue)

    # -- lifecycle --------------------------------------------------------------------------------

    async def start(self, timeout_s: float) -> RobotInfo:
        """Spawn every worker and wait until all have loaded the robot."""
        for index in range(self._size):
            self._spawn(index)
        deadline = time.monotonic() + timeout_s
        while self.alive < self._size:
            if self._start_failure is not None:
                await self.stop(0.0)
                raise WorkerStartError(self._start_failure)
            if time.monotonic() > deadline:
                await self.stop(0.0)
                raise WorkerStartError(f"workers did not load the robot within {timeout_s:g} s")
            await asyncio.sleep(0.02)
        assert self.info is not None
        return self.info

    async def stop(self, timeout_s: float) -> None:
        """Ask every worker to exit; kill those still running after ``timeout_s``."""
        self._stopping = True
        for handle in self._restarts.values():
            handle.cancel()
        self._restarts.clear()
        workers = [w for w in self._workers if w is not None]
        for w in workers:
            if w.open:
                try:
                    w.channel.send(("stop",))
                except (OSError, ValueError):
                    pass
        deadline = time.monotonic() + timeout_s
        while any(w.process.is_alive() for w in workers) and time.monotonic() < deadline:
            await asyncio.sleep(0.02)
        for w in workers:
            if w.process.is_alive():
                w.process.kill()
            self._retire(w, "stopped")
        loop = asyncio.get_running_loop()
        for w in workers:
            w.process.join(timeout=5.0)
            loop.remove_reader(w.process.sentinel)

    # -- jobs -----------------------------------------------------------------------------------------

    def submit(self, job: PlanJob, epoch: int, deadline_s: float) -> asyncio.Future[PoolResult]:
        """Queue ``job``; the future always settles (reply, timed_out or worker_died)."""
        if self._stopping:
            raise PoolClosed()
        if self._idle() is None and len(self._queue) >= self._max_queue:
            raise PoolOverloaded(f"{len(self._queue)} plans queued for {self._size} workers")
        loop = asyncio.get_running_loop()
        ticket = _Ticket(next(self._ids), job, epoch, deadline_s, loop.create_future(), time.monotonic())
        self._queue.append(ticket)
        self._pump()
        return ticket.future

    def fail_all(self, reply: dict[str, Any]) -> None:
        """Settle every queued and running job with ``reply``; kill the workers that were busy.

        Only for shutdown past its timeout: a busy worker would not read ``stop`` until its
        plan ends, and nobody waits for that plan any more.
        """
        self._stopping = True
        while self._queue:
            self._queue.popleft().settle(PoolResult(dict(reply)))
        for w in self._workers:
            if w is not None and w.ticket is not None:
                ticket, w.ticket = w.ticket, None
                ticket.settle(PoolResult(dict(reply)))
                self._retire(w, "abandoned at shutdown")

    def _idle(self) -> _Worker | None:
        for w in self._workers:
            if w is not None and w.open and w.ready and w.ticket is None:
                return w
        return None

    def _pump(self) -> None:
        """Hand queued jobs to idle workers."""
        loop = asyncio.get_running_loop()
        while self._queue:
            worker = self._idle()
            if worker is None:
                return
            ticket = self._queue.popleft()
            if ticket.future.done():
                continue
            try:
                data = ForkingPickler.dumps(("plan", ticket.job_id, ticket.epoch, ticket.job))
            except Exception as exc:  # noqa: BLE001 - a job that cannot be sent fails alone
                logger.error("plan job %d cannot be pickled: %s", ticket.job_id, exc)
                ticket.settle(PoolResult(error_reply(ErrorCode.INTERNAL_ERROR, "job_not_sendable")))
                continue
            try:
                worker.channel.send_bytes(data)
            except (OSError, ValueError):
                self._queue.appendleft(ticket)  # never reached the worker; another one takes it
                self._retire(worker, "pipe broke on send")
                continue
            if not worker.open:  # the write found the pipe broken
                self._queue.appendleft(ticket)
                continue
            worker.ticket = ticket
            if self._on_dispatch is not None:
                self._on_dispatch()
            ticket.worker = worker.index
            ticket.started_at = time.monotonic()
            ticket.timer = loop.call_later(ticket.deadline_s, self._on_deadline, worker, ticket)

    def _on_deadline(self, worker: _Worker, ticket: _Ticket) -> None:
        if worker.ticket is not ticket:
            return
        worker.ticket = None
        ticket.settle(PoolResult(plan_failure(
            PlanStatus.TIMED_OUT, f"no answer within {ticket.deadline_s:.1f} s, worker replaced")))
        logger.warning("worker %d overran plan job %d (%.1f s): killing and replacing it",
                       worker.index, ticket.job_id, ticket.deadline_s)
        self._retire(worker, "overran its deadline")

    # -- worker processes -----------------------------------------------------------------------

    def _spawn(self, index: int) -> None:
        parent_conn, child_conn = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(
            target=worker_main.run, args=(child_conn, self._spec, index, self._log_level, self._linger_s),
            name=f"plansidecar-worker-{index}", daemon=True)
        process.start()
        child_conn.close()  # else the pipe never reports EOF when the worker dies
        worker = _Worker(index, process)
        loop = asyncio.get_running_loop()
        worker.channel = WorkerChannel(parent_conn, loop, lambda message: self._on_message(worker, message),
                                       lambda reason: self._retire(worker, reason))
        self._workers[index] = worker
        loop.add_reader(process.sentinel, self._on_exit, worker)
        logger.debug("worker %d started pid=%s", index, process.pid)

    def _on_message(self, worker: _Worker, message: tuple[Any, ...]) -> None:
        kind = message[0]
        if kind == "ready":
            worker.ready = worker.was_ready = True
            self._restart_delay_s[worker.index] = 1.0
            if self.info is None:
                self.info = message[1]
            logger.info("worker %d ready pid=%s", worker.index, worker.process.pid)
            self._pump()
        elif kind == "failed":
            logger.error("worker %d could not load the robot: %s", worker.index, message[1])
            if self.info is None:
                self._start_failure = message[1]
        elif kind in ("done", "error"):
            ticket = worker.ticket
            if ticket is None or ticket.job_id != message[1]:
                logger.debug("worker %d: dropped an answer to job %s nobody waits for", worker.index, message[1])
                return
            worker.ticket = None
            if kind == "done":
                _, _, summary, body, end_state, facts = message
                ticket.settle(PoolResult(summary, end_state, facts, body=body))
            else:
                ticket.settle(PoolResult(error_reply(ErrorCode.INTERNAL_ERROR, f"planner_exception:{message[2]}")))
            self._pump()

    def _on_exit(self, worker: _Worker) -> None:
        loop = asyncio.get_running_loop()
        loop.remove_reader(worker.process.sentinel)
        if worker.open:
            worker.channel.drain()  # an answer sent just before exiting is still delivered
        worker.process.join(timeout=1.0)
        self._retire(worker, f"exited with code {worker.process.exitcode}")

    def _retire(self, worker: _Worker, reason: str) -> None:
        """Close the worker's pipe, fail its job, and (unless stopping) start a replacement."""
        if not worker.open:
            return
        worker.open = False
        worker.ready = False
        loop = asyncio.get_running_loop()
        worker.channel.close()
        if worker.process.is_alive():
            worker.process.kill()  # a worker we stop reading from is of no use; reaped via its sentinel
        ticket, worker.ticket = worker.ticket, None
        if ticket is not None:
            logger.error("worker %d died during plan job %d (%s)", worker.index, ticket.job_id, reason)
            ticket.settle(PoolResult(error_reply(ErrorCode.INTERNAL_ERROR, "worker_died")))
        if not worker.was_ready and self.info is None and self._start_failure is None:
            self._start_failure = f"worker {worker.index} {reason} while loading the robot"
        if self._stopping:
            return
        if reason != "overran its deadline":
            logger.warning("worker %d %s; replacing it", worker.index, reason)
        delay_s = 0.0
        if not worker.was_ready:
            delay_s = self._restart_delay_s[worker.index]
            self._restart_delay_s[worker.index] = min(2 * delay_s, MAX_RESTART_DELAY_S)
        self._restarts[worker.index] = loop.call_later(delay_s, self._replace, worker.index)
        self.replaced += 1
        loop.call_soon(self._pump)

    def _replace(self, index: int) -> None:
        self._restarts.pop(index, None)
        if not self._stopping:
            self._spawn(index)

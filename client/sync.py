"""PlannerClient: the blocking twin of AsyncPlannerClient, driven on a private event loop.

This is not a second implementation. Each method runs the AsyncPlannerClient coroutine on an
event loop owned by a helper thread, and blocks the calling thread until it finishes. So it
works the same with no event loop in the calling thread and from inside a running one (a
notebook cell, an async agent): the caller's loop is never asked to run anything, so there is
neither "event loop is already running" nor a deadlock. Many threads may call one PlannerClient
at once; their calls share its one DEALER socket.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
import weakref
from collections.abc import Awaitable, Callable, Coroutine, Sequence
from typing import Any, TypeVar

from .endpoints import DEFAULT_ENDPOINT
from .errors import PlannerConnectionError
from .results import PlanResult
from .transport import AsyncPlannerClient

T = TypeVar("T")

_STOP_WAIT_S = 2.0
"""Longest close() waits for the helper thread; closing sockets with LINGER 0 takes far less."""


class LoopThread:
    """An asyncio event loop running in a daemon thread, started on first use."""

    def __init__(self, name: str = "plansidecar-client") -> None:
        self._name = name
        self._lock = threading.Lock()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._stopped = False

    @property
    def started(self) -> bool:
        return self._thread is not None

    def submit(self, coro: Coroutine[Any, Any, T]) -> concurrent.futures.Future[T]:
        """Schedule ``coro`` on the private loop; cancelling the future cancels it."""
        try:
            loop = self._running_loop()
        except BaseException:
            coro.close()  # never awaited, on purpose: do not warn about it
            raise
        return asyncio.run_coroutine_threadsafe(coro, loop)

    def run(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run ``coro`` on the private loop and block until it is done."""
        future = self.submit(coro)
        try:
            return future.result()
        except BaseException:
            future.cancel()  # e.g. KeyboardInterrupt: do not leave the call running
            raise

    def call(self, fn: Callable[[], T]) -> T:
        """Run a plain function on the loop thread (for work that must happen there)."""
        if self._thread is not None and threading.current_thread() is self._thread:
            return fn()

        async def wrapper() -> T:
            return fn()

        return self.run(wrapper())

    def stop(self) -> None:
        """Stop the loop and join its thread (bounded wait); later submits are refused."""
        with self._lock:
            self._stopped = True
            loop, thread = self._loop, self._thread
        if loop is None or thread is None:
            return
        if threading.current_thread() is thread:
            loop.stop()
            return
        try:
            loop.call_soon_threadsafe(loop.stop)
        except RuntimeError:  # already closed
            pass
        thread.join(_STOP_WAIT_S)

    def _running_loop(self) -> asyncio.AbstractEventLoop:
        with self._lock:
            if self._stopped:
                raise PlannerConnectionError("the client is closed")
            if self._thread is not None and threading.current_thread() is self._thread:
                raise RuntimeError("a blocking PlannerClient call from its own loop thread would deadlock")
            if self._loop is None:
                loop = asyncio.new_event_loop()
                ready = threading.Event()
                thread = threading.Thread(target=_run_loop, args=(loop, ready), name=self._name, daemon=True)
                thread.start()
                ready.wait()
                self._loop, self._thread = loop, thread
            return self._loop


def _run_loop(loop: asyncio.AbstractEventLoop, ready: threading.Event) -> None:
    asyncio.set_event_loop(loop)
    loop.call_soon(ready.set)
    try:
        loop.run_forever()
    finally:
        tasks = asyncio.all_tasks(loop)
        for task in tasks:
            task.cancel()
        if tasks:
            loop.run_until_complete(asyncio.gather(*tasks, return_exceptions=True))
        loop.close()


def _shutdown(runner: LoopThread, client: AsyncPlannerClient) -> None:
    """Close the client on the thread that owns its sockets, then stop that thread."""
    if runner.started:
        try:
            runner.call(client.close)
        except Exception:  # noqa: BLE001 - the loop is already gone; nothing left to close there
            pass
    else:
        client.close()
    runner.stop()


class PlannerClient:
    """Blocking client of a plansidecar server; takes the same arguments as AsyncPlannerClient.

    Thread-safe. Use it as a context manager or call :meth:`close` (which is also done when
    the client is garbage-collected, and at interpreter exit).
    """

    def __init__(
        self,
        endpoint: str = DEFAULT_ENDPOINT,
        *,
        endpoints: Sequence[str] | None = None,
        timeout_ms: int = 15_000,
        api_token: str | None = None,
        **kwargs: Any,
    ) -> None:
        self._async = AsyncPlannerClient(endpoint, endpoints=endpoints, timeout_ms=timeout_ms,
                                         api_token=api_token, **kwargs)
        self._runner = LoopThread()
        self._finalizer = weakref.finalize(self, _shutdown, self._runner, self._async)

    def __repr__(self) -> str:
        return f"PlannerClient(endpoints={list(self.endpoints)!r}, timeout_ms={self.timeout_ms})"

    @property
    def endpoints(self) -> tuple[str, ...]:
        return self._async.endpoints

    @property
    def timeout_ms(self) -> int:
        return self._async.timeout_ms

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive

    @property
    def late_replies(self) -> int:
        return self._async.late_replies

    def ping(self, *, timeout_ms: int | None = None) -> dict[str, Any]:
        return self._runner.run(self._async.ping(timeout_ms=timeout_ms))

    def reset(self, seed: int | None = None, *, timeout_ms: int | None = None) -> dict[str, Any]:
        return self._runner.run(self._async.reset(seed, timeout_ms=timeout_ms))

    def plan(
        self,
        joint_state: Sequence[float] | None = None,
        planning_group: str | None = None,
        target_pose: Sequence[float] | None = None,
        target_joints: dict[str, float] | None = None,
        world_update: dict[str, Any] | None = None,
        **options: Any,
    ) -> PlanResult:
        """See :meth:`AsyncPlannerClient.plan`."""
        return self._runner.run(
            self._async.plan(joint_state, planning_group, target_pose, target_joints, world_update, **options)
        )

    def request(self, endpoint: str, data: dict[str, Any], *, timeout_ms: int | None = None) -> dict[str, Any]:
        return self._runner.run(self._async.request(endpoint, data, timeout_ms=timeout_ms))

    def submit(self, call: Callable[[AsyncPlannerClient], Awaitable[T]]) -> concurrent.futures.Future[T]:
        """Run ``call(async_client)`` on the private loop without blocking.

        ``await asyncio.wrap_future(client.submit(lambda c: c.ping()))`` is how async code on
        any loop, in any thread, shares this client's socket.
        """

        async def run() -> T:
            return await call(self._async)

        return self._runner.submit(run())

    def close(self) -> None:
        """Fail waiting calls, release the sockets and stop the helper thread; bounded, idempotent."""
        self._finalizer()

    def __enter__(self) -> PlannerClient:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

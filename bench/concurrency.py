"""N concurrent clients, each its own process planning a stream of problems, plus a prober
process pinging every ~20 ms: throughput, plan latency, and ping latency under that load.

One pool of client processes (as many as the largest level) and one prober serve the whole
suite. A level is measured in blocks: the driver hands a block's work list to the level's
first N clients, which take its problems one at a time from a shared counter until none are
left, and the block's wall time runs from the first client's start to the last client's end.
The levels' blocks are interleaved, in turn and then in reverse (1, 2, 4, 8, 16, 16, 8, ...),
so the VM's drift falls on every level alike (see :func:`schedule`), and every level plans the
same problems with the same seeds (see :func:`block_work`).

Clients and the prober read CLOCK_MONOTONIC, which is shared by all processes on Linux, so
their times can be compared: a block's pings are those the prober sent between the block's
first start and last end (:func:`during_load`).

No client process exits while anything is measured: an exiting interpreter burns CPU on the
same two cores, and at 8 and 16 clients the teardown of clients that had finished first, not
the server, once set most of the ping tail (p99 12-21 ms against 3-6 ms; bench/RESULTS.md,
session 4). Between blocks the idle clients block on their task queues and use no CPU.
"""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import time
from collections.abc import Sequence
from typing import Any

from .client_calls import PLANNING_TIME_S, plan_problem
from .machine import python_loop_ms
from .problems import Problem
from .stats import summary

PING_INTERVAL_S = 0.020
"""Between one ping's start and the next. The prober is the harness's instrument, and at 10 ms
it cost ~1.9 ms of CPU per ping under load (a wake-up after each sleep runs cold here): ~0.2 of
the two cores at 8 clients, which the workers then lacked. At 20 ms, in two alternating A/Bs on
one server, 8 clients planned 3 % and 7.5 % faster, and a level still sends 150-500 pings per
round (bench/RESULTS.md, session 9)."""

BLOCKS_PER_ROUND = 4
"""Blocks each level's plans of a round are cut into. Shorter blocks interleave the levels more
finely, but every block ends with a tail where fewer than N clients are still planning. The
VM's slow and fast phases outlast a block: blocks of 480 plans spread as widely as blocks of 240
(1 client: 66-104 plans/s), so only more blocks, not longer ones, average them out."""

CONNECT_TIMEOUT_S = 120.0
BLOCK_TIMEOUT_S = 600.0


def _claim(counter: Any, total: int) -> int | None:
    """The next unplanned position of the block's work list, or None when none is left."""
    with counter.get_lock():
        k = counter.value
        if k >= total:
            return None
        counter.value = k + 1
    return k


def _client_main(endpoint: str, index: int, problems: list[Problem], planning_time_s: float,
                 ready: Any, tasks: Any, results: Any, counter: Any) -> None:
    """Plan each block's work handed over on ``tasks`` (None ends the process)."""
    async def main() -> None:
        from plansidecar.client import AsyncPlannerClient

        async with AsyncPlannerClient(endpoint) as client:
            await client.ping()  # connected before any clock starts
            ready.release()
            # Blocking here holds up this loop, and nothing else runs on it between blocks.
            while (work := tasks.get()) is not None:
                calls = []
                start = time.monotonic()
                while (k := _claim(counter, len(work))) is not None:
                    problem_index, seed = work[k]
                    problem = problems[problem_index]
                    # A scene per client, as separate agents would have.
                    call = await plan_problem(client, problem, planning_time_s, scene=f"bench-client-{index}",
                                              seed=seed)
                    calls.append((call.latency_ms, call.success, call.status.split(":", 1)[0], problem.id))
                results.put({"start": start, "end": time.monotonic(), "calls": calls})

    asyncio.run(main())


def _prober_main(endpoint: str, ready: Any, stop: Any, results: Any, realtime: bool = False,
                 interval_s: float = PING_INTERVAL_S) -> None:
    if realtime:
        # A diagnosis, not the target's measure: the prober then never waits for a core itself,
        # so what remains is the server's side and the transport (bench/RESULTS.md, session 7).
        from plansidecar.service.server import realtime as rt

        rt.enter(1, children_inherit=True)  # before the client: its ZMQ I/O thread inherits it

    async def main() -> dict[str, Any]:
        from plansidecar.client import AsyncPlannerClient
        from plansidecar.client.errors import PlanSidecarError

        # (CLOCK_MONOTONIC when the ping was sent / the sleep began, milliseconds)
        latencies: list[tuple[float, float]] = []
        oversleep: list[tuple[float, float]] = []
        errors: list[tuple[float, float]] = []
        async with AsyncPlannerClient(endpoint) as client:
            await client.ping()
            ready.release()
            while not stop.is_set():
                sent_at, t0 = time.monotonic(), time.perf_counter()
                try:
                    await client.ping(timeout_ms=5000)
                    latencies.append((sent_at, (time.perf_counter() - t0) * 1000))
                except PlanSidecarError:
                    errors.append((sent_at, 1.0))
                pause_s = max(0.0, interval_s - (time.perf_counter() - t0))
                slept_at, t1 = time.monotonic(), time.perf_counter()
                await asyncio.sleep(pause_s)
                # How late the prober itself wakes up: CPU starvation of the prober, not the server.
                oversleep.append((slept_at, (time.perf_counter() - t1 - pause_s) * 1000))
        return {"latencies_ms": latencies, "oversleep_ms": oversleep, "errors": errors}

    results.put(asyncio.run(main()))


def schedule(levels: Sequence[int], rounds: int,
             blocks_per_round: int = BLOCKS_PER_ROUND) -> list[tuple[int, int, int]]:
    """``(clients, round, block of the round)`` in the order measured: the levels in turn, then in
    reverse, and so on. Blocks of one level then sit symmetrically about the run's middle, so a
    drift that is linear in time reads the same on every level (one server, levels 1 and 8
    alternating, 480 plans each: 1 client read 55-83 plans/s; bench/RESULTS.md, session 8)."""
    order: list[tuple[int, int, int]] = []
    for step in range(rounds * blocks_per_round):
        round_index, block = divmod(step, blocks_per_round)
        order += [(n, round_index, block) for n in (levels if step % 2 == 0 else list(reversed(levels)))]
    return order


def block_work(problems: Sequence[Problem], plans_per_level: int, round_index: int, block: int,
               blocks_per_round: int = BLOCKS_PER_ROUND) -> list[tuple[int, int]]:
    """``(index into problems, seed)`` of each plan of one block.

    Every level plans the same work in a round: the first plans_per_level of a fixed spread over
    the problems, each with the same seed at every level (a fresh one each round). RRTConnect's
    time to a path is heavy-tailed in the seed (table_pick/0089: 6-257 ms over 8 seeds; the
    slowest 1 % of plans take 14-20 % of the time), so with the server's seeds a level's
    throughput also read which seeds it happened to draw.
    """
    spread = [((j * 7) % len(problems), round_index * plans_per_level + j) for j in range(plans_per_level)]
    first, last = (plans_per_level * block) // blocks_per_round, (plans_per_level * (block + 1)) // blocks_per_round
    return spread[first:last]


class ClientPool:
    """The suite's client processes and prober, started once; :meth:`block` measures one block."""

    def __init__(self, endpoint: str, size: int, problems: Sequence[Problem], planning_time_s: float,
                 prober_realtime: bool = False, ping_interval_s: float = PING_INTERVAL_S) -> None:
        ctx = mp.get_context("spawn")
        self._ready, self._stop = ctx.Semaphore(0), ctx.Event()
        self._results, self._probe = ctx.Queue(), ctx.Queue()
        self._counter = ctx.Value("i", 0)
        self._tasks = [ctx.Queue() for _ in range(size)]
        self._clients = [ctx.Process(target=_client_main,
                                     args=(endpoint, i, list(problems), planning_time_s, self._ready,
                                           self._tasks[i], self._results, self._counter))
                         for i in range(size)]
        self._prober = ctx.Process(target=_prober_main, args=(endpoint, self._ready, self._stop, self._probe,
                                                              prober_realtime, ping_interval_s))
        self._probed: dict[str, Any] | None = None

    def __enter__(self) -> ClientPool:
        everyone = [self._prober, *self._clients]
        try:
            for p in everyone:
                p.start()
            for _ in everyone:
                if not self._ready.acquire(timeout=CONNECT_TIMEOUT_S):
                    raise TimeoutError(f"a client process did not connect within {CONNECT_TIMEOUT_S:g} s")
        except BaseException:
            self._teardown()
            raise
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._teardown()

    def block(self, clients: int, work: Sequence[tuple[int, int]]) -> dict[str, Any]:
        """The first ``clients`` clients plan ``work`` between them: every call and the wall time."""
        self._counter.value = 0  # every client is idle between blocks
        for i in range(clients):
            self._tasks[i].put(list(work))
        outcomes = [self._results.get(timeout=BLOCK_TIMEOUT_S) for _ in range(clients)]
        begin, end = min(o["start"] for o in outcomes), max(o["end"] for o in outcomes)
        return {"calls": [c for o in outcomes for c in o["calls"]], "begin": begin, "end": end,
                "wall_s": end - begin}

    def probe(self) -> dict[str, Any]:
        """Stop the prober and return its samples (after the last block)."""
        if self._probed is None:
            self._stop.set()
            self._probed = self._probe.get(timeout=60)
        return self._probed

    def _teardown(self) -> None:
        self._stop.set()
        if self._probed is None and self._prober.pid is not None:
            try:  # a prober cannot exit while its samples sit unread in the queue's pipe
                self._probed = self._probe.get(timeout=10)
            except Exception:  # noqa: BLE001 - it died or never connected: joined or killed below
                pass
        for tasks in self._tasks:
            tasks.put(None)
        for p in [self._prober, *self._clients]:
            if p.pid is None:
                continue
            p.join(timeout=30)
            if p.is_alive():
                p.kill()  # only our own client and prober processes, by handle
                p.join(timeout=5)


def during_load(samples: Sequence[tuple[float, float]], begin: float, end: float) -> list[float]:
    """The values of ``(monotonic time, value)`` samples taken while the clients planned.

    The prober runs through the whole suite, between blocks too, and before the clients connect.
    Pings sent while 16 client interpreters import and connect (seconds of both cores, workers
    idle) read p99 9-11 ms and set the level's whole p99 (8.4 against 2.5 ms for the pings sent
    under load; bench/RESULTS.md, session 8): they measure process start-up, not the server.
    """
    return [value for at, value in samples if begin <= at <= end]


def with_probe(measured: dict[str, Any], probe: dict[str, Any]) -> dict[str, Any]:
    """A block's record with the prober's samples of its window."""
    begin, end = measured["begin"], measured["end"]
    return {**measured, "ping_ms": during_load(probe["latencies_ms"], begin, end),
            "ping_errors": len(during_load(probe["errors"], begin, end)),
            "oversleep_ms": during_load(probe["oversleep_ms"], begin, end)}


def throughput(block: dict[str, Any]) -> float | None:
    """A block's plans per second of its wall time (None for a block of no time)."""
    return len(block["calls"]) / block["wall_s"] if block["wall_s"] > 0 else None


def summarize(clients: int, blocks: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One level's row from its blocks, pooled: plans over summed wall time, every latency and
    ping sample together, as one run as long as all of them would give."""
    calls = [c for b in blocks for c in b["calls"]]
    wall_s = sum(b["wall_s"] for b in blocks)
    statuses: dict[str, int] = {}
    for c in calls:
        statuses[c[2]] = statuses.get(c[2], 0) + 1
    return {
        "clients": clients,
        "blocks": len(blocks),
        "plans": len(calls),
        "successes": sum(1 for c in calls if c[1]),
        # (problem id, status) of each failed plan, to replay with ``python -m bench.replay``
        "failures": [[c[3], c[2]] for c in calls if not c[1]],
        "statuses": statuses,
        "wall_s": wall_s,
        "throughput_plans_per_s": len(calls) / wall_s if wall_s > 0 else None,
        "block_throughputs": [throughput(b) for b in blocks],
        "block_loop_ms": [b["loop_ms"] for b in blocks],
        "latency_ms": summary([c[0] for c in calls]),
        "ping_ms": summary([x for b in blocks for x in b["ping_ms"]]),
        "ping_errors": sum(b["ping_errors"] for b in blocks),
        "prober_oversleep_ms": summary([x for b in blocks for x in b["oversleep_ms"]]),
    }


def run(endpoint: str, problems: Sequence[Problem], levels: Sequence[int], plans_per_level: int,
        planning_time_s: float = PLANNING_TIME_S, log: Any = None,
        prober_realtime: bool = False, rounds: int = 1,
        ping_interval_s: float = PING_INTERVAL_S,
        blocks_per_round: int = BLOCKS_PER_ROUND) -> list[dict[str, Any]]:
    """Each level plans ``plans_per_level`` problems per round, in ``blocks_per_round`` blocks,
    every level's blocks interleaved with the others' (:func:`schedule`)."""
    if not levels or min(levels) < 1:
        raise ValueError(f"levels must be positive client counts, got {list(levels)}")
    if plans_per_level < blocks_per_round:
        raise ValueError(f"plans per level ({plans_per_level}) must be at least the blocks per round "
                         f"({blocks_per_round})")
    order = schedule(levels, rounds, blocks_per_round)
    measured: list[tuple[int, dict[str, Any]]] = []
    with ClientPool(endpoint, max(levels), problems, planning_time_s, prober_realtime, ping_interval_s) as pool:
        for k, (clients, round_index, block) in enumerate(order):
            loop_ms = python_loop_ms()  # the machine's speed as this block begins
            one = pool.block(clients, block_work(problems, plans_per_level, round_index, block, blocks_per_round))
            measured.append((clients, {**one, "loop_ms": loop_ms}))
            if log is not None:
                rate = throughput(one)
                log(f"concurrency {clients:>2} clients (block {k + 1}/{len(order)}): "
                    f"{'n/a' if rate is None else f'{rate:.2f}'} plans/s, "
                    f"latency median {summary([c[0] for c in one['calls']])['median'] or 0:.1f} ms")
        probe = pool.probe()
    blocks = [(n, with_probe(m, probe)) for n, m in measured]
    return [summarize(n, [b for m, b in blocks if m == n]) for n in levels]

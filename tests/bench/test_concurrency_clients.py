"""The concurrency suite's client processes carry what an agent's would, and outlive the level."""

from __future__ import annotations

import multiprocessing as mp
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "pinocchio", "coal", "numba", "ompl", "toppra", "scipy")


def test_a_client_process_imports_no_planning_or_referee_stack() -> None:
    # What a spawned client unpickles and runs: the problems and the client calls.
    code = (
        "import sys, bench.concurrency, bench.problems, plansidecar.client\n"
        f"print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_a_client_that_finished_its_stream_stays_alive_until_the_level_ends(plansidecar_server) -> None:
    # Its interpreter's exit must not share the cores with the clients and prober still measuring.
    from bench import concurrency
    from bench.problems import select

    ctx = mp.get_context("spawn")
    ready, go, stop, results = ctx.Semaphore(0), ctx.Event(), ctx.Event(), ctx.Queue()
    client = ctx.Process(target=concurrency._client_main,
                         args=(plansidecar_server.endpoint, 0, select(1)[:1], 1.0, ready, go, stop, results))
    client.start()
    try:
        assert ready.acquire(timeout=60)
        go.set()
        outcome = results.get(timeout=60)
        assert len(outcome["calls"]) == 1
        time.sleep(0.5)
        assert client.is_alive()
        stop.set()
        client.join(timeout=30)
        assert client.exitcode == 0
    finally:
        if client.is_alive():
            client.kill()

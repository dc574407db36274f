"""The concurrency suite's client processes carry what an agent's would, and outlive every block."""

from __future__ import annotations

import subprocess
import sys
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


def test_one_pool_of_clients_plans_every_level_and_none_exits_before_the_end(shared_server) -> None:
    # An interpreter's exit must not share the cores with the clients and prober still measuring.
    from bench import concurrency
    from bench.problems import select
    from bench.server import ROBOT_CONFIG

    server = shared_server("--robot-config", str(ROBOT_CONFIG), "--workers", "2")
    problems = select(1)
    with concurrency.ClientPool(server.endpoint, 2, problems, 1.0) as pool:
        first = pool.block(1, [(0, 10), (1, 11)])
        assert sorted(c[3] for c in first["calls"]) == sorted(problems[i].id for i in (0, 1))
        assert all(p.is_alive() for p in pool._clients)  # idle between blocks, not gone
        both = pool.block(2, [(0, 10), (1, 11), (2, 12), (2, 13)])
        # two clients took the four plans between them, each exactly once
        assert sorted(c[3] for c in both["calls"]) == sorted(problems[i].id for i in (0, 1, 2, 2))
        assert all(c[1] for c in first["calls"] + both["calls"])
        assert both["wall_s"] > 0 and both["begin"] >= first["end"]
        probe = pool.probe()
        processes = [pool._prober, *pool._clients]
    assert concurrency.with_probe(both, probe)["ping_errors"] == 0 and probe["latencies_ms"]
    assert [p.exitcode for p in processes] == [0, 0, 0]


def test_a_concurrency_run_reports_every_level_pooled_over_its_blocks(shared_server) -> None:
    from bench import concurrency
    from bench.problems import select
    from bench.server import ROBOT_CONFIG

    server = shared_server("--robot-config", str(ROBOT_CONFIG), "--workers", "2")
    logged: list[str] = []
    rows = concurrency.run(server.endpoint, select(1), [1, 2], 4, rounds=1, blocks_per_round=2, log=logged.append)
    assert [r["clients"] for r in rows] == [1, 2]
    for row in rows:
        # each level planned its 4 plans in 2 blocks, all of them answered
        assert row["blocks"] == 2 and row["plans"] == 4 and row["successes"] == 4
        assert row["throughput_plans_per_s"] == row["plans"] / row["wall_s"] > 0
        assert len(row["block_throughputs"]) == len(row["block_loop_ms"]) == 2
        assert row["ping_errors"] == 0
    assert len(logged) == 4 and "block 4/4" in logged[-1] and all(" plans/s, latency median " in m for m in logged)

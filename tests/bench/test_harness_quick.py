"""`python -m bench` end to end on one problem per scenario, in two server passes: a real
server, the real client, every returned trajectory judged, results written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_bench_plans_three_problems_through_the_server_and_judges_each(tmp_path: Path) -> None:
    out = tmp_path / "results.json"
    done = subprocess.run(
        [sys.executable, "-m", "bench", "--suite", "mbm", "--problems", "1", "--no-mplib", "--no-inprocess",
         "--rounds", "2", "--no-md", "--out", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]
    results = json.loads(out.read_text())
    records = results["records"]["plansidecar"]
    # every problem once per server pass, each pass's trajectories judged
    assert results["server_passes"] == 2
    assert sorted((r["pass"], r["scenario"]) for r in records) == [
        (k, s) for k in (1, 2) for s in ("bookshelf_small", "box", "table_pick")]
    # without mplib a pass is one part; the machine's speed is timed before each
    assert sorted({(r["pass"], r["part"]) for r in records}) == [(1, 1), (2, 2)]
    assert [p["at"] for p in results["speed_ms"]] == ["server part 1", "server part 2"]
    assert all(p["ms"] > 0 for p in results["speed_ms"])
    for record in records:
        assert record["latency_ms"] > 0
        assert record["status"]  # a plan outcome or the client's error, recorded either way
        if record["success"]:
            assert record["verdict"] is not None and record["verdict"]["states_checked"] >= record["rows"] > 1
    idle = results["idle"]  # a subset planned again after an idle gap, reported beside the main pass
    assert idle["problems"] >= 1 and idle["latency_ms"]["median"] > 0 and idle["gap_s"] > 0
    assert any(t["target"].startswith("success") for t in results["targets"])
    assert "PASS" in done.stdout or "FAIL" in done.stdout
    # auto: the server's event loop runs SCHED_RR where the kernel permits it, and the record says so
    assert results["server_realtime_priority"] in (0, 1)
    assert ("--realtime-priority 1" in results["server_command"]) == (results["server_realtime_priority"] == 1)
    # and so does the preempt tick (1 ms where permitted, else off)
    assert results["server_preempt_tick_ms"] in (0, 1)
    assert ("--preempt-tick 1" in results["server_command"]) == (results["server_preempt_tick_ms"] == 1)

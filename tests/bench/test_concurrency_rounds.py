"""A concurrency level measured in several blocks reports them pooled, and each block as well."""

from __future__ import annotations

from typing import Any

import pytest

from bench import concurrency
from bench.report import concurrency_table


def _block(plans: int, wall_s: float, pings: list[float], failed: int = 0) -> dict[str, Any]:
    calls = [(10.0 + i, i >= failed, "success" if i >= failed else "timed_out", f"box/{i:04d}") for i in range(plans)]
    return {"calls": calls, "wall_s": wall_s, "ping_ms": pings, "ping_errors": 1,
            "oversleep_ms": [0.5] * len(pings), "loop_ms": 11.0 + wall_s}


def test_blocks_pool_their_plans_wall_time_and_pings() -> None:
    slow, fast = _block(40, 1.0, [1.0] * 99 + [9.0], failed=2), _block(40, 0.5, [1.0] * 100)
    row = concurrency.summarize(8, [slow, fast])
    assert row["blocks"] == 2 and row["plans"] == 80 and row["successes"] == 78
    assert row["statuses"] == {"success": 78, "timed_out": 2}
    assert row["failures"] == [["box/0000", "timed_out"], ["box/0001", "timed_out"]]  # which, to replay
    # plans over summed wall time, not the mean of the blocks' rates (40 and 80 -> 60)
    assert row["throughput_plans_per_s"] == pytest.approx(80 / 1.5)
    assert row["block_throughputs"] == [pytest.approx(40.0), pytest.approx(80.0)]
    assert row["ping_ms"]["count"] == 200 and row["ping_ms"]["max"] == 9.0 and row["ping_errors"] == 2
    assert row["latency_ms"]["count"] == 80


def test_the_levels_blocks_alternate_in_turn_and_in_reverse() -> None:
    assert concurrency.schedule([1, 8], rounds=2, blocks_per_round=2) == [
        (1, 0, 0), (8, 0, 0), (8, 0, 1), (1, 0, 1), (1, 1, 0), (8, 1, 0), (8, 1, 1), (1, 1, 1)]
    # each level's blocks sit symmetrically about the middle of the run
    order = concurrency.schedule([1, 2, 4, 8, 16], rounds=3, blocks_per_round=2)
    middle = (len(order) - 1) / 2
    for n in (1, 2, 4, 8, 16):
        at = [k for k, (m, _, _) in enumerate(order) if m == n]
        assert len(at) == 6 and sum(at) / len(at) == pytest.approx(middle)


def test_every_level_plans_the_same_problems_with_the_same_seeds_and_each_round_new_seeds() -> None:
    problems = list(range(300))
    rounds = [[concurrency.block_work(problems, 480, r, b, 2) for b in range(2)] for r in range(2)]  # type: ignore[arg-type]
    assert [len(b) for b in rounds[0]] == [240, 240]
    first = rounds[0][0] + rounds[0][1]
    assert [i for i, _ in first] == [(j * 7) % 300 for j in range(480)]
    assert len({seed for _, seed in first}) == 480
    second = rounds[1][0] + rounds[1][1]
    assert [i for i, _ in second] == [i for i, _ in first]
    assert not {seed for _, seed in first} & {seed for _, seed in second}
    # the same arguments give the same work: what every level of a round is handed
    assert concurrency.block_work(problems, 480, 1, 0, 2) == rounds[1][0]  # type: ignore[arg-type]


def test_a_level_needs_at_least_one_plan_per_block() -> None:
    with pytest.raises(ValueError, match="at least the blocks per round"):
        concurrency.run("tcp://127.0.0.1:1", [], [1, 8], 1, blocks_per_round=2)


def test_the_table_shows_every_block_of_a_level() -> None:
    rows = [concurrency.summarize(n, [_block(8, 0.2, [1.0]), _block(8, 0.1, [1.0])]) for n in (1, 8)]
    text = "\n".join(concurrency_table({"concurrency": {"plans_per_level": 8, "workers": 2, "rounds": 1,
                                                        "blocks_per_round": 2, "ping_interval_s": 0.02,
                                                        "levels": rows}}))
    assert "runs in 2 blocks" in text and "| 40.0 / 80.0 | 11.2 / 11.1 |" in text and "pings every 20 ms" in text
    assert "Failed plans" not in text
    failed = concurrency.summarize(8, [_block(8, 0.2, [1.0], failed=1), _block(8, 0.2, [1.0], failed=1)])
    text = "\n".join(concurrency_table({"concurrency": {"plans_per_level": 8, "workers": 2, "ping_interval_s": 0.02,
                                                        "levels": [failed]}}))
    assert "ID`): 8 clients (`box/0000` timed_out x2)." in text


def test_only_pings_sent_while_the_clients_plan_are_counted() -> None:
    samples = [(0.5, 11.0), (1.0, 1.0), (1.5, 2.0), (2.0, 3.0), (2.5, 9.0)]
    assert concurrency.during_load(samples, 1.0, 2.0) == [1.0, 2.0, 3.0]
    probe = {"latencies_ms": samples, "errors": [(0.9, 1.0), (1.2, 1.0)], "oversleep_ms": [(1.1, 0.3)]}
    block = concurrency.with_probe({"begin": 1.0, "end": 2.0, "calls": [], "wall_s": 1.0}, probe)
    assert block["ping_ms"] == [1.0, 2.0, 3.0] and block["ping_errors"] == 1 and block["oversleep_ms"] == [0.3]

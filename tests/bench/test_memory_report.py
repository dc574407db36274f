"""The memory run's line in RESULTS.md names the plans that failed, so they can be replayed."""

from __future__ import annotations

from typing import Any

from bench.report import memory_lines


def _memory(failed: list[tuple[str, str]]) -> dict[str, Any]:
    return {"memory": {"plans": 2000, "warmup_plans": 100, "failures": len(failed), "failed": failed,
                       "baseline_rss_kib": 1024.0, "final_rss_kib": 1024.0, "peak_rss_kib": 1024.0,
                       "growth_percent": 0.0, "server_baseline_rss_kib": 1024.0, "server_final_rss_kib": 1024.0,
                       "server_growth_percent": 0.0, "note": ""}}


def test_failed_plans_are_named_with_their_status() -> None:
    line = memory_lines(_memory([("bookshelf_small/0093", "timed_out"), ("box/0030", "timed_out")]))[0]
    assert line.endswith("2 failed plans (`bookshelf_small/0093` timed_out, `box/0030` timed_out).")


def test_a_long_list_is_cut_short_and_no_failures_name_none() -> None:
    line = memory_lines(_memory([(f"box/{k:04d}", "timed_out") for k in range(12)]))[0]
    assert "`box/0009` timed_out, and 2 more)." in line and "box/0010" not in line
    assert memory_lines(_memory([]))[0].endswith("0 failed plans.")


def test_a_plan_that_failed_more_than_once_is_named_once_with_its_count() -> None:
    line = memory_lines(_memory([("box/0030", "timed_out"), ("bookshelf_small/0093", "timed_out"),
                                 ("box/0030", "timed_out"), ("box/0030", "planning_failed")]))[0]
    assert line.endswith("4 failed plans (`box/0030` timed_out x2, `bookshelf_small/0093` timed_out, "
                         "`box/0030` planning_failed).")

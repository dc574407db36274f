"""The harness's target checks for the concurrency suite, on hand-made level rows."""

from __future__ import annotations

from typing import Any

from bench.summary import targets


def _level(clients: int, plans_per_s: float, ping_p99: float) -> dict[str, Any]:
    return {"clients": clients, "throughput_plans_per_s": plans_per_s, "ping_ms": {"p99": ping_p99}}


def _ping_check(concurrency: dict[str, Any]) -> dict[str, Any]:
    return next(t for t in targets({"concurrency": concurrency}) if t["target"].startswith("ping p99"))


LEVELS = [_level(1, 60, 9.0), _level(2, 110, 4.0), _level(8, 120, 5.2)]


def test_ping_target_takes_the_worst_level_with_every_worker_busy() -> None:
    check = _ping_check({"workers": 2, "levels": LEVELS})
    assert check["pass"] is False and check["value"].startswith("5.20 ms")  # the 1-client level is not counted
    check = _ping_check({"workers": 2, "levels": LEVELS[:2]})
    assert check["pass"] is True and check["value"].startswith("4.00 ms")


def test_a_real_time_prober_is_a_diagnosis_that_never_passes_the_target() -> None:
    check = _ping_check({"workers": 2, "levels": LEVELS[:2], "prober_realtime": True})
    assert check["pass"] is None and "diagnosis" in check["note"]

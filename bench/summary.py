"""Per-planner, per-scenario summaries of judged records, and the issue's targets as checks."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .problems import SCENARIOS
from .stats import percentile, summary

VAMP_MEDIAN_MS = 0.24
"""VAMP 0.6.4's median planning time on the MBM panda on this machine, as stated in issue 5
(a constant: VAMP builds only from source here, so the harness does not run it)."""


def _timing_ms(record: dict[str, Any], keys: Sequence[str]) -> float | None:
    timings = record.get("timings") or {}
    values = [timings.get(k) for k in keys]
    if not values or any(not isinstance(v, int | float) for v in values):
        return None
    return 1000.0 * sum(values)  # the server reports seconds


def plan_simplify_keys(records: Sequence[dict[str, Any]]) -> list[str]:
    """The server's timing keys for the planning and simplification stages (by name)."""
    keys: set[str] = set()
    for r in records:
        keys |= set((r.get("timings") or {}).keys())
    chosen = sorted(k for k in keys if k.split("_")[0] in ("plan", "planning", "simplify", "simplification")
                    and not k.endswith("_total") and k not in ("planning_time",))
    return chosen


def scenario_summary(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(records)
    success = [r for r in records if r["success"]]
    safe = [r for r in success if r["safe"]]
    unsafe = [r for r in success if not r["safe"]]

    def kind_count(kind: str) -> int:
        return sum(1 for r in unsafe if any(v["kind"] == kind for v in (r["verdict"] or {}).get("violations", [])))

    latencies = [r["latency_ms"] for r in records]
    timing_keys = sorted({k for r in records for k in (r.get("timings") or {})})
    stage_ms = {}
    for key in timing_keys:
        values = [_timing_ms(r, [key]) for r in success]
        values = [v for v in values if v is not None]
        if values:
            stage_ms[key] = {"median": percentile(values, 50), "p95": percentile(values, 95)}
    outside = [r["latency_ms"] - 1000.0 * sum(v for v in r["timings"].values() if isinstance(v, int | float))
               for r in success if r.get("timings")]
    ps_keys = plan_simplify_keys(records)
    plan_simplify = [v for v in (_timing_ms(r, ps_keys) for r in success) if v is not None] if ps_keys else []
    return {
        "problems": n,
        "success": len(success),
        "success_percent": 100.0 * len(success) / n if n else None,
        "safe_success": len(safe),
        "safe_success_percent": 100.0 * len(safe) / n if n else None,
        "unsafe": len(unsafe),
        "unsafe_collision": kind_count("collision"),
        "unsafe_limits": sum(kind_count(k) for k in ("position_limit", "velocity_limit", "acceleration_limit")),
        "unsafe_endpoints": kind_count("start_mismatch") + kind_count("goal_mismatch"),
        "errors": sum(1 for r in records if str(r["status"]).startswith("error:")),
        "statuses": _count(str(r["status"]).split(":", 1)[0] for r in records if not r["success"]),
        "latency_ms": summary(latencies),
        "latency_success_ms": summary([r["latency_ms"] for r in success]),
        "stage_ms": stage_ms,
        "outside_stages_ms": summary(outside),
        "plan_simplify_keys": ps_keys,
        "plan_simplify_ms": summary(plan_simplify),
        "duration_s_median": percentile([r["duration_s"] for r in success if r["duration_s"] is not None], 50),
        "path_length_rad_median": percentile([r["path_length_rad"] for r in success
                                              if r["path_length_rad"] is not None], 50),
    }


def _count(values: Any) -> dict[str, int]:
    counts: dict[str, int] = {}
    for v in values:
        counts[v] = counts.get(v, 0) + 1
    return counts


def planner_summary(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    by_scenario = {s: scenario_summary([r for r in records if r["scenario"] == s]) for s in SCENARIOS}
    by_scenario = {s: v for s, v in by_scenario.items() if v["problems"]}
    return {"all": scenario_summary(records), **by_scenario}


def ratios(ours: dict[str, Any], peer: dict[str, Any]) -> dict[str, Any]:
    """ours / peer median latency per scenario (below 1: we are faster), and the speed-up."""
    out = {}
    for scenario, mine in ours.items():
        theirs = peer.get(scenario)
        if not theirs:
            continue
        a, b = mine["latency_ms"]["median"], theirs["latency_ms"]["median"]
        a95, b95 = mine["latency_ms"]["p95"], theirs["latency_ms"]["p95"]
        out[scenario] = {
            "median_ratio": a / b if a and b else None,
            "p95_ratio": a95 / b95 if a95 and b95 else None,
            "speedup_median": b / a if a and b else None,
            "safe_success_points": (mine["safe_success_percent"] or 0) - (theirs["safe_success_percent"] or 0),
        }
    return out


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Each target of issue 5 with the measured value and pass/fail (None: not measured)."""
    checks: list[dict[str, Any]] = []

    def add(name: str, value: Any, passed: bool | None, note: str = "") -> None:
        checks.append({"target": name, "value": value, "pass": passed, "note": note})

    server = results.get("summary", {}).get("plansidecar", {}).get("all")
    mplib = results.get("summary", {}).get("mplib", {}).get("all")
    if server:
        add("success >= 99.5 % at 1 s, no error replies", f"{server['success_percent']:.1f} %, "
            f"{server['errors']} error replies", server["success_percent"] >= 99.5 and server["errors"] == 0)
        unsafe = server["unsafe"] + sum(results["summary"].get(p, {}).get("all", {}).get("unsafe", 0)
                                        for p in ("core-in-process",))
        add("0 unsafe trajectories (server and in-process core)", unsafe, unsafe == 0)
        med, p95 = server["latency_ms"]["median"], server["latency_ms"]["p95"]
        meaningful = server["success_percent"] >= 90
        add("median <= 10 ms, p95 <= 100 ms (client-observed, 1 client)", f"{med:.1f} / {p95:.1f} ms",
            (med <= 10 and p95 <= 100) if meaningful else None,
            "" if meaningful else "not judged: fast failures are not fast plans")
        if mplib:
            speedup = mplib["latency_ms"]["median"] / med if med else None
            add(">= 50x faster than mplib's median, >= 99.5 % collision-free success",
                f"{speedup:.1f}x, {server['safe_success_percent']:.1f} % (mplib "
                f"{mplib['safe_success_percent']:.1f} %)",
                speedup is not None and speedup >= 50 and server["safe_success_percent"] >= 99.5)
        else:
            add(">= 50x faster than mplib's median, >= 99.5 % collision-free success", None, None, "mplib not run")
        ps = server["plan_simplify_ms"]["median"]
        add(f"server plan+simplify median <= 10 x VAMP's {VAMP_MEDIAN_MS} ms (constant from issue 5)",
            f"{ps:.2f} ms ({ps / VAMP_MEDIAN_MS:.1f}x VAMP; keys {'+'.join(server['plan_simplify_keys'])})"
            if ps is not None else None, ps <= 10 * VAMP_MEDIAN_MS if ps is not None else None,
            "" if ps is not None else "no plan/simplify timings in the replies")
    concurrency = results.get("concurrency")
    if concurrency:
        by_n = {row["clients"]: row for row in concurrency["levels"]}
        if 1 in by_n and 8 in by_n:
            scale = by_n[8]["throughput_plans_per_s"] / by_n[1]["throughput_plans_per_s"]
            add("8-client throughput >= 1.8x single-client", f"{scale:.2f}x", scale >= 1.8)
        workers = concurrency.get("workers") or 2
        busy = [row for row in concurrency["levels"] if row["clients"] >= workers]
        if busy:
            worst = max(row["ping_ms"]["p99"] for row in busy)
            diagnosis = concurrency.get("prober_realtime")
            add("ping p99 <= 5 ms while all workers are busy", f"{worst:.2f} ms (worst over N >= {workers})",
                None if diagnosis else worst <= 5,
                "prober under SCHED_RR (--prober-realtime): a diagnosis, not the target's measure" if diagnosis else "")
    memory = results.get("memory")
    if memory:
        add(f"RSS growth < 5 % over {memory['plans']} plans",
            f"{memory['growth_percent']:.2f} % (server process alone {memory['server_growth_percent']:.2f} %)",
            memory["growth_percent"] < 5,
            "; ".join(n for n in (memory.get("note", ""),
                                  "" if memory["plans"] >= 2000 else "fewer plans than the target's 2,000") if n))
    return checks

"""``python -m bench.profile_core``: where the in-process core's time goes, per plan.

Plans MBM problems with the planning core in this process (no server) and reports, at the
median plan: the stage timings the core returns, and what the compiled sphere checks cost
(calls from Python, states checked, time inside those calls including the call itself).
Profile with this before changing the checker, the planner or the simplifier; the numbers
in bench/RESULTS.md ("Profiles") came from it.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from . import inprocess
from .problems import select


def _instrument(counts: Counter) -> None:
    """Count every compiled scan and state check the checker makes (they are its only kernels)."""
    from plansidecar.service.planning.spheres import flat, prefilter

    def counted(kernel: Callable[..., Any], states_of: Callable[[tuple, Any], int]) -> Callable[..., Any]:
        def call(*args: Any) -> Any:
            t = time.perf_counter()
            out = kernel(*args)
            counts["kernel_s"] += time.perf_counter() - t
            counts["calls"] += 1
            counts["states"] += states_of(args, out)
            return out
        return call

    # a scan reports the position it stopped at; it began at `start` (argument 11)
    prefilter.flat.scan_polyline_flat = counted(flat.scan_polyline_flat, lambda a, out: int(out[0]) - int(a[11]))
    prefilter.flat.state_hits_flat = counted(flat.state_hits_flat, lambda a, out: 1)
    prefilter.flat.check_states_flat = counted(flat.check_states_flat, lambda a, out: len(a[8]))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.profile_core", description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=34, help="problems per scenario (default 34: ~100 in all)")
    parser.add_argument("--planning-time-s", type=float, default=1.0)
    args = parser.parse_args(argv)

    problems = select(args.problems)
    core = inprocess.load()
    for i, problem in enumerate(problems[:4]):  # compile and warm caches, not recorded
        inprocess.plan_once(core, problem, i, args.planning_time_s)
    counts: Counter = Counter()
    _instrument(counts)
    rows = []
    for i, problem in enumerate(problems):
        counts.clear()
        ms, reply = inprocess.plan_once(core, problem, i, args.planning_time_s)
        rows.append({"ms": ms, "ok": bool(reply.get("success")), **{k: 1000 * v for k, v in
                     (reply.get("timings") or {}).items()}, "calls": counts["calls"], "states": counts["states"],
                     "kernel_ms": 1000 * counts["kernel_s"]})

    def median(key: str) -> float:
        return statistics.median(r.get(key, 0.0) for r in rows)

    print(f"{len(rows)} problems, {sum(r['ok'] for r in rows)} solved; medians per plan:")
    print(f"  total {median('ms'):.2f} ms; stages: " + ", ".join(
        f"{k[:-2]} {median(k):.2f}" for k in ("setup_s", "plan_s", "simplify_s", "time_parameterize_s", "validate_s")))
    print(f"  sphere kernels: {median('calls'):.0f} calls, {median('states'):.0f} states, {median('kernel_ms'):.2f} ms"
          f" ({1000 * sum(r['kernel_ms'] for r in rows) / max(1, sum(r['states'] for r in rows)):.2f} us per state"
          " over all plans, call overhead included)")


if __name__ == "__main__":
    main()

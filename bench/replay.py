"""``python -m bench.replay ID [ID ...] [--seeds N]``: plan MBM problems with the in-process core
and print the referee's verdict for each, to chase a failure the benchmark reported."""

from __future__ import annotations

import argparse
import json
import sys

from . import inprocess
from .judge import Judge
from .problems import select
from .verify import CheckOptions


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.replay", description=__doc__.splitlines()[0])
    parser.add_argument("ids", nargs="+", help="problem ids such as table_pick/0021")
    parser.add_argument("--seeds", type=int, default=1, help="plan each problem with seeds 0..N-1")
    parser.add_argument("--planning-time-s", type=float, default=1.0)
    parser.add_argument("--check-step-rad", type=float, default=0.01)
    args = parser.parse_args(argv)

    by_id = {p.id: p for p in select()}
    unknown = [i for i in args.ids if i not in by_id]
    if unknown:
        parser.error(f"unknown problem ids: {', '.join(unknown)}")
    from .__main__ import acceleration_limits

    judge = Judge(acceleration_limits()[0], CheckOptions(max_step_rad=args.check_step_rad))
    core = inprocess.load()
    failures = 0
    for problem_id in args.ids:
        for seed in range(args.seeds):
            elapsed_ms, reply = inprocess.plan_once(core, by_id[problem_id], seed, args.planning_time_s)
            rows = reply.get("trajectory") or []
            record = judge.record(by_id[problem_id], "core-in-process", bool(reply.get("success")),
                                  str(reply.get("status")), elapsed_ms, [r[0] for r in rows], [r[1:] for r in rows],
                                  reply.get("joint_names") or [], reply.get("timings") or {},
                                  keep_failed_trajectory=False)
            failures += not record["safe"]
            verdict = record["verdict"] or {}
            print(json.dumps({"id": problem_id, "seed": seed, "status": record["status"],
                              "ms": round(elapsed_ms, 1), "safe": record["safe"], "rows": record["rows"],
                              "violations": verdict.get("violations", [])}))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

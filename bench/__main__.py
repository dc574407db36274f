"""``python -m bench``: the MotionBenchMaker benchmark, concurrency, memory, and peers.

Run from the repo root with the project's venv (``make bench`` / ``make bench-quick``).
Results go to bench/results/<date>-<machine>[-quick].json; complete runs (all suites, all
problems, not --quick) also rewrite the generated section of bench/RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from . import concurrency, inprocess, machine, mbm, memory, report
from .judge import Judge
from .passes import IN_PROCESS_PROBE, PARTS_PER_PASS, part_label, run_in_segments, server_parts
from .peers import mplib_run
from .problems import Problem, select
from .server import (
    ROBOT_CONFIG,
    ServerOptions,
    ServerProcess,
    realtime_permitted,
    realtime_priority,
)
from .stats import percentile
from .summary import planner_summary, ratios, targets
from .verify import CheckOptions

BENCH_DIR = Path(__file__).resolve().parent
RESULTS_DIR = BENCH_DIR / "results"
RESULTS_MD = BENCH_DIR / "RESULTS.md"
DEFAULT_PREEMPT_TICK_MS = 1.0
"""The server's --preempt-tick where the kernel permits it: ping p99 2.34-2.73 ms at 1-8 clients
against 4.61-5.17 ms without; 0.5 ms read 1.96-2.08 ms at twice the wake-ups (bench/RESULTS.md,
session 16)."""


@dataclass(frozen=True, slots=True)
class RunSize:
    """What a run plans when its options do not say (the --help text is written from these)."""

    problems_per_scenario: int | None
    """None: all of them."""
    plans_per_level: int
    memory_plans: int
    rounds: int


# plans_per_level 960 (blocks of 240 plans): a level's throughput is its plans over its wall
# time, and with 160 one hard plan near the 1 s budget moved a level's throughput by a third
# (1-client levels read 42-61 plans/s). With 480 (6 blocks per level) the 8 / 1 ratio read
# 1.74-2.15 over six runs, a spread its own blocks accounted for: resampling each run's blocks
# gave it a standard deviation of 0.13-0.15. With twice the blocks, runs 61-66 read 1.90-2.02
# and 0.09-0.14 (bench/RESULTS.md, session 12).
FULL = RunSize(problems_per_scenario=None, plans_per_level=960, memory_plans=2000, rounds=3)
QUICK = RunSize(problems_per_scenario=10, plans_per_level=32, memory_plans=200, rounds=1)


def _defaults(field: str) -> str:
    full, quick = getattr(FULL, field), getattr(QUICK, field)
    return f"default {'all' if full is None else full}; --quick {quick}"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK.problems_per_scenario} problems per scenario, short concurrency and memory "
                             "runs, no mplib unless --peers (< 2 minutes)")
    parser.add_argument("--suite", choices=("mbm", "concurrency", "memory", "cartesian", "all"), default="all")
    parser.add_argument("--problems", type=int, default=None, metavar="N",
                        help=f"problems per scenario ({_defaults('problems_per_scenario')})")
    parser.add_argument("--workers", type=int, default=None, help="server workers (default: the server's)")
    parser.add_argument("--server-realtime", choices=("auto", "on", "off"), default="auto",
                        help="serve with --realtime-priority 1 (the event loop and ZMQ I/O threads under "
                             "SCHED_RR); auto: where the kernel permits it (default)")
    parser.add_argument("--server-preempt-tick", type=float, default=None, metavar="MS",
                        help="serve with --preempt-tick MS (a SCHED_FIFO tick on every CPU while the plans fill them); "
                             f"default {DEFAULT_PREEMPT_TICK_MS:g} where real-time scheduling is permitted, else 0 (off)")
    parser.add_argument("--prober-realtime", action="store_true",
                        help="run the concurrency prober under SCHED_RR (a diagnosis: the ping figure then "
                             "leaves out the prober's own wait for a core)")
    parser.add_argument("--ping-interval-ms", type=float, default=1000 * concurrency.PING_INTERVAL_S,
                        help="the concurrency prober's interval between pings (default %(default)g ms)")
    parser.add_argument("--planning-time-s", type=float, default=1.0,
                        help="allowed_planning_time of every plan, seconds (default %(default)s)")
    parser.add_argument("--peers", action="store_true", help="run mplib even with --quick")
    parser.add_argument("--no-mplib", action="store_true", help="skip the mplib peer")
    parser.add_argument("--no-inprocess", action="store_true", help="skip the in-process core peer")
    parser.add_argument("--levels", default="1,2,4,8,16", help="concurrent clients per level (default %(default)s)")
    parser.add_argument("--plans-per-level", type=int, default=None,
                        help="plans per concurrency level and round, the same problems at every level, "
                             f"taken by its clients from a shared counter ({_defaults('plans_per_level')})")
    parser.add_argument("--rounds", type=int, default=None,
                        help="server passes over the MBM problems (cut in parts spread through mplib's run) "
                             f"and rounds of the concurrency levels ({concurrency.BLOCKS_PER_ROUND} blocks per "
                             "level each, the levels' blocks interleaved), pooled "
                             f"({_defaults('rounds')})")
    parser.add_argument("--memory-plans", type=int, default=None,
                        help=f"plans of the memory run ({_defaults('memory_plans')})")
    parser.add_argument("--check-step-rad", type=float, default=0.01,
                        help="largest joint step between states the checker tests (default %(default)s rad)")
    parser.add_argument("--write-md", action="store_true",
                        help="rewrite RESULTS.md even for --quick or a partial run")
    parser.add_argument("--no-md", action="store_true", help="never rewrite RESULTS.md")
    parser.add_argument("--out", type=Path, default=None, help="results JSON path")
    parser.add_argument("--note", default="", help="a line for RESULTS.md (e.g. 'taken under load')")
    return parser.parse_args(argv)


def log(message: str) -> None:
    sys.stderr.write(f"bench: {message}\n")
    sys.stderr.flush()


def acceleration_limits() -> tuple[list[float], str]:
    """The acceleration limits the server applies to the MBM panda, and where they came from."""
    from plansidecar.service.planning import RobotSpec, describe

    info = describe(RobotSpec(name=None, config=str(ROBOT_CONFIG)))
    group = info.group("panda_arm")
    assert group is not None
    index = [info.joint_names.index(n) for n in group.joint_names]
    return ([info.acceleration_limits[i] for i in index],
            f"{ROBOT_CONFIG.relative_to(BENCH_DIR.parent)} (acceleration_limits), as the server loads it")


def _run_mplib(problems: list[Problem], accel: list[float], planning_time_s: float, judge: Judge,
               results: dict[str, Any], between: Callable[[], None], segments: int) -> list[dict[str, Any]] | None:
    """mplib's judged records, planned in ``segments`` runs with ``between()`` after each but the
    last; None (and a note) when its venv cannot be made."""
    problem = mplib_run.ensure_venv()
    if problem is not None:
        results["notes"].append(f"mplib peer skipped: {problem}")
        log(results["notes"][-1])
        return None
    results["machine"]["packages"]["mplib"] = mplib_run.mplib_version()
    from .progress import Progress

    bar = Progress(len(problems), "mplib plans")
    raws: dict[str, dict[str, Any]] = {}

    def plan(chunk: list[Problem]) -> None:
        raws.update(mplib_run.run(chunk, accel, planning_time_s, on_record=lambda raw: bar.step(bool(raw["success"]))))

    run_in_segments(problems, segments, plan, between)
    bar.close()
    # judged after mplib is done, like the others: the referee must not share its cores
    bar = Progress(len(problems), "judging mplib")
    records: list[dict[str, Any]] = []
    for p in problems:
        raw = raws[p.id]
        records.append(judge.record(p, "mplib", raw["success"], raw["status"], 1000 * raw["planning_time_s"],
                                    raw["times"], raw["positions"], raw["joint_names"], keep_failed_trajectory=False))
        bar.step(bool(records[-1]["safe"]))
    bar.close()
    return records


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    started = time.time()
    size = QUICK if args.quick else FULL
    per_scenario = args.problems if args.problems is not None else size.problems_per_scenario
    problems = select(per_scenario)
    run_mplib = not args.no_mplib and (not args.quick or args.peers)
    plans_per_level = args.plans_per_level or size.plans_per_level
    memory_plans = args.memory_plans or size.memory_plans
    rounds = args.rounds or size.rounds
    levels = [int(n) for n in args.levels.split(",")]
    suites = {"mbm", "concurrency", "memory", "cartesian"} if args.suite == "all" else {args.suite}
    if args.quick:
        suites.discard("cartesian")  # ~40 s on its own: run it with --suite cartesian
    if args.server_realtime == "on" and not realtime_permitted():
        log("--server-realtime on: SCHED_RR is not permitted here (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= 1); "
            "auto serves without it where it is refused")
        return 2
    if args.prober_realtime and "concurrency" in suites and not realtime_permitted():
        # the prober would die at its first step and leave the level waiting for it
        log("--prober-realtime: SCHED_RR is not permitted here (needs CAP_SYS_NICE or RLIMIT_RTPRIO >= 1)")
        return 2

    accel, accel_source = acceleration_limits()
    options = CheckOptions(max_step_rad=args.check_step_rad)
    results: dict[str, Any] = {
        "command": "python -m bench " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])),
        "started": datetime.now().isoformat(timespec="seconds"),
        "machine": machine.facts(),
        "quick": args.quick,
        "problems_per_scenario": per_scenario,
        "planning_time_s": args.planning_time_s,
        "checker": {"max_step_rad": options.max_step_rad, "velocity_tol": options.velocity_tol,
                    "acceleration_tol": options.acceleration_tol, "position_tol_rad": options.position_tol_rad,
                    "endpoint_tol_rad": options.endpoint_tol_rad, "acceleration_limits": accel,
                    "acceleration_source": accel_source},
        "note": args.note,
        "records": {},
        "warmup_ms": {},
        "summary": {},
        "notes": [],
        "speed_ms": [],  # a fixed Python loop's time before each part of the run (machine.python_loop_ms)
    }
    workdir = Path(tempfile.mkdtemp(prefix="plansidecar-bench-"))
    judge = Judge(accel, options)
    rt = realtime_priority(args.server_realtime)
    results["server_realtime_priority"] = rt
    tick_ms = args.server_preempt_tick
    if tick_ms is None:
        tick_ms = DEFAULT_PREEMPT_TICK_MS if realtime_permitted() else 0.0
    results["server_preempt_tick_ms"] = tick_ms

    if "mbm" in suites:
        warmup = problems[:4]
        server_options = ServerOptions(workers=args.workers, realtime_priority=rt, preempt_tick_ms=tick_ms,
                                       log_path=workdir / "server-mbm.log")
        parts = server_parts(problems, rounds, PARTS_PER_PASS if run_mplib else 1)
        log(f"{len(problems)} problems, {rounds} server passes in {len(parts)} parts; "
            f"server log {server_options.log_path}")
        by_pass: dict[int, list[dict[str, Any]]] = {}

        def probe(at: str) -> None:
            """The machine's speed now, before a part of the run (outside any timed work)."""
            results["speed_ms"].append({"at": at, "ms": machine.python_loop_ms()})

        results["records"]["plansidecar"] = []  # filled with every pass at the end; first in the tables
        with ServerProcess(server_options) as server:
            results["server_command"] = " ".join(server.command)
            results["server_ping"] = server.ping_reply
            if not args.no_inprocess:  # a reference for the server's overhead, outside mplib's window
                probe(IN_PROCESS_PROBE)
                records, warm = inprocess.run(problems, judge, args.planning_time_s, warmup)
                results["records"]["core-in-process"], results["warmup_ms"]["core-in-process"] = records, warm
            remaining = list(parts)

            def server_part() -> None:
                """The next part of a server pass through the server, judged (the first warms up first)."""
                part = remaining.pop(0)
                number = len(parts) - len(remaining)
                probe(part_label(number))
                records, warm = mbm.run_server(server.endpoint, part.problems, judge, args.planning_time_s,
                                               () if by_pass else warmup)
                for record in records:
                    record["pass"], record["part"] = part.pass_number, number
                if not by_pass:
                    results["warmup_ms"]["plansidecar"] = warm
                by_pass.setdefault(part.pass_number, []).extend(records)

            # One part before mplib's first segment and one after each (see bench/passes.py).
            server_part()
            if run_mplib:
                mplib_records = _run_mplib(problems, accel, args.planning_time_s, judge, results,
                                           between=server_part, segments=max(1, len(remaining)))
                if mplib_records is not None:
                    results["records"]["mplib"] = mplib_records
            while remaining:
                server_part()
            idle_problems = problems[::mbm.IDLE_EVERY]
            idle_ms = mbm.idle_latency_ms(server.endpoint, idle_problems, args.planning_time_s)
            results["idle"] = {"gap_s": mbm.IDLE_GAP_S, "every": mbm.IDLE_EVERY, "problems": len(idle_problems),
                               "latency_ms": {"median": percentile(idle_ms, 50), "p95": percentile(idle_ms, 95)},
                               "back_to_back_ms": {"median": percentile(
                                   [r["latency_ms"] for r in by_pass[1][::mbm.IDLE_EVERY]], 50)}}
        passes = [by_pass[k] for k in sorted(by_pass)]
        results["records"]["plansidecar"] = [r for p in passes for r in p]
        results["server_passes"] = len(passes)
        for planner, records in results["records"].items():
            results["summary"][planner] = planner_summary(records)
        if "mplib" in results["summary"]:
            results["ratios_vs_mplib"] = {
                p: ratios(results["summary"][p], results["summary"]["mplib"])
                for p in results["summary"] if p != "mplib"}

    if "concurrency" in suites or "memory" in suites:
        server_options = ServerOptions(workers=args.workers, realtime_priority=rt, preempt_tick_ms=tick_ms,
                                       log_path=workdir / "server-load.log")
        with ServerProcess(server_options) as server:
            results["load_server_command"] = " ".join(server.command)
            workers = _workers_of(server.ping_reply) or args.workers
            if "concurrency" in suites:
                log(f"concurrency levels {levels}, {plans_per_level} plans per level, {rounds} rounds, {workers} workers")
                rows = concurrency.run(server.endpoint, problems, levels, plans_per_level, args.planning_time_s,
                                       log=log, prober_realtime=args.prober_realtime, rounds=rounds,
                                       ping_interval_s=args.ping_interval_ms / 1000)
                results["concurrency"] = {"workers": workers, "plans_per_level": plans_per_level, "rounds": rounds,
                                          "blocks_per_round": concurrency.BLOCKS_PER_ROUND,
                                          "levels": rows,
                                          "prober_realtime": args.prober_realtime,
                                          "ping_interval_s": args.ping_interval_ms / 1000}
            if "memory" in suites:
                results["memory"] = memory.run(server, problems, memory_plans,
                                               sample_every=max(10, memory_plans // 20),
                                               planning_time_s=args.planning_time_s)

    if "cartesian" in suites:
        from . import cartesian

        log("Cartesian and constrained suite (python -m bench.cartesian)")
        md = not args.no_md and (args.write_md or args.suite in ("all", "cartesian"))
        cartesian.main(["--out", str(workdir / "cartesian.md")] + (["--write-md"] if md else []))
        results["cartesian_md"] = (workdir / "cartesian.md").read_text()

    results["elapsed_s"] = time.time() - started
    results["targets"] = targets(results)
    out = args.out or RESULTS_DIR / f"{datetime.now():%Y-%m-%d}-{results['machine']['hostname']}" \
                                    f"{'-quick' if args.quick else ''}{'' if args.suite == 'all' else '-' + args.suite}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, separators=(",", ":"), default=str))
    log(f"results: {out}")
    # Only a complete default run replaces the tables; a partial one would drop the other suites.
    complete = not args.quick and args.suite == "all" and args.problems is None
    if not args.no_md and (args.write_md or complete):
        report.write(RESULTS_MD, results, out)
        log(f"tables: {RESULTS_MD}")
    print(report.summary_text(results))
    for check in results["targets"]:
        verdict = {True: "PASS", False: "FAIL", None: "n/a "}[check["pass"]]
        print(f"{verdict}  {check['target']}: {check['value']}" + (f"  ({check['note']})" if check["note"] else ""))
    return 0


def _workers_of(ping: dict[str, Any] | None) -> int | None:
    if not ping:
        return None
    workers = ping.get("workers")
    if isinstance(workers, int):
        return workers
    if isinstance(workers, dict):
        for key in ("total", "count", "size"):
            if isinstance(workers.get(key), int):
                return workers[key]
    if isinstance(workers, list):
        return len(workers)
    return None


if __name__ == "__main__":
    sys.exit(main())

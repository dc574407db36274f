"""bench/RESULTS.md: the generated tables between two markers; text outside them is kept."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .machine import SPEED_LOOP
from .passes import IN_PROCESS_PROBE, part_label
from .stats import percentile

BEGIN = "<!-- bench:generated:begin (python -m bench rewrites this part) -->"
END = "<!-- bench:generated:end -->"
PLANNER_LABELS = {"plansidecar": "plansidecar (server + client)", "core-in-process": "same core, in-process",
                  "mplib": "mplib 0.2.1 plan_qpos"}


def _tick_note(period_ms: float | None) -> str:
    if not period_ms:
        return ""
    return f"; a {period_ms:g} ms preempt tick on every CPU while the plans fill them (the server's --preempt-tick)"


def _f(value: Any, digits: int = 1) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def mbm_table(results: dict[str, Any]) -> list[str]:
    passes = results.get("server_passes", 1)
    where = (" (each pass in halves, one half before mplib's first segment and one after each of its "
             "segments, so the server's plans span the same minutes as mplib's)"
             if "mplib" in results.get("records", {}) else "")
    after = ", after the in-process core" if "core-in-process" in results.get("records", {}) else ""
    lines = [f"plansidecar planned every problem {passes} times{where}{after}; "
             "its rows pool every pass, and each pass's trajectories are judged.", ""] if passes > 1 else []
    lines += ["| planner | scenario | plans | success % | collision-free success % | unsafe (collision / limits / endpoints) "
             "| latency median / p95 ms | motion s (median) | path rad (median) |",
             "|---|---|---:|---:|---:|---|---:|---:|---:|"]
    for planner, by_scenario in results.get("summary", {}).items():
        for scenario, s in by_scenario.items():
            lat = s["latency_ms"]
            lines.append(
                f"| {PLANNER_LABELS.get(planner, planner)} | {scenario} | {s['problems']} | {_f(s['success_percent'])} "
                f"| {_f(s['safe_success_percent'])} | {s['unsafe']} ({s['unsafe_collision']} / {s['unsafe_limits']} / "
                f"{s['unsafe_endpoints']}) | {_f(lat['median'])} / {_f(lat['p95'])} | {_f(s['duration_s_median'], 2)} "
                f"| {_f(s['path_length_rad_median'], 2)} |")
    return lines


def speed_lines(results: dict[str, Any]) -> list[str]:
    """Each server part's median latency beside the fixed loop's time as it began."""
    probes = {p["at"]: p["ms"] for p in results.get("speed_ms", [])}
    by_part: dict[int, list[dict[str, Any]]] = {}
    for r in results.get("records", {}).get("plansidecar", []):
        if "part" in r:
            by_part.setdefault(r["part"], []).append(r)
    if not by_part or not probes:
        return []
    lines = [f"What the machine was like during the MBM suite: {SPEED_LOOP:,} iterations of a fixed pure-Python "
             "loop, timed just before each part of the run (this VM's speed drifts; a part that began slow "
             "tends to read slow), beside that part's client-observed median latency.", "",
             "| part of the run | fixed loop ms | plans | latency median ms |", "|---|---:|---:|---:|"]
    if IN_PROCESS_PROBE in probes:
        ip = [r["latency_ms"] for r in results["records"].get("core-in-process", [])]
        lines.append(f"| the in-process core | {_f(probes[IN_PROCESS_PROBE], 1)} | {len(ip)} "
                     f"| {_f(percentile(ip, 50) if ip else None)} |")
    for k, part in sorted(by_part.items()):
        lat = [r["latency_ms"] for r in part]
        lines.append(f"| {part_label(k)} (pass {part[0]['pass']}) | {_f(probes.get(part_label(k)), 1)} | {len(lat)} "
                     f"| {_f(percentile(lat, 50))} |")
    return lines + [""]


def idle_lines(results: dict[str, Any]) -> list[str]:
    idle = results.get("idle")
    if not idle or idle["latency_ms"]["median"] is None:
        return []
    return [f"After {idle['gap_s']:g} s idle before each request (an agent acting between plans; every "
            f"{idle['every']}th problem, {idle['problems']} in all), plansidecar's client-observed latency is median "
            f"{_f(idle['latency_ms']['median'])} / p95 {_f(idle['latency_ms']['p95'])} ms, against "
            f"{_f(idle['back_to_back_ms']['median'])} ms back to back for the same problems: on this VM a "
            f"core that has sat idle runs the next plan slower (cold caches), whoever's code it is.", ""]


def stage_table(results: dict[str, Any]) -> list[str]:
    lines: list[str] = []
    for planner in ("plansidecar", "core-in-process"):
        s = results.get("summary", {}).get(planner, {}).get("all")
        if not s or not s["stage_ms"]:
            continue
        keys = list(s["stage_ms"])
        lines += [f"Stage timings reported by {PLANNER_LABELS[planner]} (successful plans, ms, median / p95):", "",
                  "| " + " | ".join(keys) + " |", "|" + "---:|" * len(keys),
                  "| " + " | ".join(f"{_f(s['stage_ms'][k]['median'], 2)} / {_f(s['stage_ms'][k]['p95'], 2)}"
                                    for k in keys) + " |", ""]
        outside = s.get("outside_stages_ms", {})
        if outside.get("median") is not None:
            lines += [f"Latency outside the reported stages (latency minus their sum): median "
                      f"{outside['median']:.2f} ms, p95 {outside['p95']:.2f} ms.", ""]
    return lines


def ratio_table(results: dict[str, Any]) -> list[str]:
    ratios = results.get("ratios_vs_mplib")
    if not ratios:
        return []
    lines = ["Ratios against mplib, same problems, same machine, same run (ours / mplib; below 1 means faster):", "",
             "| planner | scenario | median latency ratio | p95 ratio | speed-up (mplib median / ours) "
             "| collision-free success, points over mplib |", "|---|---|---:|---:|---:|---:|"]
    for planner, by_scenario in ratios.items():
        for scenario, r in by_scenario.items():
            lines.append(f"| {PLANNER_LABELS.get(planner, planner)} | {scenario} | {_f(r['median_ratio'], 4)} "
                         f"| {_f(r['p95_ratio'], 4)} | {_f(r['speedup_median'])}x | {_f(r['safe_success_points'])} |")
    return lines + [""]


def concurrency_table(results: dict[str, Any]) -> list[str]:
    c = results.get("concurrency")
    if not c:
        return []
    rounds, blocks = c.get("rounds", 1), c.get("blocks_per_round", 1)
    interval_ms = 1000 * c["ping_interval_s"]
    lines = [f"Concurrency: N client processes (each its own scene) plan {c['plans_per_level']} problems per level "
             f"and round, taking them one at a time from a shared counter; server with {c['workers']} workers. "
             f"Each level runs in {rounds * blocks} blocks ({rounds} rounds of {blocks}), the levels' blocks "
             "interleaved in turn and in reverse (1, 2, ..., 16, 16, ..., 1, ...), and pooled (throughput: all its "
             "plans over all its blocks' wall time; the blocks column gives each). One pool of client processes "
             "serves every level, so none starts or exits while anything is measured"
             f"{'; event loop and ZMQ I/O threads under SCHED_RR' if results.get('server_realtime_priority') else ''}"
             f"{_tick_note(results.get('server_preempt_tick_ms'))}"
             f"; a prober process ({'SCHED_RR' if c.get('prober_realtime') else 'default policy'}) pings every "
             f"{interval_ms:g} ms, "
             "and a block counts the pings sent between its first client's start and its last client's end. "
             "The last column is how late the prober's own sleeps between pings wake up: when it is as large as "
             "the ping p99, the delay is CPU scheduling on the shared cores rather than the server's loop. "
             f"The fixed loop is {SPEED_LOOP:,} iterations of pure Python timed just before each block: this VM's "
             "speed drifts, and a block that began slow tends to read slow.", "",
             "| clients | plans | success | throughput plans/s | blocks plans/s | fixed loop before each block ms "
             "| x 1 client "
             "| latency median / p95 / p99 ms | ping median / p99 ms | ping errors "
             "| prober's own wake-up delay p99 ms |",
             "|---:|---:|---:|---:|---|---|---:|---|---|---:|---:|"]
    base = next((r["throughput_plans_per_s"] for r in c["levels"] if r["clients"] == 1), None)
    for r in c["levels"]:
        lat, ping = r["latency_ms"], r["ping_ms"]
        scale = r["throughput_plans_per_s"] / base if base else None
        per_block = " / ".join(_f(t, 1) for t in r["block_throughputs"])
        loops = " / ".join(_f(t, 1) for t in r["block_loop_ms"])
        lines.append(f"| {r['clients']} | {r['plans']} | {r['successes']} | {_f(r['throughput_plans_per_s'], 2)} "
                     f"| {per_block} | {loops} | {_f(scale, 2)} | {_f(lat['median'])} / {_f(lat['p95'])} / {_f(lat['p99'])} "
                     f"| {_f(ping['median'], 2)} / {_f(ping['p99'], 2)} | {r['ping_errors']} "
                     f"| {_f(r.get('prober_oversleep_ms', {}).get('p99'), 2)} |")
    failed = [f"{r['clients']} clients{_failed_plans(r['failures'])}" for r in c["levels"] if r.get("failures")]
    if failed:
        lines += ["", "Failed plans under load (replay with `python -m bench.replay ID`): " + "; ".join(failed) + "."]
    return lines + [""]


def memory_lines(results: dict[str, Any]) -> list[str]:
    m = results.get("memory")
    if not m:
        return []
    return [f"Memory: VmRSS of the server process plus its workers over {m['plans']} consecutive plans "
            f"(after {m['warmup_plans']} warm-up plans): {m['baseline_rss_kib'] / 1024:.0f} MiB -> "
            f"{m['final_rss_kib'] / 1024:.0f} MiB (peak {m['peak_rss_kib'] / 1024:.0f} MiB), growth "
            f"{m['growth_percent']:.2f} %; the server process alone {m['server_baseline_rss_kib'] / 1024:.1f} -> "
            f"{m['server_final_rss_kib'] / 1024:.1f} MiB ({m['server_growth_percent']:+.2f} %); "
            f"{m['failures']} failed plans{_failed_plans(m['failed'])}." + (f" {m['note']}." if m.get("note") else ""),
            ""]


def _failed_plans(failed: Sequence[Sequence[str]], limit: int = 10) -> str:
    """`` (`box/0030` timed_out x2, ...)``: which plans to replay (``python -m bench.replay ID``),
    each (problem, status) once with its count, in the order first seen."""
    counts = Counter((pid, code) for pid, code in failed)
    if not counts:
        return ""
    shown = ", ".join(f"`{pid}` {code}" + (f" x{n}" if n > 1 else "") for (pid, code), n in list(counts.items())[:limit])
    return f" ({shown}{f', and {len(counts) - limit} more' if len(counts) > limit else ''})"


def failure_lines(results: dict[str, Any], limit: int = 25) -> list[str]:
    """Which problems our planners failed or returned unsafe, so each can be replayed."""
    lines: list[str] = []
    for planner in ("plansidecar", "core-in-process"):
        bad = []
        for r in results.get("records", {}).get(planner, []):
            if not r["success"]:
                bad.append(f"`{r['id']}` {str(r['status'])[:90]}")
            elif not r["safe"]:
                first = (r["verdict"] or {}).get("violations", [{}])[0]
                bad.append(f"`{r['id']}` unsafe: {first.get('kind')} {first.get('detail', '')[:80]}"
                           + (f" {first['joint']}" if first.get("joint") else "")
                           + (f" {'/'.join(first['pair'])}" if first.get("pair") else ""))
        if bad:
            shown = bad[:limit]
            lines += [f"{PLANNER_LABELS[planner]}: {len(bad)} failed or unsafe" +
                      (f" (first {limit})" if len(bad) > limit else "") + ":", ""]
            lines += [f"- {b}" for b in shown] + [""]
    return lines


def targets_table(results: dict[str, Any]) -> list[str]:
    lines = ["| target (issue 5) | measured | pass |", "|---|---|---|"]
    for t in results.get("targets", []):
        verdict = {True: "pass", False: "**FAIL**", None: "not measured"}[t["pass"]]
        note = f" ({t['note']})" if t["note"] else ""
        lines.append(f"| {t['target']} | {_f(t['value'])}{note} | {verdict} |")
    return lines + [""]


def generated(results: dict[str, Any], json_path: Path) -> str:
    m = results["machine"]
    packages = ", ".join(f"{k} {v}" for k, v in m["packages"].items() if v)
    checker = results["checker"]
    load = m.get("load_average_at_start")
    lines = [
        BEGIN, "",
        f"Run {results['started']} on {m['cpu_model']}, {m['cores']} cores, {m['ram_gib']} GiB RAM, "
        f"Linux {m['kernel']}, Python {m['python']}; load average at start {_f(load[0], 2) if load else '–'} "
        f"({_f(results['elapsed_s'] / 60, 1)} min in all).",
        "",
        f"Command: `{results['command']}` (server: `{results.get('server_command', '–')}`). "
        f"Raw per-problem records: `{json_path.name}` in bench/results/.",
        "",
        f"Versions: {packages}.",
        "",
    ]
    if results.get("note"):
        lines += [f"Note: {results['note']}", ""]
    for note in results.get("notes", []):
        lines += [f"Note: {note}", ""]
    lines += ["### Targets", ""] + targets_table(results)
    if results.get("summary"):
        lines += [f"### MotionBenchMaker panda ({results['planning_time_s']} s planning time)", "",
                  "Latency is client-observed for plansidecar (request sent to reply decoded, every problem "
                  "including failures), the `plan()` call for the in-process core, and the whole "
                  "`plan_qpos` call (RRTConnect, simplification, TOPP-RA) for mplib. Every returned "
                  "trajectory of every planner is judged by bench/verify.py; \"unsafe\" counts returned "
                  "trajectories that fail it. Warm-up plans (first 4 problems, not recorded) precede "
                  "each planner's run. Every planner plans all problems back to back and is judged "
                  "afterwards, so the referee never shares the cores with a timed plan.", ""]
        lines += (mbm_table(results) + [""] + idle_lines(results) + speed_lines(results) + stage_table(results)
                  + ratio_table(results))
        failures = failure_lines(results)
        if failures:
            lines += ["Problems to replay (`python -m bench` records hold the unsafe trajectories):", ""] + failures
    lines += concurrency_table(results) + memory_lines(results)
    lines += ["### How trajectories are judged", "",
              f"bench/verify.py, independent of plansidecar.service: Pinocchio + coal on the URDF's collision "
              f"meshes (exact, no padding), world from the problem (MoveIt conventions), self-collision "
              f"pairs minus the SRDF's disable_collisions and adjacent links. States on the straight "
              f"line between consecutive rows at most {checker['max_step_rad']} rad apart in every joint "
              f"(every row included) must be contact-free. Positions within URDF limits "
              f"(+{checker['position_tol_rad']} rad); finite-difference velocities within URDF limits "
              f"(+{100 * checker['velocity_tol']:.1f} %); second divided differences within acceleration limits "
              f"{checker['acceleration_limits']} rad/s² (+{100 * checker['acceleration_tol']:.0f} %) from "
              f"{checker['acceleration_source']} — the URDF has none; mplib is given the same limits. "
              f"First and last rows within {checker['endpoint_tol_rad']} rad of start and goal.", "",
              "mplib runs in bench/.venv-mplib (numpy < 2) via bench/peers/mplib_peer.py: `Planner(panda.urdf, "
              "\"panda_link8\", srdf=panda.srdf, joint_vel_limits=<URDF>, joint_acc_limits=<same as above>)`, "
              "the world's boxes and cylinders as FCL objects, `plan_qpos(planning_time=1, time_step=0.01)` with "
              "its other defaults (rrt_range 0.1, simplify on).", "", END]
    return "\n".join(lines)


def write(path: Path, results: dict[str, Any], json_path: Path) -> None:
    block = generated(results, json_path)
    if path.exists():
        text = path.read_text()
        if BEGIN in text and END in text:
            head, rest = text.split(BEGIN, 1)
            tail = rest.split(END, 1)[1]
            path.write_text(head + block + tail)
            return
    path.write_text("# Benchmark results\n\n" + block + "\n")


def summary_text(results: dict[str, Any]) -> str:
    out = []
    for planner, by_scenario in results.get("summary", {}).items():
        s = by_scenario["all"]
        out.append(f"{planner:>16}: success {_f(s['success_percent'])} %, collision-free success "
                   f"{_f(s['safe_success_percent'])} %, unsafe {s['unsafe']}, latency median "
                   f"{_f(s['latency_ms']['median'])} ms p95 {_f(s['latency_ms']['p95'])} ms")
    return "\n".join(out)

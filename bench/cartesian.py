"""``python -m bench.cartesian``: Cartesian approaches and constrained carries on the panda.

Seeded random table scenes, planned in process by the real core (requests parsed and scenes
applied exactly as the server does). Reports success rate and latency (median / p95, ms) and
checks every successful reply independently with a fresh Pinocchio FK:

- approach: a Cartesian path (waypoints: above the grasp, then straight down 12-20 cm to it,
  tool pointing down) over a table with clutter; every row after the first waypoint within
  1 mm of the vertical line.
- carry: joint 1 swings 1-3 rad with the hand kept level (orientation constraint 0.1 rad about
  x and y) over a table, round a block hanging across the straight swing; every row's tilt
  within tolerance.

``--rejection`` also plans the carries with the constraint as a plain validity check in an
ordinary joint space (no projection) -- the alternative to OMPL's constrained planning the
core does not use -- so the choice stays measured. Prints a markdown snippet (``--out`` also
writes it, with a JSON of the records beside it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .stats import summary

READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
DOWN = [0.0, 1.0, 0.0, 0.0]
TIP = "panda_hand_tcp"
LEVEL_TOL_RAD = 0.1
LINE_TOL_M = 1e-3
PLANNING_TIME_S = 2.0


def _box(obj_id: str, size: list[float], xyz: list[float]) -> dict[str, Any]:
    return {"id": obj_id, "primitives": [{"type": "box", "dimensions": size}],
            "primitive_poses": [{"position": xyz, "orientation": [0, 0, 0, 1]}]}


def approach_problem(rng: np.random.Generator) -> dict[str, Any]:
    top = float(rng.uniform(0.05, 0.2))
    x, y = float(rng.uniform(0.35, 0.55)), float(rng.uniform(-0.25, 0.25))
    grasp_z = top + float(rng.uniform(0.12, 0.18))
    pre_z = grasp_z + float(rng.uniform(0.12, 0.2))
    objects = [_box("table", [0.8, 1.0, 0.04], [0.5, 0.0, top - 0.02])]
    for k in range(2):  # clutter on the table, away from the approach line
        while True:
            cx, cy = float(rng.uniform(0.2, 0.8)), float(rng.uniform(-0.45, 0.45))
            if np.hypot(cx - x, cy - y) > 0.18:
                break
        objects.append(_box(f"clutter{k}", [0.06, 0.06, 0.1], [cx, cy, top + 0.05]))
    data = {"joint_state": READY, "waypoints": [[x, y, pre_z, *DOWN], [x, y, grasp_z, *DOWN]],
            "allowed_planning_time": PLANNING_TIME_S}
    return {"kind": "approach", "data": data, "world": {"is_diff": False, "collision_objects": objects},
            "line": ([x, y, pre_z], [x, y, grasp_z])}


def carry_problem(rng: np.random.Generator, tolerance_rad: float = LEVEL_TOL_RAD) -> dict[str, Any]:
    top = float(rng.uniform(0.0, 0.15))
    j1_start = float(rng.uniform(-1.5, -0.5))
    j1_goal = j1_start + float(rng.uniform(1.0, 3.0))
    j1_goal = min(j1_goal, 2.5)
    mid = 0.5 * (j1_start + j1_goal)
    r, z = float(rng.uniform(0.3, 0.36)), float(rng.uniform(0.5, 0.6))
    # A block hanging at the hand's height on its straight swing: the carry must go round it.
    block = _box("block", [0.12, 0.12, 0.25], [r * np.cos(mid), r * np.sin(mid), z])
    objects = [_box("table", [1.2, 1.4, 0.04], [0.3, 0.0, top - 0.32]), block]
    data = {"joint_state": [j1_start, *READY[1:]], "target_joints": {"panda_joint1": j1_goal},
            "allowed_planning_time": PLANNING_TIME_S,
            "path_constraints": {"orientation": {"link": TIP, "orientation": DOWN,
                                                 "tolerance": [tolerance_rad, tolerance_rad, 3.1416]}}}
    return {"kind": "carry", "data": data, "world": {"is_diff": False, "collision_objects": objects}}


class Verifier:
    """Independent FK checks of the rows (a fresh Pinocchio data object)."""

    def __init__(self, core: Any, tolerance_rad: float = LEVEL_TOL_RAD) -> None:
        import pinocchio as pin

        self.tolerance = tolerance_rad
        self.pin = pin
        self.kin = core.kinematics
        self.group = self.kin.group(None)
        self.frame = self.kin.model.getFrameId(TIP)
        self.data = self.kin.model.createData()
        self.home = np.array(core.info.home)

    def _tips(self, rows: list[list[float]]) -> list[Any]:
        out = []
        for row in rows:
            q = self.home.copy()
            q[self.group.q_index] = row[1:]
            self.pin.framesForwardKinematics(self.kin.model, self.data, q)
            out.append(self.pin.SE3(self.data.oMf[self.frame]))
        return out

    def line_ok(self, rows: list[list[float]], line: tuple[list[float], list[float]]) -> bool:
        a, b = np.array(line[0]), np.array(line[1])
        tips = self._tips(rows)
        first = next((i for i, t in enumerate(tips) if np.linalg.norm(t.translation - a) <= LINE_TOL_M), None)
        if first is None:
            return False
        d = b - a
        for t in tips[first:]:
            s = np.clip((t.translation - a) @ d / (d @ d), 0.0, 1.0)
            if np.linalg.norm(t.translation - (a + s * d)) > LINE_TOL_M:
                return False
        return True

    def level_ok(self, rows: list[list[float]]) -> bool:
        target = self.pin.Quaternion(*DOWN).matrix()
        return all(np.all(np.abs(self.pin.log3(target.T @ t.rotation))[:2] <= self.tolerance)
                   for t in self._tips(rows))


def plan(core: Any, problem: dict[str, Any], seed: int) -> tuple[float, dict[str, Any]]:
    from plansidecar.protocol import parse_plan, parse_world_update
    from plansidecar.service.planning.api import PlanJob
    from plansidecar.service.scenes import SceneSnapshot, apply_update

    t0 = time.perf_counter()
    request = parse_plan(problem["data"])
    scene = apply_update(SceneSnapshot(f"bench{seed}", 0), parse_world_update(problem["world"]), core.info.link_names)
    outcome = core.plan(PlanJob(request, scene, None, seed, PLANNING_TIME_S))
    return (time.perf_counter() - t0) * 1000, outcome.reply


def plan_by_rejection(core: Any, problem: dict[str, Any], seed: int) -> tuple[float, bool]:
    """The carry with the constraint only in the validity check of a plain joint space."""
    from plansidecar.protocol import parse_plan, parse_world_update
    from plansidecar.protocol.motion import MotionFields
    from plansidecar.service.planning.api import PlanJob
    from plansidecar.service.planning.constraints import ConstrainedChecker, PathConstraints
    from plansidecar.service.planning.planner import OmplProblem
    from plansidecar.service.scenes import SceneSnapshot, apply_update

    t0 = time.perf_counter()
    request = parse_plan(problem["data"])
    scene = apply_update(SceneSnapshot(f"rej{seed}", 0), parse_world_update(problem["world"]), core.info.link_names)
    job = PlanJob(request, scene, None, seed, PLANNING_TIME_S)
    group = core.kinematics.group(None)
    full = np.array(core.info.home)
    full[group.q_index] = request.joint_state
    checker = core._checker(job, group, full)
    constraints = PathConstraints(core.kinematics, group, MotionFields.from_extra(request.extra), full)
    valid = ConstrainedChecker(checker, lambda qs: np.array([constraints.satisfied(q) for q in qs], dtype=bool))
    start = np.array(request.joint_state)
    goal = start.copy()
    goal[0] = request.target_joints["panda_joint1"]
    result = OmplProblem(valid, seed).plan(start, [goal], "RRTConnect", PLANNING_TIME_S)
    return (time.perf_counter() - t0) * 1000, result.path is not None


def _row(name: str, ok: list[bool], verified: list[bool], ms: list[float]) -> str:
    s = summary(ms)
    n = len(ok)
    return (f"| {name} | {n} | {sum(ok)}/{n} ({100 * sum(ok) / n:.0f} %) | {sum(verified)}/{sum(ok)} | "
            f"{s['median']:.0f} | {s['p95']:.0f} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.cartesian", description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=20, help="problems per kind (default 20)")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--rejection", action="store_true", help="also plan the carries by rejection")
    parser.add_argument("--tolerance", type=float, default=LEVEL_TOL_RAD, help="carry tilt tolerance (rad)")
    parser.add_argument("--out", type=Path, default=None, help="write the markdown snippet here (+ .json)")
    parser.add_argument("--write-md", action="store_true", help="put the snippet into bench/RESULTS.md")
    args = parser.parse_args(argv)

    from plansidecar.service.planning import RobotSpec, load_core

    core = load_core(RobotSpec("panda"))
    verifier = Verifier(core, args.tolerance)
    rng = np.random.default_rng(args.seed)
    problems = [approach_problem(rng) for _ in range(args.problems)] + \
        [carry_problem(rng, args.tolerance) for _ in range(args.problems)]
    plan(core, problems[0], 0)  # warm-up (first-call imports), not counted
    records = []
    for i, p in enumerate(problems):
        ms, reply = plan(core, p, i + 1)
        ok = bool(reply.get("success"))
        rows = reply.get("trajectory") or []
        verified = ok and (verifier.line_ok(rows, p["line"]) if p["kind"] == "approach" else verifier.level_ok(rows))
        records.append({"kind": p["kind"], "ms": ms, "success": ok, "verified": verified,
                        "status": str(reply.get("status")), "fraction": reply.get("fraction"),
                        "duration_s": rows[-1][0] if rows else None, "timings": reply.get("timings")})
        sys.stderr.write(f"bench.cartesian: {i + 1}/{len(problems)} {p['kind']} {ms:.0f} ms "
                         f"{reply.get('status')!s:.60}\n")
    lines = ["| suite | problems | success | rows verified | median ms | p95 ms |", "|---|---|---|---|---|---|"]
    for kind, name in (("approach", "Cartesian approach (waypoints, 1 mm line check)"),
                       ("carry", f"Constrained carry (hand level {args.tolerance:g} rad, OMPL ProjectedStateSpace)")):
        rs = [r for r in records if r["kind"] == kind]
        lines.append(_row(name, [r["success"] for r in rs], [r["verified"] for r in rs], [r["ms"] for r in rs]))
    if args.rejection:
        rej = [plan_by_rejection(core, p, i + 1) for i, p in enumerate(problems) if p["kind"] == "carry"]
        lines.append(_row("Constrained carry by rejection (plain joint space, not used)", [ok for _, ok in rej],
                          [ok for _, ok in rej], [ms for ms, _ in rej]))
        records += [{"kind": "carry-rejection", "ms": ms, "success": ok} for ms, ok in rej]
    snippet = "\n".join([f"Panda, in process, seed {args.seed}, {args.problems} problems per kind, "
                         f"allowed_planning_time {PLANNING_TIME_S} s, carry tolerance {args.tolerance:g} rad, "
                         f"`python -m bench.cartesian {_shown(sys.argv[1:] if argv is None else argv)}`", "", *lines])
    print(snippet)
    if args.out:
        args.out.write_text(snippet + "\n")
        args.out.with_suffix(".json").write_text(json.dumps(records, indent=1))
    if args.write_md:
        write_block(RESULTS_MD, snippet)
    return 0


def _shown(argv: list[str]) -> str:
    """The command's arguments without ``--out PATH`` (a scratch path says nothing to a reader)."""
    shown, skip = [], False
    for arg in argv:
        if skip or arg == "--out":
            skip = not skip
            continue
        shown.append(arg)
    return " ".join(shown)


RESULTS_MD = Path(__file__).resolve().parent / "RESULTS.md"
BEGIN, END = "<!-- bench:cartesian:begin -->", "<!-- bench:cartesian:end -->"


def write_block(path: Path, snippet: str) -> None:
    """Replace this suite's block in RESULTS.md (appended the first time); the rest is kept."""
    text = path.read_text() if path.exists() else ""
    block = f"{BEGIN}\n## Cartesian paths and path constraints (issue 8)\n\n{snippet}\n{END}"
    if BEGIN in text and END in text:
        text = text[: text.index(BEGIN)] + block + text[text.index(END) + len(END):]
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    path.write_text(text)


if __name__ == "__main__":
    raise SystemExit(main())

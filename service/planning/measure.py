"""Per-stage timings of the core on MBM problems, in process (a development aid; benchmarks live in bench/).

    python -m plansidecar.service.planning.measure ROBOT_DIR MBM_JSON... [--every N]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from plansidecar.protocol import parse_plan, parse_world_update
from plansidecar.service.planning import PlanJob, RobotSpec, load_core
from plansidecar.service.scenes import SceneSnapshot, apply_update

STAGES = ("setup_s", "ik_s", "plan_s", "simplify_s", "time_parameterize_s", "validate_s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("robot_dir")
    ap.add_argument("problems", nargs="+")
    ap.add_argument("--every", type=int, default=1)
    args = ap.parse_args()
    d = Path(args.robot_dir)
    core = load_core(RobotSpec(None, urdf=str(d / "panda.urdf"), srdf=str(d / "panda.srdf"), package_dirs=(str(d),)))
    names = core.info.group("panda_arm").joint_names
    rows = []
    for path in args.problems:
        for i, p in enumerate(json.loads(Path(path).read_text())["problems"][:: args.every]):
            scene = apply_update(SceneSnapshot(f"s{i}", 0), parse_world_update({**p["world"], "is_diff": False}),
                                 core.info.link_names)
            req = parse_plan({"joint_state": [p["start"][j] for j in names], "target_joints": p["goal"],
                              "planning_group": "panda_arm", "allowed_planning_time": 1.0})
            t = time.perf_counter()
            out = core.plan(PlanJob(req, scene, None, i, 1.0))
            rows.append((out.reply["status"], time.perf_counter() - t, out.reply["timings"]))
    ok = sum(r[0] == "success" for r in rows)
    total = np.array([r[1] for r in rows]) * 1e3
    print(f"{ok}/{len(rows)} success; total median {np.median(total):.1f} ms, p95 {np.percentile(total, 95):.1f} ms")
    for s in STAGES:
        v = np.array([r[2].get(s, 0.0) for r in rows]) * 1e3
        print(f"  {s:22s} median {np.median(v):7.2f} ms   p95 {np.percentile(v, 95):7.2f} ms")
    for status in sorted({r[0] for r in rows} - {"success"}):
        print("  failed:", status, sum(r[0] == status for r in rows))


if __name__ == "__main__":
    main()

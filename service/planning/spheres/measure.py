"""Measures the sphere prefilter on the MBM panda and scenes (timings are for bench notes,
never asserted by tests).

    python -m plansidecar.service.planning.spheres.measure [--robot-dir D] [--mbm-dir D] [--states N]

Reports: tree / table build and cache-load times, per-scene checker build, cost per state and
per edge (spheres alone and with coal confirming hits), false-positive shares against coal,
and numba's cold-compile and cached warm-up times (in fresh subprocesses).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

REPO = Path(__file__).resolve().parents[3]


def _timed(fn, repeat: int = 1) -> tuple[float, object]:
    t = time.perf_counter()
    for _ in range(repeat):
        out = fn()
    return (time.perf_counter() - t) / repeat, out


def _warm_up_seconds(cache_dir: str | None) -> float:
    env = dict(os.environ)
    if cache_dir:
        env["NUMBA_CACHE_DIR"] = cache_dir
    code = "from plansidecar.service.planning.spheres import warm_up; print(warm_up())"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    from plansidecar.protocol.world import parse_world_update
    from plansidecar.service.planning.api import RobotSpec
    from plansidecar.service.planning.model import load_kinematics
    from plansidecar.service.planning.robot_geometry import load_robot_geometry
    from plansidecar.service.planning.robots import resolve
    from plansidecar.service.planning.scene_geometry import build_world
    from plansidecar.service.scenes import SceneSnapshot, apply_update

    from ..checker import edge_states
    from . import robot as robot_module
    from .pair_tables import build_pair_tables
    from .prefilter import SpherePrefilterFactory
    from .robot import load_robot_spheres

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot-dir", default=str(REPO / "tests" / "data" / "mbm_panda"))
    p.add_argument("--mbm-dir", default=str(REPO / "tests" / "data" / "mbm"))
    p.add_argument("--states", type=int, default=5000)
    p.add_argument("--edges", type=int, default=60)
    p.add_argument("--skip-compile", action="store_true", help="skip the cold numba compile (~15 s)")
    args = p.parse_args(argv)

    rd = Path(args.robot_dir)
    spec = RobotSpec(name=None, urdf=str(rd / "panda.urdf"), srdf=str(rd / "panda.srdf"), package_dirs=(str(rd),))
    kin = load_kinematics(resolve(spec))
    robot = load_robot_geometry(kin)
    model = kin.model
    report: dict[str, object] = {}

    if not args.skip_compile:
        with tempfile.TemporaryDirectory() as d:
            report["numba_cold_compile_s"] = round(_warm_up_seconds(d), 2)
    report["numba_cached_warm_up_s"] = round(_warm_up_seconds(None), 3)

    with tempfile.TemporaryDirectory() as cache:
        robot_module._MEMORY.clear()
        t, spheres = _timed(lambda: load_robot_spheres(model, robot.geometry, cache_dir=cache))
        report["tree_build_meshes_s"] = round(t, 2)
        robot_module._MEMORY.clear()
        t, _ = _timed(lambda: load_robot_spheres(model, robot.geometry, cache_dir=cache))
        report["tree_load_from_disk_ms"] = round(1e3 * t, 2)
        report["spheres_root_medium_fine"] = spheres.level_counts()
        t, _ = _timed(lambda: build_pair_tables(model, robot.geometry, robot.self_pairs, 0.02, cache))
        report["pair_tables_build_s"] = round(t, 2)
        t, _ = _timed(lambda: build_pair_tables(model, robot.geometry, robot.self_pairs, 0.02, cache))
        report["pair_tables_load_ms"] = round(1e3 * t, 2)

        factory = SpherePrefilterFactory(cache_dir=cache)
        rng = np.random.default_rng(0)
        scenes = {}
        for f in sorted(Path(args.mbm_dir).glob("*.json")):
            problems = json.loads(f.read_text())["problems"]
            update = parse_world_update({**problems[0]["world"], "is_diff": False})
            scene = apply_update(SceneSnapshot("m", 0), update, [fr.name for fr in model.frames])
            world = build_world(kin, robot, scene, pin.neutral(model))
            t, prefilter = _timed(lambda w=world: factory(kin, w))  # first: builds hull trees + tables
            t2, prefilter = _timed(lambda w=world: factory(kin, w), 20)
            scenes[f.stem] = (world, prefilter, problems)
            report[f"{f.stem}.prefilter_first_build_s"] = round(t, 2)
            report[f"{f.stem}.prefilter_per_scene_ms"] = round(1e3 * t2, 3)
            report[f"{f.stem}.obstacles"] = len(prefilter.obstacle_geometry)

        for name, (world, prefilter, problems) in scenes.items():
            data, gdata = model.createData(), pin.GeometryData(world.geometry)
            manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(model, world.geometry, gdata)
            states = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, (args.states, model.nq))
            prefilter.certainly_free(states[:2])
            t, free = _timed(lambda s=states, pf=prefilter: pf.certainly_free(s))
            t_exact, exact = _timed(lambda s=states, d=data, m=manager: np.array(
                [pin.computeCollisions(model, d, m, q, True) for q in s]))
            report[f"{name}.sphere_us_per_state"] = round(1e6 * t / len(states), 2)
            report[f"{name}.broadphase_mesh_us_per_state"] = round(1e6 * t_exact / len(states), 2)
            report[f"{name}.colliding_share"] = round(float(exact.mean()), 3)
            report[f"{name}.false_positive_share_of_free"] = round(float(np.mean(~free[~exact])), 4)
            report[f"{name}.misses"] = int((free & exact).sum())
            assert not (free & exact).any(), "sphere prefilter missed a collision"

            # edges: problem start -> random nearby states, 0.01 rad L-inf
            checker = prefilter.checker
            edges = []
            for k in range(args.edges):
                qa = np.zeros(model.nq)
                for jn, v in problems[k % len(problems)]["start"].items():
                    if model.existJointName(jn):
                        qa[model.joints[model.getJointId(jn)].idx_q] = v
                qb = np.clip(qa + rng.uniform(-1.0, 1.0, model.nq), model.lowerPositionLimit, model.upperPositionLimit)
                edges.append((qa, qb))
            checker.edge_clear(*edges[0], 0.01)
            t, results = _timed(lambda e=edges, c=checker: [c.edge_clear(a, b, 0.01) for a, b in e])
            n_states = sum(r.total for r in results)
            report[f"{name}.edge_sphere_scan_us_per_edge"] = round(1e6 * t / len(edges), 1)
            report[f"{name}.edge_states_mean"] = round(n_states / len(edges), 1)
            report[f"{name}.edges_sphere_clear_share"] = round(np.mean([r.clear for r in results]), 3)

            def confirm(q, hits, d=data, m=manager):
                return bool(pin.computeCollisions(model, d, m, q, True))

            t, valid = _timed(lambda e=edges, c=checker: [c.motion_valid(a, b, 0.01, confirm) for a, b in e])
            report[f"{name}.edge_with_coal_confirm_us_per_edge"] = round(1e6 * t / len(edges), 1)

            def mesh_only(a, b, d=data, m=manager):
                # the core's own order (bisection), one broad-phase mesh check per state
                return not any(pin.computeCollisions(model, d, m, q, True) for q in edge_states(a, b, 0.01))

            t, valid_ref = _timed(lambda e=edges: [mesh_only(a, b) for a, b in e])
            report[f"{name}.edge_mesh_only_us_per_edge"] = round(1e6 * t / len(edges), 1)
            assert valid == valid_ref, "edge verdicts differ from the mesh-only reference"
    width = max(len(k) for k in report)
    for k, v in report.items():
        print(f"{k:<{width}}  {v}")


if __name__ == "__main__":
    main()

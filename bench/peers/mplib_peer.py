"""Peer (b): mplib 0.2.1's ``plan_qpos`` on the same MBM problems, run in its own venv.

mplib needs numpy < 2 and our stack needs numpy 2, so the harness runs this script with
bench/.venv-mplib/bin/python. It imports nothing from plansidecar or bench (so it runs in that
venv as a plain file), reads problems as JSON lines (``Problem.to_json``) from a file or stdin,
and writes one JSON line per problem to stdout:

    {"id", "success", "status", "planning_time_s", "joint_names", "times", "positions"}

``planning_time_s`` is the wall time of the whole ``plan_qpos`` call (OMPL RRTConnect +
simplification + TOPP-RA + sampling), the figure a user of mplib waits for.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from mplib import Planner, Pose
from mplib.collision_detection import fcl

HERE = Path(__file__).resolve().parent
DEFAULT_ROBOT = HERE.parent / "data" / "mbm_panda"


def _pose(pose: dict[str, Any] | None) -> Pose:
    if not pose:
        return Pose()
    x, y, z, w = pose.get("orientation", [0.0, 0.0, 0.0, 1.0])
    return Pose(p=np.asarray(pose.get("position", [0.0, 0.0, 0.0]), dtype=float), q=np.array([w, x, y, z], dtype=float))


def _shape(primitive: dict[str, Any]) -> Any:
    kind, dims = primitive["type"].lower(), [float(d) for d in primitive["dimensions"]]
    if kind == "box":
        return fcl.Box(np.array(dims))
    if kind == "cylinder":
        return fcl.Cylinder(dims[1], dims[0])  # MoveIt [height, radius]; fcl (radius, lz)
    if kind == "sphere":
        return fcl.Sphere(dims[0])
    raise ValueError(f"unsupported primitive {kind!r}")


def set_world(planner: Planner, world: dict[str, Any], previous: list[str]) -> list[str]:
    for name in previous:
        planner.remove_object(name)
    names = []
    for obj in world.get("collision_objects", []):
        object_pose = _pose(obj.get("pose"))
        primitives = obj.get("primitives", [])
        poses = obj.get("primitive_poses") or [None] * len(primitives)
        for i, (primitive, pose) in enumerate(zip(primitives, poses, strict=True)):
            name = f"{obj['id']}#{i}"
            planner.planning_world.add_object(name, fcl.CollisionObject(_shape(primitive), object_pose * _pose(pose)))
            names.append(name)
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="?", help="JSON-lines file of problems (default: stdin)")
    parser.add_argument("--robot-dir", default=str(DEFAULT_ROBOT))
    parser.add_argument("--planning-time-s", type=float, default=1.0)
    parser.add_argument("--time-step-s", type=float, default=0.01, help="TOPP-RA sampling step of the output rows")
    parser.add_argument("--acceleration-limits", default=None,
                        help="comma-separated rad/s^2 for TOPP-RA (default: mplib's 1.0 each)")
    args = parser.parse_args(argv)

    # mplib prints to stdout from Python and C++ ("Invalid start state!"): keep our JSON lines on
    # a private copy of fd 1 and send everything else written to fd 1 to stderr.
    out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    robot = Path(args.robot_dir)
    lines = (Path(args.problems).read_text() if args.problems else sys.stdin.read()).splitlines()
    problems = [json.loads(line) for line in lines if line.strip()]
    joint_names = problems[0]["joint_names"] if problems else []
    velocity = _urdf_velocity_limits(robot / "panda.urdf", joint_names)
    acceleration = ([float(a) for a in args.acceleration_limits.split(",")] if args.acceleration_limits
                    else [1.0] * len(joint_names))
    workdir = tempfile.TemporaryDirectory(prefix="mplib-peer-")
    urdf, srdf = _robot_copy(robot, Path(workdir.name))
    planner = Planner(urdf, "panda_link8", srdf=srdf, joint_vel_limits=velocity, joint_acc_limits=acceleration)
    objects: list[str] = []
    for problem in problems:
        objects = set_world(planner, problem["world"], objects)
        start = np.asarray(problem["start"], dtype=float)
        goal = np.asarray(problem["goal"], dtype=float)
        t0 = time.perf_counter()
        try:
            result = planner.plan_qpos([goal], start, planning_time=args.planning_time_s, time_step=args.time_step_s)
        except Exception as exc:  # noqa: BLE001 — a peer failure is a data point, not a crash
            result = {"status": f"exception: {type(exc).__name__}: {exc}"}
        elapsed = time.perf_counter() - t0
        success = result.get("status") == "Success"
        record = {"id": problem["id"], "success": success, "status": str(result.get("status")),
                  "planning_time_s": elapsed, "joint_names": joint_names,
                  "times": result["time"].tolist() if success else [],
                  "positions": result["position"].tolist() if success else []}
        out.write(json.dumps(record) + "\n")
        out.flush()
    return 0


def _robot_copy(robot: Path, workdir: Path) -> tuple[str, str]:
    """URDF and SRDF in a scratch folder beside a link to the meshes.

    mplib resolves ``package://meshes/..`` to ``meshes/..`` next to the URDF and writes a
    rewritten ``*_mplib.urdf`` there; doing that in a scratch folder keeps bench/data clean.
    """
    (workdir / "meshes").symlink_to(robot / "meshes", target_is_directory=True)
    for name in ("panda.urdf", "panda.srdf"):
        shutil.copyfile(robot / name, workdir / name)
    return str(workdir / "panda.urdf"), str(workdir / "panda.srdf")


def _urdf_velocity_limits(urdf: Path, joint_names: list[str]) -> list[float]:
    import xml.etree.ElementTree as ET

    limits = {j.get("name"): float(j.find("limit").get("velocity"))
              for j in ET.parse(urdf).getroot().iter("joint") if j.find("limit") is not None}
    return [limits[n] for n in joint_names]


if __name__ == "__main__":
    sys.exit(main())

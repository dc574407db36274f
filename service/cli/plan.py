"""``plansidecar plan``: plan one motion (in process, or on a running server) and save it.

Exit status: 0 when the plan succeeded, 1 when planning ran and failed (the status says why),
2 for a mistake in the arguments or a server that cannot be reached.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from . import CliError

EXIT_PLAN_FAILED = 1


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from ..tools.robot_spec import add_robot_arguments

    p = subparsers.add_parser(
        "plan", help="plan one motion and print (or save) the trajectory",
        description="Plan from a joint state to a joint or pose goal. Without --host/--port the robot is "
                    "loaded and planned for in this process; with them, a running `plansidecar serve` "
                    "plans. Exit status 0: success, 1: planning failed (see status), 2: usage or "
                    "connection error.",
        epilog="examples:\n"
               "  plansidecar plan --target-joints '{\"panda_joint1\": 0.5, \"panda_joint4\": -1.8}' -o traj.json\n"
               "  plansidecar plan --target-pose 0.4,0.2,0.5,0,1,0,0 --world scene.yaml --port 5556\n"
               "  plansidecar plot traj.json -o traj.png && plansidecar view traj.json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add_robot_arguments(p, what="to plan for in process")
    goal = p.add_mutually_exclusive_group(required=True)
    goal.add_argument("--target-joints", metavar="JSON",
                      help='joint goal: {"joint": radians, ...} (or @file.json); unnamed group joints keep '
                           "their start value")
    goal.add_argument("--target-pose", metavar="X,Y,Z,QW,QX,QY,QZ",
                      help="pose goal of the group's tip link in the base frame (metres; quaternion w first)")
    p.add_argument("--joint-state", metavar="Q",
                   help="start state, radians: group joints in group order or every joint in model order, "
                        "as 0.1,0.2,... or a JSON list (default: the robot's home / the server's last state)")
    p.add_argument("--world", type=Path, metavar="FILE",
                   help="world_update to plan in (YAML or JSON; MoveIt PlanningScene-diff shape)")
    p.add_argument("--group", dest="planning_group", default=None, help="planning group (default: the robot's)")
    p.add_argument("--planner-id", default=None, help="OMPL planner (default RRTConnect)")
    p.add_argument("--planning-time", type=float, default=None, metavar="S",
                   help="allowed planning time, seconds (default: 5)")
    p.add_argument("--velocity-scaling", type=float, default=None, metavar="F", help="max velocity scaling, (0, 1]")
    p.add_argument("--acceleration-scaling", type=float, default=None, metavar="F",
                   help="max acceleration scaling, (0, 1]")
    p.add_argument("--sample-dt", type=float, default=None, metavar="S", help="seconds between trajectory rows")
    p.add_argument("--seed", type=int, default=0, help="random seed of an in-process plan (default 0)")
    remote = p.add_argument_group("running server (any of these selects it instead of planning in process)")
    remote.add_argument("--host", default=None,
                        help="server host (with --port alone: $PLANSIDECAR_HOST, else 127.0.0.1)")
    remote.add_argument("--port", type=int, default=None,
                        help="server port (with --host alone: $PLANSIDECAR_PORT, else 5556)")
    remote.add_argument("--token", default=None,
                        help="api token (default: $PLANSIDECAR_API_TOKEN or $MOVEIT2_API_TOKEN); "
                             "sent in plaintext over TCP")
    remote.add_argument("--timeout-ms", type=int, default=None,
                        help="how long to wait for the plan reply (default: planning time + 10 s)")
    p.add_argument("-o", "--output", type=Path, default=None, metavar="FILE",
                   help="write the trajectory: .json (reply + robot + limits + world) or .csv (rows)")
    p.set_defaults(run=run)


def request_data(args: argparse.Namespace) -> dict[str, Any]:
    from ..tools import plan_input

    data: dict[str, Any] = {}
    if args.target_joints is not None:
        data["target_joints"] = plan_input.target_joints(args.target_joints)
    if args.target_pose is not None:
        data["target_pose"] = plan_input.target_pose(args.target_pose)
    if args.joint_state is not None:
        data["joint_state"] = plan_input.numbers(args.joint_state, "--joint-state")
    if args.world is not None:
        data["world_update"] = plan_input.world_file(args.world)
    options = {"planning_group": args.planning_group, "planner_id": args.planner_id,
               "allowed_planning_time": args.planning_time, "max_velocity_scaling_factor": args.velocity_scaling,
               "max_acceleration_scaling_factor": args.acceleration_scaling, "sample_dt": args.sample_dt}
    data.update({k: v for k, v in options.items() if v is not None})
    plan_input.check(data)
    return data


def run(args: argparse.Namespace) -> int:
    from ..tools.plan_input import PlanInputError
    from ..tools.plan_runs import PlanRunError
    from ..tools.trajectory_file import TrajectoryFileError

    if args.output is not None and args.output.suffix.lower() not in (".json", ".csv"):
        raise CliError(f"{args.output}: name the output .json (reply, robot, limits) or .csv (rows only)")
    try:
        data = request_data(args)
        run_, traj = _plan(args, data)
    except (PlanInputError, PlanRunError) as exc:
        raise CliError(str(exc)) from None
    print(_summary(run_.reply, run_.where, traj.group))
    if args.output is not None:
        if not traj.rows:
            print(f"not writing {args.output}: the plan has no trajectory", file=sys.stderr)
        else:
            from ..tools.trajectory_file import save

            try:
                save(args.output, traj)
            except TrajectoryFileError as exc:
                raise CliError(str(exc)) from None
            print(f"wrote      {args.output}")
    return 0 if run_.reply.get("success") else EXIT_PLAN_FAILED


def _plan(args: argparse.Namespace, data: dict[str, Any]) -> tuple[Any, Any]:
    from ..tools import plan_runs
    from ..tools.plan_runs import PlanRunError
    from ..tools.robot_spec import spec_from_args

    explicit_robot = bool(args.robot or args.urdf or args.robot_config)
    if args.host is None and args.port is None:
        from ..tools.extras import ExtraMissing, require_planning

        try:
            require_planning("planning in process (or pass --host/--port to use a server)")
        except ExtraMissing as exc:
            raise PlanRunError(str(exc)) from None
        spec = spec_from_args(args)
        run_ = plan_runs.in_process(spec, data, args.seed)
        return run_, trajectory_file(run_, data)
    from plansidecar.client import tcp_endpoint

    from .serve import TOKEN_ENV

    host = args.host or os.environ.get("PLANSIDECAR_HOST") or "127.0.0.1"
    if host in ("0.0.0.0", "::", "*"):
        host = "127.0.0.1"  # the server's bind-everything address, reached locally (as ping does)
    try:
        port = args.port or int(os.environ.get("PLANSIDECAR_PORT") or 5556)
        endpoint = tcp_endpoint(host, port)
    except ValueError as exc:
        raise PlanRunError(f"server address: {exc}") from None
    token = args.token or next((os.environ[n] for n in TOKEN_ENV if os.environ.get(n)), None)
    run_, health = plan_runs.remote(endpoint, token, data, args.timeout_ms, expect_robot=args.robot)
    served = health.get("robot")
    from ..planning import RobotSpec, RobotSpecError, builtin_robot_names, describe

    spec = spec_from_args(args) if explicit_robot else (
        RobotSpec(name=served) if served in builtin_robot_names() else None)
    if spec is not None:
        try:
            run_.info, run_.spec = describe(spec), spec
        except (RobotSpecError, ImportError):
            pass  # a robot only the server can load, or a client-only install: rows without limits
    run_.group = data.get("planning_group") or health.get("default_group")
    return run_, trajectory_file(run_, data)


def trajectory_file(run_: Any, data: dict[str, Any]) -> Any:
    """The file ``-o`` writes: the reply plus the robot, the group's limits, the start state, the world."""
    from ..tools.robot_spec import spec_to_json
    from ..tools.trajectory_file import TrajectoryFile, limits_for

    info = run_.info
    traj = TrajectoryFile(reply=dict(run_.reply), robot=spec_to_json(run_.spec) if run_.spec else None,
                          world_update=data.get("world_update"))
    group = info.group(run_.group or data.get("planning_group")) if info is not None else None
    traj.group = group.name if group is not None else (run_.group or data.get("planning_group"))
    if info is None:
        return traj
    traj.limits = limits_for(traj.joint_names, info.joint_names, info.position_limits, info.velocity_limits,
                             info.acceleration_limits)
    start = list(info.home)
    state = data.get("joint_state")
    if state is not None and len(state) == len(info.joint_names):
        start = list(state)
    elif state is not None and group is not None and len(state) == len(group.joint_names):
        for name, value in zip(group.joint_names, state, strict=True):
            start[info.joint_names.index(name)] = value
    traj.start_state = {"joint_names": list(info.joint_names), "positions": start}
    return traj


def _summary(reply: dict[str, Any], where: str, group: str | None) -> str:
    rows = reply.get("trajectory") or []
    names = reply.get("joint_names") or []
    lines = [f"status     {reply.get('status', '?')}  ({'ok' if reply.get('success') else 'failed'}, {where})"]
    if rows:
        duration = float(rows[-1][0])
        dt = duration / (len(rows) - 1) if len(rows) > 1 else 0.0
        lines.append(f"duration   {duration:.3f} s  ({len(rows)} rows, every {dt:.3f} s)")
        shown = " ".join(names) if len(names) <= 8 else f"{' '.join(names[:3])} ... {names[-1]}"
        lines.append(f"joints     {group + ': ' if group else ''}{shown}")
    if reply.get("planner_id") or isinstance(reply.get("planning_time_s"), int | float):
        took = reply.get("planning_time_s")
        lines.append(f"planner    {reply.get('planner_id', '?')}"
                     + (f", {float(took):.3f} s" if isinstance(took, int | float) else ""))
    timings = reply.get("timings")
    if isinstance(timings, dict) and timings:
        parts = ", ".join(f"{k} {float(v):.3f}" for k, v in timings.items() if isinstance(v, int | float))
        lines.append(f"timings    {parts} (s)")
    return "\n".join(lines)

"""``plansidecar view TRAJ.json [-o view.html]``: an offline HTML page that plays the motion."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import CliError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "view", help="write an offline HTML page that plays a trajectory in 3D",
        description="Compute the robot's stick figure for each trajectory row (forward kinematics) and the "
                    "scene's wireframes, and write one self-contained HTML file (no network needed) that "
                    "plays the motion: drag to orbit, wheel to zoom, space to pause.")
    p.add_argument("trajectory", type=Path, help="trajectory JSON written by `plansidecar plan -o` (or CSV with --robot)")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="HTML file to write (default: the trajectory's name with .html)")
    p.add_argument("--robot", default=None,
                   help="built-in robot to draw when the file names none (CSV files) or to override it")
    p.add_argument("--group", default=None, help="planning group whose tip path is drawn (default: the file's)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..tools.extras import ExtraMissing, require_planning

    try:
        require_planning("the viewer's forward kinematics", ("numpy", "pinocchio"))
    except ExtraMissing as exc:
        raise CliError(str(exc)) from None
    from ..planning.api import RobotSpec
    from ..tools.progress import Progress
    from ..tools.robot_spec import RobotLoadError, load_kinematics, spec_from_json, spec_label
    from ..tools.trajectory_file import TrajectoryFileError, load
    from ..tools.view_data import ViewDataError, build_view_data
    from ..tools.view_html import render_html

    output: Path = args.output or args.trajectory.with_suffix(".html")
    if output.suffix.lower() not in (".html", ".htm"):
        raise CliError(f"{output}: the view is an HTML page; name the output *.html")
    try:
        traj = load(args.trajectory)
    except TrajectoryFileError as exc:
        raise CliError(str(exc)) from None
    if not traj.rows:
        raise CliError(f"{args.trajectory}: no trajectory rows to show (status {traj.reply.get('status')!r})")
    if args.group:
        traj.group = args.group
    try:
        spec = RobotSpec(name=args.robot) if args.robot else spec_from_json(traj.robot)
        with Progress(f"loading robot {spec_label(spec)}"):
            kinematics = load_kinematics(spec)
        view = build_view_data(traj, kinematics)
    except (RobotLoadError, ViewDataError) as exc:
        raise CliError(str(exc)) from None
    try:
        output.write_text(render_html(view))
    except OSError as exc:
        raise CliError(f"{output}: cannot write ({exc.strerror or exc})") from None
    print(f"wrote {output} ({len(view.times_s)} frames of {len(traj.rows)} rows); open it in a browser",
          file=sys.stderr)
    return 0

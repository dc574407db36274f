"""``plansidecar plot TRAJ.json -o plot.png``: joint positions, velocities, accelerations and limits."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import CliError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plot", help="plot a trajectory file (PNG)",
        description="Draw each joint's position, velocity and acceleration over time, with its limits "
                    "dashed, from a trajectory file written by `plansidecar plan -o` (JSON or CSV). "
                    "Needs the viz extra (matplotlib).")
    p.add_argument("trajectory", type=Path, help="trajectory file (.json or .csv)")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="PNG to write (default: the trajectory's name with .png)")
    p.add_argument("--title", default=None, help="figure title (default: robot, group, rows, duration)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..tools.plot import PlotUnavailable, plot_trajectory
    from ..tools.trajectory_file import TrajectoryFileError, load

    output: Path = args.output or args.trajectory.with_suffix(".png")
    if output.suffix.lower() != ".png":
        raise CliError(f"{output}: the plot is a PNG; name the output *.png")
    try:
        traj = load(args.trajectory)
    except TrajectoryFileError as exc:
        raise CliError(str(exc)) from None
    if not traj.rows:
        raise CliError(f"{args.trajectory}: no trajectory rows to plot (status {traj.reply.get('status')!r})")
    try:
        plot_trajectory(traj, output, title=args.title)
    except PlotUnavailable as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"{output}: cannot write ({exc.strerror or exc})") from None
    print(f"wrote {output} ({len(traj.rows)} rows, {len(traj.joint_names)} joints)", file=sys.stderr)
    return 0

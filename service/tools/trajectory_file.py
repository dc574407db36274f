"""Trajectory files: what ``plansidecar plan -o`` writes and ``plot`` / ``view`` read.

JSON (``*.json``) is the plan reply exactly as the server sent it, plus what the tools need
to draw it without asking anyone::

    {"format": "plansidecar-trajectory/1",
     # --- the plan reply, unchanged (any further reply keys are kept too) ---
     "success": true, "status": "success",
     "trajectory": [[t, q0, ..., qN], ...],      # seconds, radians (metres for prismatic)
     "joint_names": ["panda_joint1", ...],       # the column order of q0..qN
     "timings": {...},                           # as the server reported them
     # --- added by the CLI ---
     "robot": {"name": "panda", "urdf": null, "srdf": null, "package_dirs": [],
               "config": null, "default_group": null},   # a RobotSpec: which model to load
     "group": "panda_arm",
     "limits": {"position": [[low, high], ...],  # per joint_names; radians (or metres)
                "velocity": [v, ...],            # rad/s, null when unknown
                "acceleration": [a, ...]},       # rad/s^2, null when unknown
     "start_state": {"joint_names": [...every actuated joint...], "positions": [...]},
     "world_update": {...} | null}               # the world the plan was made in, as sent

Only ``trajectory`` and ``joint_names`` are required to read a file back; the rest is used
when present. CSV (``*.csv``) holds the rows alone under a header ``t,<joint names>``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

FORMAT = "plansidecar-trajectory/1"


class TrajectoryFileError(ValueError):
    """A trajectory file that cannot be read or written; the message names the file."""


@dataclass(slots=True)
class JointLimits:
    """Per trajectory column (``joint_names`` order)."""

    position: list[tuple[float, float]] | None = None  # radians or metres
    velocity: list[float] | None = None  # rad/s or m/s
    acceleration: list[float] | None = None  # rad/s^2 or m/s^2

    def to_json(self) -> dict[str, Any]:
        return {
            "position": [list(p) for p in self.position] if self.position is not None else None,
            "velocity": self.velocity,
            "acceleration": self.acceleration,
        }


@dataclass(slots=True)
class TrajectoryFile:
    reply: dict[str, Any]
    """The plan reply: success, status, trajectory rows, joint_names, timings, ..."""
    robot: dict[str, Any] | None = None
    group: str | None = None
    limits: JointLimits = field(default_factory=JointLimits)
    start_state: dict[str, list[Any]] | None = None
    """``{"joint_names": [...], "positions": [...]}``: every actuated joint before the motion."""
    world_update: dict[str, Any] | None = None

    @property
    def rows(self) -> list[list[float]]:
        return self.reply.get("trajectory") or []

    @property
    def joint_names(self) -> list[str]:
        return list(self.reply.get("joint_names") or [])

    @property
    def duration_s(self) -> float:
        rows = self.rows
        return float(rows[-1][0]) if rows else 0.0

    def to_json(self) -> dict[str, Any]:
        body: dict[str, Any] = {"format": FORMAT}
        body.update({k: v for k, v in self.reply.items() if k != "request_id"})
        body["robot"] = self.robot
        body["group"] = self.group
        body["limits"] = self.limits.to_json()
        body["start_state"] = self.start_state
        body["world_update"] = self.world_update
        return body


_ADDED_KEYS = ("format", "robot", "group", "limits", "start_state", "world_update")


def save(path: str | Path, traj: TrajectoryFile) -> Path:
    """Write JSON or CSV by the file's suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".json":
            path.write_text(json.dumps(traj.to_json(), indent=1, allow_nan=False) + "\n")
        elif suffix == ".csv":
            with path.open("w", newline="") as out:
                writer = csv.writer(out)
                writer.writerow(["t", *traj.joint_names])
                writer.writerows([repr(float(v)) for v in row] for row in traj.rows)
        else:
            raise TrajectoryFileError(f"{path}: unknown format {suffix or '(no suffix)'!r}; use .json or .csv")
    except OSError as exc:
        raise TrajectoryFileError(f"{path}: cannot write ({exc.strerror or exc})") from exc
    return path


def load(path: str | Path) -> TrajectoryFile:
    """Read a JSON or CSV trajectory file and check its rows; raise TrajectoryFileError."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise TrajectoryFileError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise TrajectoryFileError(f"{path}: not a text file") from exc
    traj = _from_csv(text, path) if path.suffix.lower() == ".csv" else _from_json(text, path)
    check_rows(traj.rows, traj.joint_names, str(path))
    return traj


def _from_json(text: str, path: Path) -> TrajectoryFile:
    try:
        body = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TrajectoryFileError(f"{path}: not JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(body, dict) or "trajectory" not in body or "joint_names" not in body:
        raise TrajectoryFileError(f"{path}: not a trajectory file (needs 'trajectory' and 'joint_names')")
    reply = {k: v for k, v in body.items() if k not in _ADDED_KEYS}
    limits = body.get("limits") or {}
    if not isinstance(limits, dict):
        raise TrajectoryFileError(f"{path}: 'limits' must be a map")
    position = limits.get("position")
    return TrajectoryFile(
        reply=reply,
        robot=body.get("robot"),
        group=body.get("group"),
        limits=JointLimits(
            position=[(float(lo), float(hi)) for lo, hi in position] if position else None,
            velocity=limits.get("velocity"),
            acceleration=limits.get("acceleration"),
        ),
        start_state=body.get("start_state"),
        world_update=body.get("world_update"),
    )


def _from_csv(text: str, path: Path) -> TrajectoryFile:
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if not header or header[0].strip() != "t":
        raise TrajectoryFileError(f"{path}: CSV must start with a header 't,<joint names>'")
    rows = []
    for line, record in enumerate(reader, start=2):
        try:
            rows.append([float(v) for v in record])
        except ValueError as exc:
            raise TrajectoryFileError(f"{path}: line {line} holds a value that is not a number") from exc
    names = [h.strip() for h in header[1:]]
    return TrajectoryFile(reply={"success": bool(rows), "status": "success" if rows else "", "trajectory": rows,
                                 "joint_names": names})


def check_rows(rows: Any, joint_names: Sequence[str], where: str) -> None:
    """Rows are ``[t, q...]`` of equal width, finite, t starting at 0 and strictly increasing."""
    if not isinstance(rows, list):
        raise TrajectoryFileError(f"{where}: 'trajectory' must be a list of rows")
    width = 1 + len(joint_names)
    previous_t = -math.inf
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != width:
            raise TrajectoryFileError(f"{where}: row {i} must hold t and {len(joint_names)} joint values")
        if not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in row):
            raise TrajectoryFileError(f"{where}: row {i} holds a value that is not a finite number")
        if row[0] <= previous_t:
            raise TrajectoryFileError(f"{where}: row {i}: time {row[0]} s does not increase")
        previous_t = row[0]


def limits_for(joint_names: Sequence[str], model_joint_names: Sequence[str],
               position: Sequence[Sequence[float]] = (), velocity: Sequence[float] = (),
               acceleration: Sequence[float] = ()) -> JointLimits:
    """Pick per-column limits out of per-model-joint ones (RobotInfo order); missing ones stay None."""
    index: Mapping[str, int] = {n: i for i, n in enumerate(model_joint_names)}
    if any(n not in index for n in joint_names):
        return JointLimits()

    def pick(values: Sequence[Any]) -> list[Any] | None:
        if len(values) != len(model_joint_names):
            return None
        return [values[index[n]] for n in joint_names]

    pos = pick(position)
    return JointLimits(
        position=[(float(lo), float(hi)) for lo, hi in pos] if pos is not None else None,
        velocity=[float(v) for v in vel] if (vel := pick(velocity)) is not None else None,
        acceleration=[float(a) for a in acc] if (acc := pick(acceleration)) is not None else None,
    )

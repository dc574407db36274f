"""What the offline viewer draws, computed in Python: a stick figure per trajectory row and the scene.

The robot is drawn as segments between each link frame and its parent link frame (Pinocchio
forward kinematics on the full model state), the scene as wireframes of its primitives and
meshes, attached objects as wireframes that ride on their link. Everything is in the robot's
base frame, in metres, rounded to 0.1 mm to keep the HTML small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from plansidecar.protocol import ProtocolError, parse_world_update
from plansidecar.protocol.world import Mesh, Pose, Primitive

from .trajectory_file import TrajectoryFile

MAX_FRAMES = 400
"""Rows shown at most; longer trajectories are subsampled evenly (the first and last kept)."""

MAX_MESH_EDGES = 4000
"""Per mesh; a denser mesh is drawn with every n-th triangle."""

CIRCLE_SEGMENTS = 20


class ViewDataError(ValueError):
    """The trajectory does not fit the robot model, or its world cannot be drawn."""


@dataclass(slots=True)
class ViewData:
    times_s: list[float]
    points: list[list[list[float]]]
    """Per frame: every link frame's origin, metres."""
    edges: list[tuple[int, int]]
    """Index pairs into a frame's points: link to parent link."""
    attached_segments: list[list[list[float]]]
    """Per attached object: its wireframe in its link's frame, ``[x1, y1, z1, x2, y2, z2]`` each."""
    attached_poses: list[list[list[float]]]
    """Per frame, per attached object: its link's placement, rotation row-major (9) then translation (3)."""
    tip_path: list[list[float]]
    """The group's tip link position per frame."""
    scene_segments: list[list[float]]
    """Static world wireframe: ``[x1, y1, z1, x2, y2, z2]`` per segment."""
    title: str

    def to_json(self) -> dict[str, Any]:
        return {"t": self.times_s, "points": self.points, "edges": self.edges,
                "attached": self.attached_segments, "attachedPoses": self.attached_poses, "tip": self.tip_path,
                "scene": self.scene_segments, "title": self.title}


def _se3(pose: Pose) -> Any:
    import pinocchio as pin

    x, y, z, w = pose.orientation
    return pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.array(pose.position, dtype=float))


def _circle(radius: float, z: float, plane: str = "xy", arc: float = 2 * math.pi) -> list[np.ndarray]:
    pts = []
    for k in range(CIRCLE_SEGMENTS + 1):
        a = arc * k / CIRCLE_SEGMENTS
        c, s = radius * math.cos(a), radius * math.sin(a)
        pts.append(np.array({"xy": (c, s, z), "xz": (c, 0.0, z + s), "yz": (0.0, c, z + s)}[plane]))
    return pts


def _polyline(points: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    return list(zip(points[:-1], points[1:], strict=True))


def primitive_segments(prim: Primitive) -> list[tuple[np.ndarray, np.ndarray]]:
    """Wireframe of one primitive in its own frame (MoveIt dimension conventions)."""
    d = prim.dimensions
    if prim.type == "box":
        hx, hy, hz = (v / 2 for v in d)
        corners = [np.array((sx * hx, sy * hy, sz * hz)) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        return [(corners[i], corners[j]) for i in range(8) for j in range(i + 1, 8)
                if bin(i ^ j).count("1") == 1]
    if prim.type == "sphere":
        r = d[0]
        return _polyline(_circle(r, 0.0)) + _polyline(_circle(r, 0.0, "xz")) + _polyline(_circle(r, 0.0, "yz"))
    height, r = d[0], d[1]
    h = height / 2
    if prim.type == "cone":
        apex = np.array((0.0, 0.0, h))
        base = _circle(r, -h)
        return _polyline(base) + [(base[k * CIRCLE_SEGMENTS // 4], apex) for k in range(4)]
    segments = _polyline(_circle(r, -h)) + _polyline(_circle(r, h))
    segments += [(p, p + np.array((0.0, 0.0, height))) for p in _circle(r, -h)[: CIRCLE_SEGMENTS: CIRCLE_SEGMENTS // 4]]
    if prim.type == "capsule":
        for plane in ("xz", "yz"):
            top = [p for p in _circle(r, h, plane, math.pi)]
            bottom = [p * np.array((1.0, 1.0, -1.0)) for p in _circle(r, h, plane, math.pi)]
            segments += _polyline(top) + _polyline(bottom)
    return segments


def mesh_segments(mesh: Mesh) -> list[tuple[np.ndarray, np.ndarray]]:
    vertices = [np.array(v, dtype=float) for v in mesh.vertices]
    step = max(1, (3 * len(mesh.triangles)) // MAX_MESH_EDGES)
    edges: set[tuple[int, int]] = set()
    for tri in mesh.triangles[::step]:
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            edges.add((min(a, b), max(a, b)))
    return [(vertices[a], vertices[b]) for a, b in sorted(edges)]


def object_segments(obj: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    """A collision object's wireframe in its frame (object pose applied)."""
    placement = _se3(obj.pose)
    out = []
    for shape, segments in [(p, primitive_segments(p)) for p in obj.primitives] + \
                           [(m, mesh_segments(m)) for m in obj.meshes]:
        m = placement * _se3(shape.pose)
        out += [(m.act(a), m.act(b)) for a, b in segments]
    return out


def _round(values: Any) -> list[float]:
    return [round(float(v), 4) for v in values]


def build_view_data(traj: TrajectoryFile, kinematics: Any) -> ViewData:
    """Forward kinematics per (subsampled) row; ``kinematics`` is the planning core's model bundle."""
    import pinocchio as pin

    model = kinematics.model
    data = model.createData()
    info = kinematics.info
    model_names = list(info.joint_names)
    index = {n: i for i, n in enumerate(model_names)}
    columns = traj.joint_names
    unknown = [n for n in columns if n not in index]
    if unknown:
        raise ViewDataError(f"joints {', '.join(unknown)} are not joints of robot {info.name!r}")

    q0 = np.array(kinematics.home, dtype=float)
    start = traj.start_state or {}
    for name, value in zip(start.get("joint_names") or [], start.get("positions") or [], strict=False):
        if name in index:
            q0[index[name]] = float(value)

    rows = traj.rows
    picks = sorted(set(np.linspace(0, len(rows) - 1, min(len(rows), MAX_FRAMES)).round().astype(int).tolist()))
    col_index = np.array([index[n] for n in columns], dtype=np.int64)

    bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    body_pos = {f: k for k, f in enumerate(bodies)}
    robot_edges = []
    for k, f in enumerate(bodies):
        parent = _parent_frame(model.frames[f])
        while parent not in body_pos and parent > 0:
            parent = _parent_frame(model.frames[parent])
        if parent in body_pos:
            robot_edges.append((body_pos[parent], k))

    group = info.group(traj.group) if traj.group else None
    tip_name = group.tip_link if group else (info.groups[0].tip_link if info.groups else None)
    tip_frame = model.getFrameId(tip_name) if tip_name and model.existFrame(tip_name) else bodies[-1]

    world = _world(traj)
    frame_of = {n: i for i, n in reversed(list(enumerate(f.name for f in model.frames)))}
    _require_frames(world, frame_of, info.base_link)

    pin.framesForwardKinematics(model, data, q0)
    scene: list[list[float]] = []
    for obj in (world.collision_objects if world else ()):
        if obj.operation not in ("add", "append"):
            continue
        placement = _frame_placement(data, frame_of, obj.frame_id, info.base_link)
        scene += [_round([*placement.act(a), *placement.act(b)]) for a, b in object_segments(obj)]

    attached = []  # (frame id, local wireframe segments)
    for att in (world.attached_objects if world else ()):
        link_frame = frame_of.get(att.link_name)
        if link_frame is None:
            raise ViewDataError(f"attached object {att.object.id!r}: {att.link_name!r} is not a link of the robot")
        attached.append((link_frame, object_segments(att.object)))

    times, points, poses, tip = [], [], [], []
    q = q0.copy()
    for r in picks:
        row = rows[r]
        q[col_index] = row[1:]
        pin.framesForwardKinematics(model, data, q)
        times.append(round(float(row[0]), 4))
        points.append([_round(data.oMf[f].translation) for f in bodies])
        poses.append([_round([*data.oMf[f].rotation.reshape(-1), *data.oMf[f].translation]) for f, _ in attached])
        tip.append(_round(data.oMf[tip_frame].translation))

    title = f"{info.name}{' / ' + traj.group if traj.group else ''}: {traj.reply.get('status', '')}, " \
            f"{traj.duration_s:.2f} s"
    attached_segments = [[_round([*a, *b]) for a, b in segments] for _, segments in attached]
    return ViewData(times, points, robot_edges, attached_segments, poses, tip, scene, title)


def _parent_frame(frame: Any) -> int:
    return int(frame.parentFrame)  # pin >= 3 (previousFrame before)


def _world(traj: TrajectoryFile) -> Any:
    if not traj.world_update:
        return None
    try:
        return parse_world_update(traj.world_update)
    except ProtocolError as exc:
        raise ViewDataError(f"world_update: {exc.detail}") from None


def _require_frames(world: Any, frame_of: dict[str, int], base: str) -> None:
    for obj in (world.collision_objects if world else ()):
        if obj.frame_id not in (None, base) and obj.frame_id not in frame_of:
            raise ViewDataError(f"collision object {obj.id!r}: frame {obj.frame_id!r} is not a link of the robot")


def _frame_placement(data: Any, frame_of: dict[str, int], frame_id: str | None, base: str) -> Any:
    import pinocchio as pin

    if frame_id in (None, base) or frame_id not in frame_of:
        return pin.SE3.Identity()
    return data.oMf[frame_of[frame_id]]

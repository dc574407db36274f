"""Named planning scenes held by the server process, as validated data (no geometry).

The world persists between calls and every worker process must plan against the same one,
so the authoritative copy lives here, in the process that owns the socket. Each change makes
an immutable :class:`SceneSnapshot` with a fresh version; workers build collision geometry
once per (scene, version) and reuse it while the scene is unchanged.
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from collections.abc import Collection
from dataclasses import dataclass, replace

from plansidecar.protocol import (
    AttachedObject,
    CollisionObject,
    Octomap,
    PlanStatus,
    ProtocolError,
    WorldUpdate,
)
from plansidecar.protocol.limits import (
    MAX_COLLISION_OBJECTS,
    MAX_MESH_TRIANGLES,
    MAX_REMEMBERED_EVICTIONS,
    MAX_SCENES,
    MAX_SHAPES_PER_SCENE,
    MAX_STORED_TRIANGLES,
)
from plansidecar.protocol.pickling import by_constructor

_versions = itertools.count(1)


@by_constructor
@dataclass(frozen=True, slots=True)
class SceneSnapshot:
    """One immutable state of a named world. Objects are all ``add``-resolved."""

    name: str
    version: int
    objects: tuple[CollisionObject, ...] = ()
    attached: tuple[AttachedObject, ...] = ()
    allowed_collisions: tuple[tuple[str, str], ...] = ()
    octomap: Octomap | None = None

    @property
    def object_ids(self) -> tuple[str, ...]:
        return tuple(o.id for o in self.objects)

    @property
    def triangles(self) -> int:
        bodies = (*self.objects, *(a.object for a in self.attached))
        return sum(len(m.triangles) for o in bodies for m in o.meshes)


def _invalid(detail: str) -> ProtocolError:
    return ProtocolError(PlanStatus.INVALID_REQUEST, detail)


def apply_update(scene: SceneSnapshot, update: WorldUpdate, frames: Collection[str]) -> SceneSnapshot:
    """The scene after ``update``; raises ProtocolError (and changes nothing) on a bad update.

    ``frames`` are the robot's link names: an object's frame and an attachment's link must
    be one of them.
    """
    objects: dict[str, CollisionObject] = {} if not update.is_diff else {o.id: o for o in scene.objects}
    attached: dict[str, AttachedObject] = {} if not update.is_diff else {a.object.id: a for a in scene.attached}

    for obj in update.collision_objects:
        _check_frame(obj, frames)
        if obj.operation == "add":
            # replace() costs ~4 us per object and nearly every added object needs none
            objects[obj.id] = obj if not obj.shape_poses and not obj.pose_given else replace(
                obj, shape_poses=(), pose_given=False)
        elif obj.operation == "remove":
            if obj.id:
                objects.pop(obj.id, None)
            else:
                objects.clear()
        elif obj.operation == "append":
            old = objects.get(obj.id)
            objects[obj.id] = obj if old is None else replace(
                old, primitives=old.primitives + obj.primitives, meshes=old.meshes + obj.meshes)
            objects[obj.id] = replace(objects[obj.id], operation="add", shape_poses=(), pose_given=False)
        elif obj.operation == "move":
            objects[obj.id] = _moved(objects.get(obj.id), obj)

    for att in update.attached_objects:
        if att.link_name not in frames:
            raise _invalid(f"attached object {att.object.id!r}: link_name {att.link_name!r} is not a robot link")
        unknown = [t for t in att.touch_links if t not in frames]
        if unknown:
            raise _invalid(f"attached object {att.object.id!r}: touch_links {unknown} are not robot links")
        if att.object.operation == "remove":
            attached.pop(att.object.id, None)
            continue
        # Attaching takes the object out of the world, as MoveIt does.
        objects.pop(att.object.id, None)
        attached[att.object.id] = att

    if len(objects) + len(attached) > MAX_COLLISION_OBJECTS:
        raise _invalid(f"scene {scene.name!r} would hold more than {MAX_COLLISION_OBJECTS} objects")
    bodies = (*objects.values(), *(a.object for a in attached.values()))
    shapes = sum(len(o.primitives) + len(o.meshes) for o in bodies)
    if shapes > MAX_SHAPES_PER_SCENE:
        raise _invalid(f"scene {scene.name!r} would hold {shapes} shapes, more than {MAX_SHAPES_PER_SCENE}")
    triangles = sum(len(m.triangles) for o in bodies for m in o.meshes)
    if triangles > MAX_MESH_TRIANGLES:
        raise _invalid(f"scene {scene.name!r} would hold more than {MAX_MESH_TRIANGLES} mesh triangles")

    allowed = scene.allowed_collisions if update.allowed_collisions is None and update.is_diff else (
        update.allowed_collisions or ())
    octomap = update.octomap if update.octomap is not None else (scene.octomap if update.is_diff else None)
    if octomap is not None and not octomap.points:
        octomap = None
    return SceneSnapshot(scene.name, next(_versions), tuple(objects.values()), tuple(attached.values()),
                         tuple(allowed), octomap)


def _check_frame(obj: CollisionObject, frames: Collection[str]) -> None:
    if obj.frame_id is not None and obj.frame_id not in frames:
        raise _invalid(f"collision object {obj.id!r}: frame_id {obj.frame_id!r} is not the base or a robot link")


def _moved(old: CollisionObject | None, move: CollisionObject) -> CollisionObject:
    if old is None:
        raise _invalid(f"collision object {move.id!r}: move of an object the scene does not hold")
    moved = old
    if move.pose_given:
        moved = replace(moved, pose=move.pose)
    if move.shape_poses:
        shapes = len(old.primitives) + len(old.meshes)
        if len(move.shape_poses) != shapes:
            raise _invalid(f"collision object {move.id!r}: move sends {len(move.shape_poses)} poses for {shapes} shapes")
        prims = tuple(replace(p, pose=q) for p, q in zip(old.primitives, move.shape_poses, strict=False))
        meshes = tuple(replace(m, pose=q) for m, q in zip(old.meshes, move.shape_poses[len(prims):], strict=False))
        moved = replace(moved, primitives=prims, meshes=meshes)
    if move.frame_id is not None:
        moved = replace(moved, frame_id=move.frame_id)
    return moved


def _same_world(a: SceneSnapshot, b: SceneSnapshot) -> bool:
    return (a.objects, a.attached, a.allowed_collisions, a.octomap) == \
        (b.objects, b.attached, b.allowed_collisions, b.octomap)


class SceneStore:
    """Named scenes, the least recently used evicted past ``max_scenes`` or ``max_triangles``.

    An evicted scene is not silently recreated empty: its owner would plan through obstacles it
    believes are there. Until it sends the whole world again (``is_diff: false``), a plan that
    names it is refused with a status saying so.
    """

    def __init__(self, frames: Collection[str], max_scenes: int = MAX_SCENES,
                 max_triangles: int = MAX_STORED_TRIANGLES) -> None:
        self._frames = frozenset(frames)
        self._max = max_scenes
        self._max_triangles = max_triangles
        self._scenes: OrderedDict[str, SceneSnapshot] = OrderedDict()
        self._evicted: OrderedDict[str, None] = OrderedDict()

    def get(self, name: str) -> SceneSnapshot:
        """The scene ``name`` (an empty one if it never existed); ProtocolError if evicted."""
        if name in self._evicted:
            raise _invalid(f"scene {name!r} was evicted (least recently used of more than {self._max} "
                           "scenes, or past the stored-geometry budget); resend its world with is_diff: false")
        scene = self._scenes.get(name)
        if scene is None:
            scene = SceneSnapshot(name, 0)
            self._store(scene)
        else:
            self._scenes.move_to_end(name)
        return scene

    def update(self, name: str, update: WorldUpdate) -> SceneSnapshot:
        """Apply ``update`` to scene ``name`` all or nothing; return the new snapshot."""
        if not update.is_diff:
            current = self._scenes.get(name) or SceneSnapshot(name, 0)
        else:
            current = self.get(name)
        scene = apply_update(current, update, self._frames)
        self._evicted.pop(name, None)
        if _same_world(scene, current):
            # Agents often resend the whole world with every plan; keeping the version lets
            # every worker reuse the collision geometry it already built for it.
            scene = current
        self._store(scene)
        return scene

    def _store(self, scene: SceneSnapshot) -> None:
        self._scenes[scene.name] = scene
        self._scenes.move_to_end(scene.name)
        triangles = sum(s.triangles for s in self._scenes.values())
        while len(self._scenes) > 1 and (len(self._scenes) > self._max or triangles > self._max_triangles):
            evicted_name, evicted = self._scenes.popitem(last=False)
            triangles -= evicted.triangles
            self._evicted[evicted_name] = None
            while len(self._evicted) > MAX_REMEMBERED_EVICTIONS:
                self._evicted.popitem(last=False)

    def __len__(self) -> int:
        return len(self._scenes)

"""Value classes that cross the server -> worker pipe pickle through their constructors."""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field

import pytest

from plansidecar.protocol import parse_plan
from plansidecar.protocol.pickling import by_constructor
from plansidecar.service.planning.api import PlanJob
from plansidecar.service.scenes import SceneSnapshot, apply_update

WORLD = {"is_diff": False, "collision_objects": [
    {"id": "table", "pose": {"position": [0.5, 0, 0.2], "orientation": [0, 0, 0.3826834, 0.9238795]},
     "primitives": [{"type": "box", "dimensions": [1.0, 0.8, 0.05]}],
     "primitive_poses": [{"position": [0, 0, 0], "orientation": [0, 0, 0, 1]}]},
    {"id": "bowl", "meshes": [{"vertices": [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], "triangles": [[0, 1, 2]]}]},
]}


def test_a_plan_job_with_its_world_survives_a_round_trip() -> None:
    request = parse_plan({"joint_state": [0.0] * 7, "target_joints": {"a": 1.0}, "world_update": WORLD})
    scene = apply_update(SceneSnapshot("default", 3), request.world_update, ("base",))
    job = PlanJob(request, scene, (0.1, 0.2), 7, 1.0)
    back = pickle.loads(pickle.dumps(job))
    assert back == job
    assert back.scene.objects[1].meshes[0].triangles == ((0, 1, 2),)
    assert type(back.scene.objects[0].primitives[0].pose) is type(scene.objects[0].primitives[0].pose)


@by_constructor
@dataclass(frozen=True, slots=True)
class One:
    x: int


def test_one_field_classes_and_keyword_only_fields() -> None:
    assert pickle.loads(pickle.dumps(One(3))) == One(3)
    with pytest.raises(TypeError, match="positional"):
        @by_constructor
        @dataclass(frozen=True, slots=True)
        class Later:
            x: int
            y: int = field(default=0, kw_only=True)

"""World updates: MoveIt PlanningScene diffs parsed all-or-nothing and applied to named scenes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plansidecar.protocol import PlanStatus, ProtocolError, parse_world_update
from plansidecar.service.scenes import SceneStore

FRAMES = ("base", "link1", "hand")
DATA = Path(__file__).resolve().parents[1] / "data" / "mbm"


def box(obj_id: str, x: float = 0.5, **extra: object) -> dict:
    return {"id": obj_id, "primitives": [{"type": "box", "dimensions": [0.1, 0.2, 0.3]}],
            "primitive_poses": [{"position": [x, 0, 0], "orientation": [0, 0, 0, 1]}], **extra}


def test_every_mbm_world_is_accepted_verbatim() -> None:
    files = sorted(DATA.glob("*.json"))
    assert files, "tests/data/mbm holds the MBM problem samples"
    for path in files:
        for problem in json.loads(path.read_text())["problems"]:
            update = parse_world_update(problem["world"])
            assert update.collision_objects


def test_pose_dict_form_and_ros_order_agree() -> None:
    listed = parse_world_update({"collision_objects": [box("a")]})
    as_dicts = parse_world_update({"collision_objects": [{
        "id": "a", "primitives": [{"type": "box", "dimensions": [0.1, 0.2, 0.3]}],
        "primitive_poses": [{"position": {"x": 0.5, "y": 0, "z": 0},
                             "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}]}]})
    assert listed == as_dicts


@pytest.mark.parametrize(
    ("obj", "words"),
    [
        ({"id": "a", "primitives": [{"type": "torus", "dimensions": [1]}]}, "torus"),
        ({"id": "a", "primitives": [{"type": "box", "dimensions": [1, 1]}]}, "expected 3"),
        ({"id": "a", "primitives": [{"type": "sphere", "dimensions": [-0.1]}]}, "positive"),
        ({"id": "a", "primitives": [{"type": "box", "dimensions": [1e9, 1, 1]}]}, "exceeds"),
        ({"id": "a", "primitives": [{"type": "sphere", "dimensions": [float("nan")]}]}, "finite"),
        ({"id": "a", "meshes": [{"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 3]]}]},
         "out of range"),
        ({"id": "a", "primitives": [{"type": "sphere", "dimensions": [0.1]}], "primitive_poses": []}, None),
        ({"id": "a"}, "at least one"),
        ({"id": "a", "operation": "explode", "primitives": [{"type": "sphere", "dimensions": [0.1]}]}, "explode"),
    ],
)
def test_bad_objects_are_refused_naming_the_object(obj: dict, words: str | None) -> None:
    if words is None:  # an empty pose list means "identity poses", not an error
        parse_world_update({"collision_objects": [obj]})
        return
    with pytest.raises(ProtocolError) as err:
        parse_world_update({"collision_objects": [obj]})
    assert err.value.code == PlanStatus.INVALID_REQUEST
    assert "'a'" in err.value.detail and words in err.value.detail


def test_diff_add_move_remove_and_append() -> None:
    store = SceneStore(FRAMES)
    store.update("default", parse_world_update({"collision_objects": [box("a"), box("b")]}))
    moved = store.update("default", parse_world_update({"collision_objects": [
        {"id": "a", "operation": "move", "primitive_poses": [{"position": [0.9, 0, 0]}]}]}))
    assert moved.objects[0].primitives[0].pose.position == (0.9, 0.0, 0.0)
    appended = store.update("default", parse_world_update({"collision_objects": [
        {"id": "b", "operation": "append", "primitives": [{"type": "sphere", "dimensions": [0.1]}]}]}))
    assert [len(o.primitives) for o in appended.objects] == [1, 2]
    removed = store.update("default", parse_world_update({"collision_objects": [{"id": "a", "operation": "remove"}]}))
    assert removed.object_ids == ("b",)


def test_is_diff_false_replaces_the_world_and_an_empty_list_clears_it() -> None:
    store = SceneStore(FRAMES)
    store.update("default", parse_world_update({"collision_objects": [box("a"), box("b")]}))
    replaced = store.update("default", parse_world_update({"is_diff": False, "collision_objects": [box("c")]}))
    assert replaced.object_ids == ("c",)
    cleared = store.update("default", parse_world_update({"is_diff": False, "collision_objects": []}))
    assert cleared.object_ids == ()


def test_a_bad_update_leaves_the_scene_exactly_as_it_was() -> None:
    store = SceneStore(FRAMES)
    before = store.update("default", parse_world_update({"collision_objects": [box("a")]}))
    with pytest.raises(ProtocolError, match="frame_id"):
        store.update("default", parse_world_update({"collision_objects": [
            {"id": "a", "operation": "remove"}, box("z", header={"frame_id": "nowhere"})]}))
    with pytest.raises(ProtocolError, match="move"):
        store.update("default", parse_world_update({"collision_objects": [
            {"id": "a", "operation": "remove"}, {"id": "ghost", "operation": "move", "pose": {}}]}))
    assert store.get("default") == before


def test_every_change_gets_a_new_version_and_reads_do_not() -> None:
    store = SceneStore(FRAMES)
    first = store.update("default", parse_world_update({"collision_objects": [box("a")]}))
    assert store.get("default").version == first.version
    second = store.update("default", parse_world_update({"collision_objects": [box("a", x=0.6)]}))
    assert second.version > first.version


def test_resending_the_same_world_keeps_its_version_so_geometry_is_reused() -> None:
    store = SceneStore(FRAMES)
    world = {"is_diff": False, "collision_objects": [box("a"), box("b", x=0.7)]}
    first = store.update("default", parse_world_update(world))
    again = store.update("default", parse_world_update(world))
    assert again.version == first.version
    changed = store.update("default", parse_world_update({**world, "collision_objects": [box("a")]}))
    assert changed.version > first.version


def test_named_scenes_are_independent() -> None:
    store = SceneStore(FRAMES)
    store.update("alice", parse_world_update({"collision_objects": [box("a")]}))
    store.update("bob", parse_world_update({"collision_objects": [box("b")]}))
    assert store.get("alice").object_ids == ("a",)
    assert store.get("bob").object_ids == ("b",)


def test_least_recently_used_scene_is_evicted_past_the_limit() -> None:
    store = SceneStore(FRAMES, max_scenes=2)
    store.update("s1", parse_world_update({"collision_objects": [box("a")]}))
    store.update("s2", parse_world_update({"collision_objects": [box("a")]}))
    store.get("s1")
    store.update("s3", parse_world_update({"collision_objects": [box("a")]}))
    assert len(store) == 2
    assert store.get("s1").object_ids == ("a",)


def test_an_evicted_scene_is_refused_until_its_world_is_sent_again() -> None:
    store = SceneStore(FRAMES, max_scenes=1)
    store.update("s1", parse_world_update({"collision_objects": [box("a")]}))
    store.update("s2", parse_world_update({"collision_objects": [box("b")]}))
    with pytest.raises(ProtocolError, match="evicted.*is_diff: false"):
        store.get("s1")
    with pytest.raises(ProtocolError, match="evicted"):
        store.update("s1", parse_world_update({"collision_objects": [box("c")]}))
    again = store.update("s1", parse_world_update({"is_diff": False, "collision_objects": [box("c")]}))
    assert again.object_ids == ("c",)


def test_stored_geometry_has_a_budget_over_all_scenes() -> None:
    mesh = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2]] * 600}
    store = SceneStore(FRAMES, max_triangles=1000)
    store.update("s1", parse_world_update({"collision_objects": [{"id": "m", "meshes": [mesh]}]}))
    store.update("s2", parse_world_update({"collision_objects": [{"id": "m", "meshes": [mesh]}]}))
    assert len(store) == 1
    assert store.get("s2").triangles == 600
    with pytest.raises(ProtocolError, match="evicted"):
        store.get("s1")


def test_a_scene_holds_a_bounded_number_of_shapes() -> None:
    many = [{"id": f"o{i}", "primitives": [{"type": "sphere", "dimensions": [0.01]}] * 64} for i in range(17)]
    with pytest.raises(ProtocolError, match="shapes"):
        SceneStore(FRAMES).update("default", parse_world_update({"collision_objects": many}))


def test_attaching_takes_the_object_out_of_the_world() -> None:
    store = SceneStore(FRAMES)
    store.update("default", parse_world_update({"collision_objects": [box("cup")]}))
    scene = store.update("default", parse_world_update({"attached_collision_objects": [
        {"link_name": "hand", "object": box("cup"), "touch_links": ["hand"]}]}))
    assert scene.object_ids == ()
    assert [a.object.id for a in scene.attached] == ["cup"]
    with pytest.raises(ProtocolError, match="link_name"):
        store.update("default", parse_world_update({"attached_collision_objects": [
            {"link_name": "nowhere", "object": box("mug")}]}))


def test_mesh_budget_is_enforced_over_the_whole_update() -> None:
    big = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2]] * 150_000}
    with pytest.raises(ProtocolError, match="triangles"):
        parse_world_update({"collision_objects": [{"id": "a", "meshes": [big]}, {"id": "b", "meshes": [big]}]})


def test_plain_poses_parse_to_exactly_what_the_full_parse_gives() -> None:
    # list-of-floats poses take a fast path; the dict form always takes the full one
    import random

    from plansidecar.protocol.world import _plain_pose, parse_pose

    rng = random.Random(4)
    for _ in range(500):
        p = [rng.uniform(-3, 3) for _ in range(3)]
        o = [rng.uniform(-1, 1) for _ in range(4)]
        fast = _plain_pose({"position": p, "orientation": o})
        full = parse_pose({"position": dict(zip("xyz", p, strict=True)), "orientation": dict(zip("xyzw", o, strict=True))}, "pose")
        assert fast == full
    for bad in ({"position": [0.0, 0.0, float("nan")]}, {"orientation": [0.0, 0.0, 0.0, 0.0]},
                {"position": [0.0, 0.0, 1e9]}, {"position": [True, 0, 1]}, {"orientation": [0.0, 0.0, 1.0]},
                {"orientation": [0, 0, 10**400, 1]}):
        assert _plain_pose(bad) is None  # the full parse decides (and names the field)
    ints = {"position": [0, 0, 1], "orientation": [0, 0, 1, 1]}  # JSON often writes 0 for 0.0
    assert _plain_pose(ints) == parse_pose({"position": {"x": 0, "y": 0, "z": 1},
                                            "orientation": {"x": 0, "y": 0, "z": 1, "w": 1}}, "pose")

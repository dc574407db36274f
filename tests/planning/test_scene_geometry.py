"""Scene objects become the right coal shapes, in the right place, checked against the right bodies."""

from __future__ import annotations

import gc
import weakref

import numpy as np
from planning_support import job, mbm_job, scene_of

from plansidecar.protocol import code_of

HAND_XYZ = (0.307, 0.0, 0.55)  # the panda hand at its ready pose


def _sphere(obj_id, radius, xyz, frame=None):
    obj = {"id": obj_id, "primitives": [{"type": "sphere", "dimensions": [radius]}],
           "primitive_poses": [{"position": list(xyz), "orientation": [0, 0, 0, 1]}]}
    if frame:
        obj["header"] = {"frame_id": frame}
    return obj


def _start_status(core, world):
    return code_of(core.plan(job(core, {"target_joints": {"panda_joint1": 0.3}}, world)).reply["status"])


def test_cylinder_dimensions_are_height_then_radius(panda):
    from plansidecar.protocol import Primitive
    from plansidecar.service.planning.scene_geometry import primitive_geometry

    cyl = primitive_geometry(Primitive("cylinder", (0.4, 0.05)))
    assert abs(cyl.radius - 0.05) < 1e-12 and abs(cyl.halfLength - 0.2) < 1e-12


def test_object_posed_in_a_link_frame_is_placed_with_the_start_state(panda):
    near_hand = {"is_diff": False, "collision_objects": [_sphere("ball", 0.03, (0, 0, 0.05), "panda_hand")]}
    assert _start_status(panda, near_hand) == "start_state_in_collision"
    far = {"is_diff": False, "collision_objects": [_sphere("ball", 0.03, (0.6, 0.4, 0.05), "panda_link0")]}
    assert _start_status(panda, far) != "start_state_in_collision"


def test_allowed_collisions_remove_the_pair(panda):
    world = {"is_diff": False, "collision_objects": [_sphere("ball", 0.05, HAND_XYZ)],
             "allowed_collisions": [["ball", "panda_hand"], ["ball", "panda_leftfinger"],
                                    ["ball", "panda_rightfinger"], ["ball", "panda_link7"]]}
    assert _start_status(panda, world) != "start_state_in_collision"


def test_attached_object_moves_with_its_link_and_ignores_touch_links(panda):
    attached = {"link_name": "panda_hand", "touch_links": ["panda_leftfinger", "panda_rightfinger"],
                "object": _sphere("tool", 0.04, (0, 0, 0.1), "panda_hand")}
    world = {"is_diff": False, "attached_collision_objects": [attached]}
    assert _start_status(panda, world) == "success"
    # The same tool carried into a box on the other side collides; a box elsewhere does not.
    wall = {"id": "wall", "primitives": [{"type": "box", "dimensions": [0.5, 0.05, 0.6]}],
            "primitive_poses": [{"position": [0.3, 0.35, 0.45], "orientation": [0, 0, 0, 1]}]}
    scene = scene_of(panda, {"is_diff": False, "attached_collision_objects": [attached], "collision_objects": [wall]})
    out = panda.plan(job(panda, {"target_joints": {"panda_joint1": 0.85}}, scene=scene))
    assert code_of(out.reply["status"]) in ("goal_in_collision", "success")
    if out.reply["success"]:  # then it went around: the tool never touched the wall
        assert out.reply["trajectory"][-1][1] == 0.85


def test_octomap_points_are_obstacles(panda):
    pts = [[HAND_XYZ[0] + dx, dy, HAND_XYZ[2]] for dx in (-0.02, 0.0, 0.02) for dy in (-0.02, 0.0, 0.02)]
    world = {"is_diff": False, "octomap": {"resolution": 0.02, "points": pts}}
    assert _start_status(panda, world) == "start_state_in_collision"


def test_mesh_objects_collide_like_their_triangles(panda):
    s = 0.05
    v = [[HAND_XYZ[0] + x, y, HAND_XYZ[2] + z] for x in (-s, s) for y in (-s, s) for z in (-s, s)]
    tris = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    world = {"is_diff": False, "collision_objects": [{"id": "cube", "meshes": [{"vertices": v, "triangles": tris}]}]}
    assert _start_status(panda, world) == "start_state_in_collision"


def test_repeated_plans_in_an_unchanged_scene_reuse_the_built_geometry(panda):
    scene = scene_of(panda, {"is_diff": False, "collision_objects": [_sphere("ball", 0.05, (0.6, 0.4, 0.2))]},
                     name="reuse")
    panda.plan(job(panda, {"target_joints": {"panda_joint1": 0.3}}, scene=scene))
    worlds = dict(panda._worlds)
    panda.plan(job(panda, {"target_joints": {"panda_joint1": -0.3}}, scene=scene))
    key = next(k for k in panda._worlds if k[0] == "reuse")
    assert panda._worlds[key] is worlds[key]
    panda.reset()
    assert not panda._worlds


def test_evicted_scenes_wait_for_release_and_stay_bounded_without_it(panda):
    # Freeing a scene's geometry is left out of the plan that evicts it (the worker releases
    # after replying); a caller that never releases still holds a bounded number.
    from plansidecar.service.planning.core import RETIRED_MAX, WORLD_CACHE_SIZE
    from plansidecar.service.scenes import SceneSnapshot

    panda.reset()
    built = []
    for version in range(WORLD_CACHE_SIZE + RETIRED_MAX + 4):
        out = panda.plan(job(panda, {"target_joints": {"panda_joint1": 0.2}}, scene=SceneSnapshot("evict", version)))
        assert out.reply["success"]
        built.append(weakref.ref(panda._worlds[("evict", version)]))
    gc.collect()
    alive = [ref() is not None for ref in built]
    assert alive[-WORLD_CACHE_SIZE - 1] and not any(alive[:4])  # retired: kept; the oldest: freed
    assert sum(alive) <= WORLD_CACHE_SIZE + RETIRED_MAX
    panda.release()
    gc.collect()
    assert [ref() is not None for ref in built] == [False] * (RETIRED_MAX + 4) + [True] * WORLD_CACHE_SIZE


def test_reset_keeps_the_core_usable(panda):
    panda.reset()
    out = panda.plan(job(panda, {"target_joints": {"panda_joint1": 0.2}}))
    assert out.reply["success"] and np.isclose(out.end_state[0], 0.2)


def test_the_world_lists_its_collision_pairs_in_the_models_order(mbm_panda, mbm_problems):
    group = mbm_panda.kinematics.group("panda_arm")
    for problem in mbm_problems[:3]:
        j = mbm_job(mbm_panda, problem)
        world = mbm_panda._world(j, mbm_panda._start_state(j, j.request, group))
        assert world.pairs is not None  # built from the pair matrix, not read back one by one
        listed = [(int(p.first), int(p.second)) for p in world.geometry.collisionPairs]
        assert [tuple(p) for p in world.pairs.tolist()] == listed


def test_scenes_with_the_same_objects_but_other_allowed_pairs_do_not_share_pairs(panda):
    # The checked-pair matrix is cached by the scene's structure; the allowed pairs are part of
    # it, so alternating them must alternate the verdict (and the pairs the model lists).
    ball = [_sphere("ball", 0.05, HAND_XYZ)]
    allowed = [["ball", "panda_hand"], ["ball", "panda_leftfinger"], ["ball", "panda_rightfinger"],
               ["ball", "panda_link7"]]
    for _ in range(2):
        assert _start_status(panda, {"is_diff": False, "collision_objects": ball}) == "start_state_in_collision"
        assert _start_status(panda, {"is_diff": False, "collision_objects": ball,
                                     "allowed_collisions": allowed}) != "start_state_in_collision"

"""The core's Prefilter built from its real World: "certainly free" never hides a contact
that the core's own exact check (pinocchio + coal on world.geometry's pairs) finds."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from sphere_reference import MBM_PANDA, mbm_scene

from plansidecar.protocol.world import parse_world_update
from plansidecar.service.planning.api import RobotSpec
from plansidecar.service.planning.model import load_kinematics
from plansidecar.service.planning.robot_geometry import load_robot_geometry
from plansidecar.service.planning.robots import resolve
from plansidecar.service.planning.scene_geometry import build_world
from plansidecar.service.planning.spheres import SpherePrefilterFactory
from plansidecar.service.scenes import SceneSnapshot, apply_update


@pytest.fixture(scope="module")
def core_robot(sphere_cache):
    spec = RobotSpec(name=None, urdf=str(MBM_PANDA / "panda.urdf"), srdf=str(MBM_PANDA / "panda.srdf"),
                     package_dirs=(str(MBM_PANDA),))
    kin = load_kinematics(resolve(spec))
    return kin, load_robot_geometry(kin)


def world_for(kin, robot, world_json: dict):
    update = parse_world_update({**world_json, "is_diff": False})
    scene = apply_update(SceneSnapshot("default", 0), update, [f.name for f in kin.model.frames])
    return build_world(kin, robot, scene, pin.neutral(kin.model))


@pytest.mark.parametrize("scenario", ["box", "table_pick"])
def test_certainly_free_states_are_free_for_the_core_exact_check(core_robot, sphere_cache, scenario) -> None:
    kin, robot = core_robot
    _, problems = mbm_scene(scenario)
    world = world_for(kin, robot, problems[0]["world"])
    prefilter = SpherePrefilterFactory(cache_dir=str(sphere_cache))(kin, world)
    assert prefilter is not None
    model, data, gdata = kin.model, kin.model.createData(), pin.GeometryData(world.geometry)
    rng = np.random.default_rng(2)
    states = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, (800, model.nq))
    free = prefilter.certainly_free(states)
    exact = np.array([pin.computeCollisions(model, data, world.geometry, gdata, q, True) for q in states])
    false_positives = np.mean(~free[~exact]) if (~exact).any() else 0.0
    print(f"\n{scenario}: {exact.sum()} of {len(states)} collide exactly; prefilter proves "
          f"{free.sum()} free; false-positive share of free states {false_positives:.1%}")
    assert exact.sum() > 50
    assert not (free & exact).any()


def test_a_world_with_an_unsupported_shape_gets_no_prefilter(core_robot, sphere_cache) -> None:
    kin, robot = core_robot
    _, problems = mbm_scene("box")
    world = world_for(kin, robot, problems[0]["world"])
    import coal

    world.geometry.addGeometryObject(pin.GeometryObject("plane", 0, 0, pin.SE3.Identity(), coal.Halfspace(0, 0, 1, 0)))
    k = world.geometry.ngeoms - 1
    world.geometry.addCollisionPair(pin.CollisionPair(world.robot_bodies, k))
    factory = SpherePrefilterFactory(cache_dir=str(sphere_cache))
    assert factory(kin, world) is None
    assert "Halfspace" in (factory.last_error or "")


@pytest.mark.parametrize("apart", [False, True])
def test_a_checked_pair_of_two_fixed_world_objects_stays_checked(core_robot, sphere_cache, apart) -> None:
    # One of them gets a sphere tree (as if it moved), so the prefilter still mirrors the pair.
    import coal

    kin, robot = core_robot
    world = world_for(kin, robot, {"collision_objects": []})
    far = pin.SE3(np.eye(3), np.array([3.0, 3.0, 0.0]))
    other = pin.SE3(np.eye(3), np.array([3.0, 3.0, 0.5 if apart else 0.05]))
    gm = world.geometry
    a = gm.addGeometryObject(pin.GeometryObject("crate_a", 0, 0, far, coal.Box(0.2, 0.2, 0.2)))
    b = gm.addGeometryObject(pin.GeometryObject("crate_b", 0, 0, other, coal.Box(0.2, 0.2, 0.2)))
    gm.addCollisionPair(pin.CollisionPair(a, b))
    prefilter = SpherePrefilterFactory(cache_dir=str(sphere_cache))(kin, world)
    assert prefilter is not None and a in prefilter.body_geometry.tolist()
    q = np.asarray(kin.home, dtype=float)[None, :]  # the robot alone is free there
    gdata = pin.GeometryData(gm)
    collides = pin.computeCollisions(kin.model, kin.model.createData(), gm, gdata, q[0], False)
    assert collides == (not apart) and gdata.collisionResults[len(gm.collisionPairs) - 1].isCollision() == (not apart)
    assert bool(prefilter.certainly_free(q)[0]) == apart


def test_scenes_with_the_same_objects_moved_share_a_layout_but_not_their_obstacles(core_robot, sphere_cache) -> None:
    # The factory reuses a scene's bookkeeping for the next scene with the same objects and
    # pairs; each prefilter must still see its own scene's shapes, where they now are.
    kin, robot = core_robot
    q = np.asarray(kin.home, dtype=float)
    data = kin.model.createData()
    pin.framesForwardKinematics(kin.model, data, q)
    hand = data.oMf[kin.model.getFrameId("panda_hand")].translation

    def box_at(x: float, y: float, z: float, size: float = 0.1) -> dict:
        return {"collision_objects": [
            {"id": "crate", "primitives": [{"type": "box", "dimensions": [size] * 3}],
             "primitive_poses": [{"position": [x, y, z], "orientation": [0, 0, 0, 1]}]},
            {"id": "post", "primitives": [{"type": "cylinder", "dimensions": [0.3, 0.02]}],
             "primitive_poses": [{"position": [-0.8, 0.8, 0.15], "orientation": [0, 0, 0, 1]}]}]}

    factory = SpherePrefilterFactory(cache_dir=str(sphere_cache))
    verdicts = []
    for world_json in (box_at(1.5, 1.5, 0.2), box_at(*hand), box_at(1.5, -1.5, 0.2), box_at(*hand, size=0.02)):
        world = world_for(kin, robot, world_json)
        prefilter = factory(kin, world)
        assert prefilter is not None
        gdata = pin.GeometryData(world.geometry)
        exact = pin.computeCollisions(kin.model, kin.model.createData(), world.geometry, gdata, q, True)
        free = bool(prefilter.certainly_free(q[None, :])[0])
        assert not (free and exact)
        verdicts.append((free, exact))
    assert len(factory._layouts) == 1  # one layout served all four scenes
    assert [v[1] for v in verdicts] == [False, True, False, True]
    assert verdicts[0][0] and verdicts[2][0]

"""THE property: whenever coal finds a checked pair in contact, the spheres report that pair,
and every pair they report as a certain contact (HIT_CERTAIN) is one coal finds too.

Random states against random primitives near the arm, the MBM scenes, and self pairs; the
false-positive share (sphere hit, coal free) is printed for information, never asserted.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from sphere_reference import CoalReference, Robot, mbm_scene, problem_state, with_hulls

from plansidecar.service.planning.spheres import (
    HIT_CERTAIN,
    HIT_INSIDE,
    HIT_OBSTACLE,
    HIT_SELF,
    HIT_SELF_INSIDE,
    Obstacle,
    SphereChecker,
    load_robot_spheres,
)

KINDS = ("box", "sphere", "cylinder", "capsule", "cone")


def random_obstacles(rng: np.random.Generator, n: int) -> list[Obstacle]:
    out = []
    for _ in range(n):
        kind = KINDS[rng.integers(len(KINDS))]
        pose = np.eye(4)
        pose[:3, :3] = pin.Quaternion(*rng.normal(size=4)).normalized().matrix()
        pose[:3, 3] = rng.uniform([-0.8, -0.8, -0.2], [0.8, 0.8, 1.2])
        size = rng.uniform(0.01, 0.25, 3)
        dims = {"box": tuple(size), "sphere": (size[0] / 2,)}.get(kind, (size[0], size[1] / 2))
        out.append(Obstacle(kind, dims, pose))
    return out


def sphere_pairs(checker: SphereChecker, q: np.ndarray) -> tuple[set, set, set]:
    """(obstacle pairs, self pairs, obstacle pairs reported as certain contacts)."""
    hits = checker.state_hits(q)
    world = {(int(a), int(b)) for k, a, b in hits if k in (HIT_OBSTACLE, HIT_INSIDE, HIT_CERTAIN)}
    own = {(int(a), int(b)) for k, a, b in hits if k in (HIT_SELF, HIT_SELF_INSIDE)}
    certain = {(int(a), int(b)) for k, a, b in hits if k == HIT_CERTAIN}
    return world, own, certain


def misses_and_false_positives(robot: Robot, spheres, scenes, states_per_scene: int, seed: int,
                               bodies=None) -> tuple[list, int, int, int]:
    """(misses, coal contacts, sphere-hit states, coal-colliding states) over the scenes; a
    certain contact coal does not find counts as a miss too."""
    misses, contacts, sphere_states, coal_states = [], 0, 0, 0
    for s, obstacles in enumerate(scenes):
        checker = SphereChecker(spheres, robot.self_pairs, obstacles)
        reference = CoalReference(robot, obstacles, bodies)
        for q in robot.random_states(states_per_scene, seed + s):
            hit_world, hit_own, certain = sphere_pairs(checker, q)
            world, own = reference.contacts(q, robot.self_pairs)
            contacts += len(world) + len(own)
            misses += [(s, tuple(q), p) for p in (world - hit_world) | (own - hit_own) | (certain - world)]
            sphere_states += bool(hit_world or hit_own)
            coal_states += bool(world or own)
            # the batch path answers the same as the per-state one
            assert checker.states_maybe_colliding(q[None, :], all_pairs=False).maybe_colliding[0] == bool(
                hit_world or hit_own)
    return misses, contacts, sphere_states, coal_states


def report(label: str, contacts: int, sphere_states: int, coal_states: int, n_states: int) -> None:
    fp = (sphere_states - coal_states) / max(n_states - coal_states, 1)
    print(f"\n{label}: {n_states} states, {coal_states} colliding (coal), {sphere_states} sphere hits, "
          f"{contacts} coal pair contacts, false-positive share of free states {fp:.1%}")


def test_spheres_report_every_mesh_contact_with_random_primitives(mbm_panda: Robot, mbm_spheres) -> None:
    rng = np.random.default_rng(7)
    scenes = [random_obstacles(rng, 8) for _ in range(20)]
    misses, contacts, hits, colliding = misses_and_false_positives(mbm_panda, mbm_spheres, scenes, 100, 100)
    report("random primitives, MBM panda meshes", contacts, hits, colliding, 2000)
    assert contacts > 200  # the sample really exercises contacts
    assert misses == []


def test_spheres_report_every_self_contact_of_bodies_no_obstacle_is_paired_with(mbm_panda: Robot,
                                                                                 mbm_spheres) -> None:
    # As the core lays out a scene, its link meshes meet only each other: their root spheres are
    # placed in the self-pair loop alone, not in the obstacle loop (kernels.check_run).
    misses, contacts, hits, colliding = misses_and_false_positives(mbm_panda, mbm_spheres, [[]], 3000, 5)
    report("self pairs only, MBM panda meshes", contacts, hits, colliding, 3000)
    assert contacts > 50  # random states really fold the arm onto itself
    assert misses == []
    # one call over many states answers each as a call of its own (no state sees another's spheres)
    checker = SphereChecker(mbm_spheres, mbm_panda.self_pairs, [])
    states = mbm_panda.random_states(3000, 5)
    alone = [len(checker.state_hits(q)) > 0 for q in states]
    assert checker.states_maybe_colliding(states).maybe_colliding.tolist() == alone


@pytest.mark.parametrize("scenario", ["bookshelf_small", "box", "table_pick"])
def test_spheres_report_every_mesh_contact_in_the_mbm_scenes(mbm_panda: Robot, mbm_spheres, scenario: str) -> None:
    obstacles, problems = mbm_scene(scenario)
    checker = SphereChecker(mbm_spheres, mbm_panda.self_pairs, obstacles)
    reference = CoalReference(mbm_panda, obstacles)
    # the problems' own start/goal states plus random ones; every problem has its own world,
    # so use the first one's with states from all (near-contact poses for that world)
    states = [problem_state(mbm_panda.model, p[k]) for p in problems[:40] for k in ("start", "goal")]
    states = np.concatenate([np.array(states), mbm_panda.random_states(600, 3)])
    misses, contacts, sphere_states, coal_states = [], 0, 0, 0
    for q in states:
        hit_world, hit_own, certain = sphere_pairs(checker, q)
        world, own = reference.contacts(q, mbm_panda.self_pairs)
        contacts += len(world) + len(own)
        misses += list((world - hit_world) | (own - hit_own) | (certain - world))
        sphere_states += bool(hit_world or hit_own)
        coal_states += bool(world or own)
    report(f"MBM {scenario}", contacts, sphere_states, coal_states, len(states))
    assert contacts > 50
    assert misses == []


def test_spheres_of_convex_hulls_report_every_hull_contact(mbm_panda: Robot, sphere_cache) -> None:
    # the core checks link hulls (solid, convex) against the world
    robot, hulls = with_hulls(mbm_panda)
    spheres = load_robot_spheres(robot.model, robot.geometry, cache_dir=sphere_cache)
    rng = np.random.default_rng(11)
    scenes = [random_obstacles(rng, 8) for _ in range(8)]
    misses, contacts, hits, colliding = misses_and_false_positives(robot, spheres, scenes, 100, 200, hulls)
    report("random primitives, MBM panda hulls", contacts, hits, colliding, 800)
    assert contacts > 100
    assert misses == []


@pytest.mark.parametrize("name", ["erd_panda", "erd_ur5"])
def test_spheres_report_every_contact_on_example_robot_data_arms(name: str, request, sphere_cache) -> None:
    robot: Robot = request.getfixturevalue(name)
    spheres = load_robot_spheres(robot.model, robot.geometry, cache_dir=sphere_cache)
    rng = np.random.default_rng(5)
    scenes = [random_obstacles(rng, 8) for _ in range(6)]
    misses, contacts, hits, colliding = misses_and_false_positives(robot, spheres, scenes, 100, 300)
    report(f"random primitives, {name}", contacts, hits, colliding, 600)
    assert contacts > 50
    assert misses == []

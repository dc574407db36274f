"""Load (or compile) every kernel before the first plan, on a tiny built-in robot.

numba compiles on first call: ~10 s with an empty cache (once per machine and numba version,
then ``__pycache__`` holds the machine code), ~0.5 s to load from the cache. A worker calls
:func:`warm_up` at start so no plan pays either.
"""

from __future__ import annotations

import time

import coal
import numpy as np
import pinocchio as pin

from . import flat
from .checker import SphereChecker
from .numba_cache import exclusive
from .obstacles import Obstacle
from .robot import pack_bodies
from .surfaces import surface_of
from .tree import TreeParams, build_body_tree


def warm_up() -> float:
    """Runs every kernel once with the argument types real use has; returns seconds taken.

    One process at a time (:func:`.numba_cache.exclusive`): on a cold cache, workers starting
    together compile once and the others load the result."""
    t0 = time.perf_counter()
    with exclusive("warm"):
        _run_kernels()
    return time.perf_counter() - t0


def _run_kernels() -> None:
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    geometry = pin.GeometryObject("box", joint, pin.SE3(np.eye(3), np.array([0.1, 0.0, 0.0])), coal.Box(0.1, 0.05, 0.05))
    params = TreeParams(max_edge_m=0.05, grid_cell_m=0.05)
    tree = build_body_tree(surface_of(geometry.geometry), params)
    robot = pack_bodies(model, [geometry, geometry], [0, 1], [tree, tree], params)
    pose = np.eye(4)
    pose[:3, 3] = (0.3, 0.0, 0.0)
    checker = SphereChecker(robot, [(0, 1)], [Obstacle("box", (0.1, 0.1, 0.1), pose)])
    states = np.linspace(-1.0, 1.0, 5).reshape(-1, 1)
    checker.states_maybe_colliding(states)
    checker.scan(states[[0, -1]], 0.1, True)
    flat.state_hits_flat(*checker._flat, np.ascontiguousarray(states[0]), checker._hits, checker._flag1,
                         checker._row_state)

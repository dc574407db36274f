"""Fixtures: the robots once per session, and sphere trees built into a per-session temporary
cache, so tests never read or write the user's ~/.cache and always exercise the build."""

from __future__ import annotations

from pathlib import Path

import pytest
from sphere_reference import ERD_ROBOTS, ERD_SHARE, MBM_PANDA, Robot, load_robot

from plansidecar.service.planning.spheres import RobotSpheres, load_robot_spheres


@pytest.fixture(scope="session")
def sphere_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("sphere-cache")


@pytest.fixture(scope="session")
def mbm_panda() -> Robot:
    return load_robot(MBM_PANDA / "panda.urdf", [str(MBM_PANDA)], MBM_PANDA / "panda.srdf")


@pytest.fixture(scope="session")
def mbm_spheres(mbm_panda: Robot, sphere_cache: Path) -> RobotSpheres:
    return load_robot_spheres(mbm_panda.model, mbm_panda.geometry, cache_dir=sphere_cache)


@pytest.fixture(scope="session")
def erd_panda() -> Robot:
    d = ERD_ROBOTS / "panda_description"
    return load_robot(d / "urdf" / "panda.urdf", [str(ERD_SHARE)], d / "srdf" / "panda.srdf")


@pytest.fixture(scope="session")
def erd_ur5() -> Robot:
    d = ERD_ROBOTS / "ur_description"
    return load_robot(d / "urdf" / "ur5_robot.urdf", [str(ERD_SHARE)], d / "srdf" / "ur5.srdf")



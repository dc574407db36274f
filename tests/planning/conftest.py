"""Planning-core fixtures: cores loaded once per session (see planning_support.py for helpers)."""

from __future__ import annotations

import json
from typing import Any

import pytest
from planning_support import DATA, MBM_PANDA

from plansidecar.service.planning import RobotSpec, load_core


@pytest.fixture(scope="session")
def panda():
    return load_core(RobotSpec("panda"))


@pytest.fixture(scope="session")
def ur5():
    return load_core(RobotSpec("ur5"))


@pytest.fixture(scope="session")
def mbm_panda():
    return load_core(MBM_PANDA)


@pytest.fixture(scope="session")
def mbm_problems() -> list[dict[str, Any]]:
    return json.loads((DATA / "mbm_subset.json").read_text())["problems"]



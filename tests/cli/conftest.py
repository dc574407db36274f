"""Fixtures shared by the CLI tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_samples import smooth_panda_motion

from plansidecar.service.tools.trajectory_file import save


@pytest.fixture
def traj_json(tmp_path: Path) -> Path:
    return save(tmp_path / "traj.json", smooth_panda_motion())

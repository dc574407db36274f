"""On a client-only install the tools that need the planning stack say which extra to install."""

from __future__ import annotations

import subprocess
import sys

import pytest

# A fresh interpreter in which the planning stack cannot be imported, as with only [client].
WITHOUT_SERVER_EXTRA = """import sys
for name in ('numpy', 'pinocchio', 'ompl', 'toppra', 'coal'):
    sys.modules[name] = None
from plansidecar.service.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("argv", [
    ["robots"],
    ["view", "traj.json"],
    ["plan", "--target-joints", '{"panda_joint1": 0.5}'],
])
def test_a_missing_server_extra_is_one_line_naming_it(argv: list[str], tmp_path) -> None:
    proc = subprocess.run([sys.executable, "-c", WITHOUT_SERVER_EXTRA, *argv], capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and err.endswith("pip install 'plansidecar[server]'"), err

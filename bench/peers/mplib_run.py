"""Run the mplib peer in its own venv (bench/.venv-mplib, numpy < 2), creating it if needed.

Creating the venv is idempotent: an existing venv that imports mplib 0.2.1 is used as is.
When it cannot be made (no network to PyPI, no wheel for this platform), :func:`ensure_venv`
says why and the harness skips the peer with that note.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..problems import Problem

PEERS_DIR = Path(__file__).resolve().parent
VENV = PEERS_DIR.parent / ".venv-mplib"
PYTHON = VENV / "bin" / "python"
SCRIPT = PEERS_DIR / "mplib_peer.py"
REQUIREMENTS = ("mplib==0.2.1", "numpy<2")


def _imports_mplib() -> bool:
    if not PYTHON.exists():
        return False
    probe = subprocess.run([str(PYTHON), "-c", "import mplib, numpy; assert numpy.__version__ < '2'"],
                           capture_output=True, timeout=120)
    return probe.returncode == 0


def ensure_venv() -> str | None:
    """None when the mplib venv is ready; otherwise the reason it could not be made."""
    if _imports_mplib():
        return None
    sys.stderr.write(f"bench: creating {VENV} with {' '.join(REQUIREMENTS)} (once)\n")
    steps = [[sys.base_prefix + "/bin/python3", "-m", "venv", str(VENV)],
             [str(PYTHON), "-m", "pip", "install", "--quiet", *REQUIREMENTS]]
    for step in steps:
        done = subprocess.run(step, capture_output=True, text=True, timeout=900)
        if done.returncode != 0:
            return f"{' '.join(step[:4])} failed: {(done.stderr or done.stdout).strip()[-400:]}"
    return None if _imports_mplib() else "mplib installed but does not import"


def mplib_version() -> str | None:
    if not PYTHON.exists():
        return None
    done = subprocess.run([str(PYTHON), "-c", "from importlib.metadata import version; print(version('mplib'))"],
                          capture_output=True, text=True, timeout=60)
    return done.stdout.strip() or None


def run(problems: Sequence[Problem], acceleration_limits: Sequence[float], planning_time_s: float = 1.0,
        time_step_s: float = 0.01, on_record: Any = None) -> dict[str, dict[str, Any]]:
    """mplib's record per problem id (success, status, planning_time_s, times, positions)."""
    command = [str(PYTHON), str(SCRIPT), "--planning-time-s", str(planning_time_s),
               "--time-step-s", str(time_step_s),
               "--acceleration-limits", ",".join(str(a) for a in acceleration_limits)]
    payload = "".join(json.dumps(p.to_json()) + "\n" for p in problems)
    records: dict[str, dict[str, Any]] = {}
    with subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                          text=True) as process:
        assert process.stdin is not None and process.stdout is not None
        process.stdin.write(payload)
        process.stdin.close()
        for line in process.stdout:
            record = json.loads(line)
            records[record["id"]] = record
            if on_record is not None:
                on_record(record)
    if process.returncode != 0 and len(records) < len(problems):
        raise RuntimeError(f"mplib peer exited with {process.returncode} after {len(records)} problems")
    return records

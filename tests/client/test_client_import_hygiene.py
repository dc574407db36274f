"""plansidecar.client installs with pyzmq + msgpack only, so importing it must pull in nothing heavy."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("numpy", "ompl", "pinocchio", "pin", "toppra", "coal", "numba", "hppfcl", "uvloop")


def test_importing_the_client_imports_no_numpy_or_planning_stack() -> None:
    code = (
        "import sys, plansidecar.client\n"
        "from plansidecar.client import PlannerPolicy, create_policy, AsyncPlannerClient, PlannerClient\n"
        f"heavy = sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_importing_the_client_imports_nothing_from_the_service_package() -> None:
    code = (
        "import sys, plansidecar.client\n"
        "print(','.join(sorted(m for m in sys.modules if m.startswith('plansidecar.service'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""

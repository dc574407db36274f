"""One clear line, not an ImportError traceback, when a command needs an extra that is not installed."""

from __future__ import annotations

import importlib.util

SERVER_MODULES = ("numpy", "pinocchio", "ompl", "toppra", "coal")
"""What the planning stack imports: the ``server`` extra (pinocchio is the ``pin`` package)."""


class ExtraMissing(RuntimeError):
    """A module of an optional extra is missing; the message says what to install."""


def require(modules: tuple[str, ...], extra: str, what: str) -> None:
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise ExtraMissing(f"{what} needs {', '.join(missing)}: pip install 'plansidecar[{extra}]'")


def require_planning(what: str, modules: tuple[str, ...] = SERVER_MODULES) -> None:
    require(modules, "server", what)

"""Compile every numba kernel into its on-disk cache and build the robots' sphere trees, once,
at install time (``make install``), so no server start or first plan pays ~15-20 s of compiling.

    python -m plansidecar.service.planning.spheres.warm [ROBOT ...]   (default: panda)

Loads each built-in robot the way a worker does (kernels, trees, self-pair tables, TOPP-RA),
which leaves everything cached: numba's under this package's __pycache__ (or NUMBA_CACHE_DIR),
trees and tables under $PLANSIDECAR_CACHE_DIR / $XDG_CACHE_HOME/plansidecar / ~/.cache/plansidecar.
"""

from __future__ import annotations

import sys
import time


def main(argv: list[str] | None = None) -> int:
    from plansidecar.service.planning import RobotSpec, load_core

    robots = (sys.argv[1:] if argv is None else argv) or ["panda"]
    for name in robots:
        t = time.perf_counter()
        core = load_core(RobotSpec(name))
        ready = "sphere prefilter" if core.prefilter_factory is not None else "meshes only"
        print(f"warm: {name} ready in {time.perf_counter() - t:.1f} s ({ready})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

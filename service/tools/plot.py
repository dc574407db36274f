"""A PNG of a trajectory: position, velocity and acceleration of every joint over time.

One row of panels per joint (position | velocity | acceleration), each with the joint's
limits drawn as dashed lines, so a violated or nearly saturated limit is visible at a glance.
Velocities and accelerations come from the reply when it carries them, otherwise from finite
differences of the sampled positions (second-order accurate, non-uniform spacing allowed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .trajectory_file import TrajectoryFile

PANEL_WIDTH_IN = 4.2
PANEL_HEIGHT_IN = 1.7
DPI = 100


class PlotUnavailable(RuntimeError):
    """matplotlib is not installed (the ``viz`` extra)."""


def derivatives(traj: TrajectoryFile) -> tuple[Any, Any, Any, Any]:
    """``(t_s, q, qd, qdd)`` as numpy arrays (rows x joints)."""
    import numpy as np

    rows = np.asarray(traj.rows, dtype=float)
    t, q = rows[:, 0], rows[:, 1:]
    qd = _given(traj.reply.get("velocities"), q.shape)
    qdd = _given(traj.reply.get("accelerations"), q.shape)
    if qd is None:
        qd = np.gradient(q, t, axis=0, edge_order=2) if len(t) >= 3 else np.zeros_like(q)
    if qdd is None:
        qdd = np.gradient(qd, t, axis=0, edge_order=2) if len(t) >= 3 else np.zeros_like(q)
    return t, q, qd, qdd


def _given(value: Any, shape: tuple[int, ...]) -> Any:
    import numpy as np

    if not isinstance(value, list) or not value:
        return None
    array = np.asarray(value, dtype=float)
    if array.shape == (shape[0], shape[1] + 1):  # rows that repeat t first
        array = array[:, 1:]
    return array if array.shape == shape else None


def plot_trajectory(traj: TrajectoryFile, out: str | Path, title: str | None = None) -> Path:
    """Draw ``traj`` into the PNG ``out``; raise PlotUnavailable without matplotlib."""
    try:
        import matplotlib
    except ImportError as exc:
        raise PlotUnavailable("matplotlib is not installed; pip install 'plansidecar[viz]'") from exc
    matplotlib.use("Agg")  # files only: never open a window or need a display
    import matplotlib.pyplot as plt

    t, q, qd, qdd = derivatives(traj)
    names = traj.joint_names
    limits = traj.limits
    n = max(len(names), 1)
    fig, axes = plt.subplots(n, 3, figsize=(3 * PANEL_WIDTH_IN, n * PANEL_HEIGHT_IN + 0.8),
                             sharex=True, squeeze=False)
    columns = (("position", q, "rad"), ("velocity", qd, "rad/s"), ("acceleration", qdd, "rad/s²"))
    for j, name in enumerate(names):
        bounds = (
            limits.position[j] if limits.position else None,
            _symmetric(limits.velocity, j),
            _symmetric(limits.acceleration, j),
        )
        for c, (label, values, unit) in enumerate(columns):
            ax = axes[j][c]
            ax.plot(t, values[:, j], color=f"C{j % 10}", linewidth=1.4)
            if bounds[c] is not None:
                for bound in bounds[c]:
                    ax.axhline(bound, color="firebrick", linestyle="--", linewidth=0.9)
            ax.grid(True, linewidth=0.3, alpha=0.6)
            ax.tick_params(labelsize=7)
            if j == 0:
                ax.set_title(f"{label} [{unit}]", fontsize=9)
            if c == 0:
                ax.set_ylabel(name, fontsize=8)
    for c in range(3):
        axes[-1][c].set_xlabel("time [s]", fontsize=8)
    fig.suptitle(title or _title(traj), fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    out = Path(out)
    fig.savefig(out, dpi=DPI, format="png")
    plt.close(fig)
    return out


def _symmetric(values: list[float] | None, j: int) -> tuple[float, float] | None:
    if not values or values[j] is None:
        return None
    return (-float(values[j]), float(values[j]))


def _title(traj: TrajectoryFile) -> str:
    robot = (traj.robot or {}).get("name") or "robot"
    group = f" / {traj.group}" if traj.group else ""
    return f"{robot}{group}: {len(traj.rows)} rows, {traj.duration_s:.3f} s (dashed: limits)"

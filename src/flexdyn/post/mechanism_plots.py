"""Plots of a mechanism run: end-effector path and driver forces.

Each function takes a `SimulationResult` and an optional matplotlib ``ax``, computes nothing
beyond unit scaling, and returns the figure. The Agg backend is selected when no figure exists.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexdyn.results import SimulationResult


def _axes(ax: Any) -> tuple[Any, Any]:
    if ax is not None:
        return ax.figure, ax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, new_ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    return fig, new_ax


def plot_end_effector_path(result: SimulationResult, point: str | None = None, ax: Any = None) -> Any:
    """Path of the end effector (``result.meta["end_effector"]`` or ``point``) in the x-y plane, m.

    Start and end are marked. If the result carries ``rigid_point:<name>`` (flexible methods),
    the rigid path is drawn too.
    """
    name = point or str(result.meta.get("end_effector"))
    fig, ax = _axes(ax)
    xy = np.asarray(result[f"point:{name}"])
    label = "rigid-body path" if result.method == "rigid" else f"{result.method} path"
    ax.plot(xy[:, 0], xy[:, 1], "-", color="C0", label=label)
    if f"rigid_point:{name}" in result.signals and result.method != "rigid":
        rigid = np.asarray(result[f"rigid_point:{name}"])
        ax.plot(rigid[:, 0], rigid[:, 1], "--", color="C1", label="rigid-body path")
    ax.plot(xy[0, 0], xy[0, 1], "o", color="C2", label=f"start (t = {result.time[0]:g} s)")
    ax.plot(xy[-1, 0], xy[-1, 1], "s", color="C3", label=f"end (t = {result.time[-1]:g} s)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{result.meta.get('model', '')} / {result.meta.get('case', '')}: path of point {name}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return fig


def plot_cylinder_forces(result: SimulationResult, ax: Any = None) -> Any:
    """Axial force of every cylinder over time, kN (tension positive). Without cylinders, the
    driven joints' torques (N m) are drawn instead."""
    fig, ax = _axes(ax)
    cylinders = result.names("cylinder_force")
    if cylinders:
        for name in cylinders:
            ax.plot(result.time, np.asarray(result[f"cylinder_force:{name}"]) / 1e3, label=f"cylinder {name}")
        ax.set_ylabel("axial force, tension positive [kN]")
        ax.set_title("cylinder forces")
    else:
        torques = result.names("joint_torque")
        angles = set(result.names("joint_angle"))
        for name in torques:
            if name in angles:
                ax.plot(result.time, result[f"joint_torque:{name}"], label=f"drive torque at pin {name}")
        ax.set_ylabel("drive torque [N m]")
        ax.set_title("driver torques (no cylinders in this model)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return fig


def plot_deviation(result: SimulationResult, point: str | None = None, ax: Any = None) -> Any:
    """Elastic deviation (flexible minus rigid position) of the end effector over time, mm.

    Needs the ``deviation:<point>`` signal of a flexible method (KED, nonlinear).
    """
    name = point or str(result.meta.get("end_effector"))
    fig, ax = _axes(ax)
    dev = np.asarray(result[f"deviation:{name}"]) * 1e3
    ax.plot(result.time, dev[:, 0], label=f"{name}: x deviation")
    ax.plot(result.time, dev[:, 1], label=f"{name}: y deviation")
    ax.plot(result.time, np.hypot(dev[:, 0], dev[:, 1]), "k--", lw=1, label=f"{name}: magnitude")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("flexible minus rigid position [mm]")
    ax.set_title(f"{result.method}: elastic deviation of point {name}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return fig

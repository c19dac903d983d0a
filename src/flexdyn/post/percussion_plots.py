"""Figures of the percussion-robot study (seed 001, its Fig. 8-12 and more).

Every function takes precomputed arrays (SI), an optional matplotlib ``ax`` where it draws on a
single axes, computes nothing but unit conversions for display, and returns the figure.
matplotlib is imported here only (Agg backend).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

MM = 1e3


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_tip_displacement(
    time: FloatArray,
    delta_rigid: FloatArray,
    delta_flexible: FloatArray | None = None,
    *,
    move_time: float,
) -> Any:
    """Tip displacement from its start (the G# note), rigid and (if given) flexible: the seed's
    Fig. 8 (total) with the x, y, z components beside it. ``delta_*``: (n_t, 3) m."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    labels = ("delta_x", "delta_y", "delta_z", "delta_total")
    rigid = [delta_rigid[:, 0], delta_rigid[:, 1], delta_rigid[:, 2], np.linalg.norm(delta_rigid, axis=1)]
    flex = None
    if delta_flexible is not None:
        flex = [delta_flexible[:, 0], delta_flexible[:, 1], delta_flexible[:, 2], np.linalg.norm(delta_flexible, axis=1)]
    for k, ax in enumerate(axes.flat):
        ax.plot(time, rigid[k] * MM, color="k", lw=1.8, label="rigid links")
        if flex is not None:
            ax.plot(time, flex[k] * MM, color="tab:red", lw=1.0, ls="--", label="flexible links")
        ax.axvline(move_time, color="0.5", lw=0.8, ls=":", label=f"end of move {move_time:g} s")
        ax.set_ylabel(f"{labels[k]} [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Tool-tip displacement from the start note (G#4)")
    fig.tight_layout()
    return fig


def plot_joint_torques(
    time: FloatArray,
    torques: FloatArray,
    accelerations: FloatArray,
    names: Sequence[str],
    *,
    move_time: float,
    flexible_torques: FloatArray | None = None,
) -> Any:
    """Joint accelerations (top) and joint torques (bottom, rigid RNEA and, if given, the torques
    the flexible model's drives apply). Arrays (n_t, n): rad/s^2 and N m."""
    plt = _pyplot()
    fig, (ax_a, ax_t) = plt.subplots(2, 1, figsize=(11.5, 7), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, name in enumerate(names):
        c = colors[j % len(colors)]
        ax_a.plot(time, accelerations[:, j], color=c, label=name)
        ax_t.plot(time, torques[:, j], color=c, label=f"{name} (rigid, RNEA)")
        if flexible_torques is not None:
            ax_t.plot(time, flexible_torques[:, j], color=c, ls="--", lw=0.8, label=f"{name} (flexible)")
    for ax in (ax_a, ax_t):
        ax.axvline(move_time, color="0.5", lw=0.8, ls=":", label=f"end of move {move_time:g} s")
        ax.grid(alpha=0.3)
        # outside the axes: inside, the legend covered the shoulder's torque curve
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax_a.set_ylabel("joint acceleration [rad/s^2]")
    ax_t.set_ylabel("joint torque [N m]")
    ax_t.set_xlabel("time [s]")
    fig.suptitle("Joint laws and the torques they need (gravity -z included)")
    fig.tight_layout()
    return fig


def _note_square(centre: FloatArray, normal: FloatArray, size: float, radial: FloatArray) -> FloatArray:
    """Corners (5, 3) of a square note patch of side ``size`` centred at ``centre``, tangent to
    the surface (``normal``), one side along the projection of ``radial``."""
    u = radial - (radial @ normal) * normal
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    h = size / 2
    corners = [centre + h * (su * u + sv * v) for su, sv in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))]
    return np.array(corners)


def plot_pan(
    note_names: Sequence[str],
    note_centres: FloatArray,
    note_normals: FloatArray,
    pan_centre: FloatArray,
    rim_radius: float,
    note_size: float,
    tip_path: FloatArray,
    *,
    highlight: Sequence[str] = (),
    base_origin: FloatArray | None = None,
    bowl_profile: tuple[FloatArray, FloatArray] | None = None,
) -> Any:
    """Top view of the steel pan (29 notes as squares tangent to the bowl) in the arm's base
    frame with the rigid tip path; a side view beside it. Points in m (base frame).
    ``bowl_profile``: (s, z) of the bowl's section through the pan axis along the start-end
    chord, m, drawn in the side view."""
    plt = _pyplot()
    fig, (ax, ax_side) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.3, 1]})
    phi = np.linspace(0, 2 * np.pi, 200)
    ax.plot((pan_centre[0] + rim_radius * np.cos(phi)) * MM, (pan_centre[1] + rim_radius * np.sin(phi)) * MM, color="0.3", lw=1.5, label=f"rim, diameter {2 * rim_radius * MM:.0f} mm")
    for name, c, n in zip(note_names, note_centres, note_normals):
        radial = c - pan_centre
        radial[2] = 0.0
        if np.linalg.norm(radial) < 1e-9:
            radial = np.array([1.0, 0.0, 0.0])
        sq = _note_square(c, n, note_size, radial)
        hot = name in highlight
        ax.fill(sq[:, 0] * MM, sq[:, 1] * MM, color="tab:orange" if hot else "0.85", alpha=0.8, ec="0.4", lw=0.6)
        ax.text(c[0] * MM, c[1] * MM, name, ha="center", va="center", fontsize=6.5, fontweight="bold" if hot else "normal")
    ax.plot(tip_path[:, 0] * MM, tip_path[:, 1] * MM, color="tab:blue", lw=1.5, label="rigid tip path")
    ax.plot(tip_path[0, 0] * MM, tip_path[0, 1] * MM, "o", color="tab:green", label="start (t = 0)")
    ax.plot(tip_path[-1, 0] * MM, tip_path[-1, 1] * MM, "s", color="tab:red", label="end of move")
    if base_origin is not None:
        ax.plot(base_origin[0] * MM, base_origin[1] * MM, "k^", label="shoulder (base frame origin)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("Steel pan (tenor, 29 notes), top view")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.1), ncol=2)
    ax.grid(alpha=0.3)
    # side view: distance along the start-end chord vs height
    chord = tip_path[-1, :2] - tip_path[0, :2]
    e = chord / np.linalg.norm(chord)
    s_path = (tip_path[:, :2] - pan_centre[:2]) @ e
    ax_side.plot(s_path * MM, tip_path[:, 2] * MM, color="tab:blue", label="rigid tip path")
    s_notes = (note_centres[:, :2] - pan_centre[:2]) @ e
    ax_side.plot(s_notes * MM, note_centres[:, 2] * MM, ".", color="0.4", label="note centres (projected)")
    if bowl_profile is not None:
        ax_side.plot(bowl_profile[0] * MM, bowl_profile[1] * MM, color="0.2", lw=1.2, label="bowl section along the chord")
    ax_side.set_xlabel("distance along the start-end chord from the pan axis [mm]")
    ax_side.set_ylabel("z [mm]")
    ax_side.set_title("Side view along the move")
    ax_side.set_aspect("equal", adjustable="datalim")
    ax_side.grid(alpha=0.3)
    ax_side.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_error_planes(time: FloatArray, error: FloatArray, *, note_size: float, move_time: float) -> Any:
    """Positioning error ``E = delta_rigid - delta_flexible`` after the move, projected on the
    X-Z, X-Y and Y-Z planes (the seed's Fig. 9-11); axis limits are the note size. ``error``:
    (n_t, 3) m."""
    plt = _pyplot()
    after = time >= move_time
    E = error[after] * MM
    half = note_size / 2 * MM
    fig, axes = plt.subplots(1, 3, figsize=(14, 5))
    for ax, (i, j, title) in zip(axes, ((0, 2, "X-Z"), (0, 1, "X-Y"), (1, 2, "Y-Z"))):
        ax.add_patch(_rect(plt, half))
        ax.plot(E[:, i], E[:, j], color="tab:red", lw=0.8, label=f"E for t >= {move_time:g} s")
        ax.plot(E[0, i], E[0, j], "o", color="tab:green", ms=4, label=f"t = {move_time:g} s")
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_aspect("equal")
        ax.set_xlabel(f"E_{'xyz'[i]} [mm]")
        ax.set_ylabel(f"E_{'xyz'[j]} [mm]")
        ax.set_title(f"positioning error, {title} plane")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Positioning error after the move; axes span the note ({note_size * MM:.0f} mm)")
    fig.tight_layout()
    return fig


def _rect(plt: Any, half: float) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((-half, -half), 2 * half, 2 * half, fill=True, fc="0.93", ec="0.5", label="note (75 x 75 mm)")


def plot_error_locus_on_note(
    error_tangent: FloatArray, error_normal: FloatArray, *, note_size: float, note_name: str
) -> Any:
    """3D locus of the positioning error drawn on the note's surface (the seed's Fig. 12).

    ``error_tangent``: (n, 2) m, components in the note's tangent plane (radial, circumferential);
    ``error_normal``: (n,) m, along the note's outward normal.
    """
    plt = _pyplot()
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    half = note_size / 2 * MM
    g = np.linspace(-half, half, 2)
    X, Y = np.meshgrid(g, g)
    ax.plot_surface(X, Y, np.zeros_like(X), color="0.8", alpha=0.5)
    ax.plot([-half, half, half, -half, -half], [-half, -half, half, half, -half], [0] * 5, color="0.4", label=f"note {note_name} ({note_size * MM:.0f} x {note_size * MM:.0f} mm)")
    ax.plot(error_tangent[:, 0] * MM, error_tangent[:, 1] * MM, error_normal * MM, color="tab:red", lw=1.0, label="error locus, t >= end of move")
    ax.set_xlabel("radial [mm]")
    ax.set_ylabel("circumferential [mm]")
    ax.set_zlabel("normal [mm]")
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.legend(fontsize=8)
    ax.set_title("Positioning error on the note surface")
    fig.tight_layout()
    return fig


def plot_von_mises(time: FloatArray, stresses: dict[str, FloatArray], *, move_time: float, yield_stress: float | None = None) -> Any:
    """Maximum von Mises stress over each link vs time, MPa. ``stresses``: name -> (n_t,) Pa."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 5))
    for name, values in stresses.items():
        ax.plot(time, values / 1e6, label=name)
    ax.axvline(move_time, color="0.5", lw=0.8, ls=":", label=f"end of move {move_time:g} s")
    if yield_stress is not None:
        ax.axhline(yield_stress / 1e6, color="k", lw=0.8, ls="--", label=f"yield {yield_stress / 1e6:.0f} MPa")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("max von Mises stress over the link [MPa]")
    ax.set_title("Von Mises stress per link (flexible model)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def animate_arm(
    path: Path,
    time: FloatArray,
    joint_points: FloatArray,
    note_centres: FloatArray,
    pan_centre: FloatArray,
    rim_radius: float,
    *,
    flexible_points: FloatArray | None = None,
    n_frames: int = 40,
    fps: int = 10,
    dpi: int = 100,
    flexible_label: str = "flexible arm",
) -> Path:
    """Write an animated GIF of the arm and return its path.

    ``joint_points``: (n_t, n + 1, 3) m, the D-H frame origins (shoulder ... tool tip) of the
    rigid arm; ``flexible_points`` the same points of the flexible model, optional. The pan, the
    axes and the legend are drawn once; each frame only redraws the arm lines and the tip trace
    (`flexdyn.post.animate.blit_frames`: 41 frames took ~10 s with a full redraw per frame).
    """
    from flexdyn.post.animate import blit_frames, write_gif

    plt = _pyplot()
    fig = plt.figure(figsize=(6.5, 5.5), dpi=dpi)
    ax = fig.add_subplot(projection="3d")
    phi = np.linspace(0, 2 * np.pi, 100)
    rim = pan_centre + rim_radius * np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    ax.plot(rim[:, 0] * MM, rim[:, 1] * MM, rim[:, 2] * MM, color="0.4", lw=1, label="pan rim")
    ax.scatter(note_centres[:, 0] * MM, note_centres[:, 1] * MM, note_centres[:, 2] * MM, s=6, color="0.5", label="note centres")
    tip = joint_points[:, -1, :] * MM
    idx = np.unique(np.linspace(0, len(time) - 1, n_frames).round().astype(int))
    (arm_line,) = ax.plot([], [], [], "-o", color="tab:blue", lw=2.5, ms=4, label="rigid arm")
    (trace,) = ax.plot([], [], [], color="tab:blue", lw=0.8, alpha=0.6, label="rigid tip path")
    moving = [arm_line, trace]
    flex_line = None
    if flexible_points is not None:
        (flex_line,) = ax.plot([], [], [], "-", color="tab:red", lw=1.2, label=flexible_label)
        moving.append(flex_line)
    everything = np.vstack([joint_points.reshape(-1, 3), rim]) * MM
    lo, hi = everything.min(axis=0), everything.max(axis=0)
    span = (hi - lo).max() / 2
    mid = (hi + lo) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(mid[2] - span, mid[2] + span)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("percussion arm")

    def update(i: int) -> None:
        k = int(idx[i])
        pts = joint_points[k] * MM
        arm_line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        trace.set_data_3d(tip[: k + 1, 0], tip[: k + 1, 1], tip[: k + 1, 2])
        if flex_line is not None and flexible_points is not None:
            fp = flexible_points[k] * MM
            flex_line.set_data_3d(fp[:, 0], fp[:, 1], fp[:, 2])

    frames = blit_frames(fig, ax, moving, update, [f"t = {time[k]:.3f} s" for k in idx], dpi=dpi)
    plt.close(fig)
    return write_gif(frames, Path(path), frame_ms=int(round(1000 / fps)))

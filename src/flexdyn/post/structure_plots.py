"""Plots of frame structures: mode shapes and static deflections.

The functions take arrays already prepared by the caller (coordinates, element connectivity and a
scaled displacement of each node), draw them and return the figure; they compute nothing. With
no ``ax`` they create a figure on the Agg backend (3D axes for spatial models).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike


def _figure(dim: int, ax: Any) -> tuple[Any, Any]:
    if ax is not None:
        return ax.figure, ax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(6.4, 4.8), layout="constrained")
    new_ax = fig.add_subplot(projection="3d") if dim == 3 else fig.add_subplot()
    return fig, new_ax


def _segments(coords: np.ndarray, elements: np.ndarray) -> list[np.ndarray]:
    return [coords[[a, b]] for a, b in elements]


def plot_deformed_shape(
    coords: ArrayLike,
    elements: ArrayLike,
    displacement: ArrayLike,
    *,
    title: str,
    deformed_label: str,
    points: dict[str, int] | None = None,
    ax: Any = None,
) -> Any:
    """Undeformed (dashed) and deformed (solid) structure, coordinates in m.

    Parameters
    ----------
    coords
        Node coordinates, m, (n_nodes, 2) or (n_nodes, 3).
    elements
        Node pairs, (n_el, 2).
    displacement
        Displacement of each node as it should be drawn (already scaled), m, same shape as coords.
    title
        Figure title (say the scale factor there).
    deformed_label
        Legend entry of the deformed shape, e.g. ``"mode 1, 12.3 Hz (x250)"``.
    points
        Named points to mark: name -> node number.
    ax
        Existing axes to draw on.
    """
    xyz = np.asarray(coords, dtype=float)
    el = np.asarray(elements, dtype=int)
    moved = xyz + np.asarray(displacement, dtype=float)
    dim = xyz.shape[1]
    fig, ax = _figure(dim, ax)
    for k, (seg0, seg1) in enumerate(zip(_segments(xyz, el), _segments(moved, el))):
        ax.plot(*seg0.T, "--", color="0.6", lw=1.0, label="undeformed" if k == 0 else None)
        ax.plot(*seg1.T, "-", color="C0", lw=1.8, label=deformed_label if k == 0 else None)
    if points:
        for name, node in points.items():
            ax.plot(*xyz[node][:, None], "o", color="k", ms=3)
            ax.text(*xyz[node], f" {name}", fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if dim == 3:
        ax.set_zlabel("z [m]")
        span = np.ptp(np.vstack([xyz, moved]), axis=0).max() or 1.0
        centre = 0.5 * (np.vstack([xyz, moved]).max(axis=0) + np.vstack([xyz, moved]).min(axis=0))
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
            setter(c - span / 2, c + span / 2)
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return fig

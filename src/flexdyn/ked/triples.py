"""Turning DOF triples ``(u, v, theta)`` between global and body axes (`flexdyn.ked.corotation`).

The structure's coordinates come in triples, each carried by one body; in co-rotated
coordinates a triple's ``(u, v)`` is written in its body's axes, ``theta`` is unchanged.
These helpers turn stacks of vectors (or of matrix rows) elementwise, without forming the
3x3 blocks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["rotate_triples"]


def rotate_triples(v: FloatArray, angles: FloatArray, *, inverse: bool = False) -> FloatArray:
    """``R v`` (body -> global) or ``R^T v`` (``inverse``) of every DOF triple ``(u, v, theta)``
    along the last axis of ``v`` (..., 3 n_tr), ``angles`` (rad) broadcastable to (..., n_tr).
    Elementwise (no 3x3 blocks are formed)."""
    vb = v.reshape(*v.shape[:-1], -1, 3)
    c, s = np.cos(angles), np.sin(angles)
    if inverse:
        s = -s
    out = np.empty_like(vb)
    out[..., 0] = c * vb[..., 0] - s * vb[..., 1]
    out[..., 1] = s * vb[..., 0] + c * vb[..., 1]
    out[..., 2] = vb[..., 2]
    return out.reshape(v.shape)

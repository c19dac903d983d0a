"""Point masses and rigid bodies attached to nodes.

A rigid body of mass ``m`` and inertia ``J_c`` about its centre of mass, whose centre of mass
sits at ``offset`` from the node it is attached to, moves with the node: the velocity of its
centre of mass is ``v_c = v + omega x r``. Its kinetic energy ``1/2 (m v_c.v_c + omega.J_c omega)``
gives the nodal mass matrix ``B^T diag(m, J_c) B``.

Planar node DOFs ``[u v th]``: ``B = [[1, 0, -r_y], [0, 1, r_x], [0, 0, 1]]``.
Spatial node DOFs ``[ux uy uz rx ry rz]``: ``B = [[I, -[r]x], [0, I]]`` with ``[r]x`` the cross-
product matrix. With no offset the result is ``diag(m, m, J)`` and ``diag(m, m, m, J_c)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = ["node_mass_2d", "node_mass_3d", "check_inertia_tensor", "skew"]


def skew(r: ArrayLike) -> FloatArray:
    """Cross-product matrix ``[r]x`` with ``[r]x @ a = r x a``."""
    x, y, z = np.asarray(r, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def node_mass_2d(mass: float, inertia: float = 0.0, offset: ArrayLike = (0.0, 0.0)) -> FloatArray:
    """Mass matrix (3, 3) of a planar rigid body on node DOFs ``[u v th]``.

    Parameters
    ----------
    mass
        Mass, kg (>= 0).
    inertia
        Moment of inertia about the body's centre of mass, out of plane, kg m^2 (>= 0).
    offset
        Position of the centre of mass relative to the node, m, (2,).
    """
    if not (np.isfinite(mass) and mass >= 0):
        raise ValueError(f"mass {mass!r} kg must be non-negative")
    if not (np.isfinite(inertia) and inertia >= 0):
        raise ValueError(f"inertia {inertia!r} kg m^2 must be non-negative")
    rx, ry = np.asarray(offset, dtype=float)
    B = np.array([[1.0, 0.0, -ry], [0.0, 1.0, rx], [0.0, 0.0, 1.0]])
    return B.T @ np.diag([mass, mass, inertia]) @ B


def check_inertia_tensor(inertia: ArrayLike, *, rtol: float = 1e-9) -> FloatArray:
    """Validate a 3x3 inertia tensor (kg m^2) and return it as an array.

    Rules: finite, symmetric, positive semidefinite, and the principal moments obey the triangle
    inequality ``J1 + J2 >= J3`` that every physical body satisfies.

    Raises
    ------
    ValueError
        With the rule broken and the offending values.
    """
    J = np.asarray(inertia, dtype=float)
    if J.shape == (3,):
        J = np.diag(J)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise ValueError(f"inertia must be 3 principal moments or a 3x3 tensor in kg m^2, got {J.tolist()}")
    scale = max(float(np.abs(J).max()), 1e-300)
    if np.abs(J - J.T).max() > rtol * scale:
        raise ValueError(f"inertia tensor {J.tolist()} kg m^2 must be symmetric")
    principal = np.sort(np.linalg.eigvalsh(0.5 * (J + J.T)))
    if principal[0] < -rtol * scale:
        raise ValueError(f"inertia tensor has a negative principal moment {principal[0]:g} kg m^2")
    if principal[0] + principal[1] < principal[2] * (1 - 1e-9) - rtol * scale:
        raise ValueError(
            f"principal moments {principal.tolist()} kg m^2 break the triangle inequality J1 + J2 >= J3 "
            "(no physical body has them)"
        )
    return 0.5 * (J + J.T)


def node_mass_3d(mass: float, inertia: ArrayLike = (0.0, 0.0, 0.0), offset: ArrayLike = (0.0, 0.0, 0.0)) -> FloatArray:
    """Mass matrix (6, 6) of a spatial rigid body on node DOFs ``[ux uy uz rx ry rz]``.

    Parameters
    ----------
    mass
        Mass, kg (>= 0).
    inertia
        Inertia about the body's centre of mass in global axes, kg m^2: three principal moments
        along the global axes, or a 3x3 tensor.
    offset
        Position of the centre of mass relative to the node, m, (3,).
    """
    if not (np.isfinite(mass) and mass >= 0):
        raise ValueError(f"mass {mass!r} kg must be non-negative")
    J = check_inertia_tensor(inertia)
    B = np.eye(6)
    B[:3, 3:] = -skew(offset)
    D = np.zeros((6, 6))
    D[:3, :3] = mass * np.eye(3)
    D[3:, 3:] = J
    return B.T @ D @ B

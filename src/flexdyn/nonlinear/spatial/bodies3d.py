"""Inertia of the spatial model: beam mass, rigid bodies and point masses at nodes.

In the velocity coordinates ``[xdot (global), W (body frame)]`` of a node the mass matrix is
constant:

- beams: consistent translational mass of the linear interpolation,
  ``rho A L0 / 6 [[2 I, I], [I, 2 I]]`` per element, and lumped rotary inertia
  ``L0/2 diag(rho J, rho Iy, rho Iz)`` at each end node, in the section frame;
- a rigid body (node at its centre of mass): ``diag(m I, J_body)``;
- a point mass at a node: ``m I`` on the translations and an isotropic rotary inertia ``J I``.

The rotational inertia of each node (body frame) also gives the gyroscopic force ``W x (J W)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["beam_mass", "add_node_inertia"]


def beam_mass(n_nodes: int, conn: IntArray, L0: FloatArray, rho: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mass matrix (6 n_nodes, 6 n_nodes) and node rotary inertias (n_nodes, 3, 3) of the beams.

    Parameters
    ----------
    conn
        Element end nodes, (n_el, 2).
    L0
        Element lengths, m.
    rho
        Per element ``[rho A (kg/m), rho J, rho Iy, rho Iz (kg m)]``, (n_el, 4).
    """
    n_tan = 6 * n_nodes
    M = np.zeros((n_tan, n_tan))
    J = np.zeros((n_nodes, 3, 3))
    eye = np.eye(3)
    for e in range(len(L0)):
        a, b = int(conn[e, 0]), int(conn[e, 1])
        mt = rho[e, 0] * L0[e] / 6.0
        ia, ib = slice(6 * a, 6 * a + 3), slice(6 * b, 6 * b + 3)
        M[ia, ia] += 2 * mt * eye
        M[ib, ib] += 2 * mt * eye
        M[ia, ib] += mt * eye
        M[ib, ia] += mt * eye
        Jl = 0.5 * L0[e] * np.diag(rho[e, 1:4])
        J[a] += Jl
        J[b] += Jl
    for n in range(n_nodes):
        r = slice(6 * n + 3, 6 * n + 6)
        M[r, r] += J[n]
    return M, J


def add_node_inertia(M: FloatArray, J: FloatArray, node: int, mass: float, inertia: FloatArray) -> None:
    """Add a mass (kg) and a body-frame rotary inertia (3, 3) kg m^2 at ``node`` (in place)."""
    t = slice(6 * node, 6 * node + 3)
    r = slice(6 * node + 3, 6 * node + 6)
    M[t, t] += mass * np.eye(3)
    M[r, r] += inertia
    J[node] += inertia

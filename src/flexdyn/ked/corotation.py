"""Co-rotated elastic coordinates for the KED segments (issue 11).

The instantaneous structure (`flexdyn.ked.structure`) writes the elastic displacements ``z`` in
global axes. Frozen over a segment, a fast-turning member's matrices then belong to the
orientation it had at the hold time; at the next segment they are turned by the member's
rotation ``d theta`` over the segment, so a pure bending state is seen by the new matrices as
bending plus an axial strain of order ``d theta`` times the deflection. The axial modes are
some 100x stiffer than the bending ones (their periods far shorter than a segment), and the
energy fed into them at every segment does not come back in phase: with every mode kept the
recursion grows without bound (issue 11: 78.7 m on a four-bar whose true deflection is 2 mm).

Writing each DOF triple ``(u, v, theta)`` in the frame of the body that carries it,
``z = R(t) z_c`` with ``R`` the block-diagonal rotation by each body's angle, makes a member's
mass and stiffness *constant* (its body-frame matrices ``K0``, ``M0``): bending stays bending
from one segment to the next and only the couplings between bodies (pins, sliders, cylinders,
whose directions turn) change with the motion. ``R`` is orthogonal, so ``R^T M R``,
``R^T K R`` keep their spectra and ``R^T T`` stays an orthonormal constraint basis.

KED's preparation assembles the co-rotated structure in body axes from the start
(`flexdyn.ked.structure.InstantaneousStructure.stacked_states` with ``frame="co-rotated"``:
the members' ``K0`` and the one mass matrix as they are, only rows and vectors turned);
`rotate_stack` turns a global stack (the formula it replaced: the tests compare the two).

What this neglects, like the global-axes form: the Coriolis and transport terms of the moving
frame (``2 Omega x z_c'``, ``Omega' x z_c``); the centrifugal term ``-Omega^2 z_c`` is added
by `flexdyn.ked.geometric` with the geometric stiffness.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from flexdyn.ked.structure import InstantaneousStructure, StackedStates, StructureState
from flexdyn.ked.triples import rotate_triples

FloatArray = NDArray[np.float64]

__all__ = ["triple_bodies", "triple_angles", "rotate_states", "rotate_stack", "rotate_triples", "turn_matrices", "to_global"]


def triple_bodies(structure: InstantaneousStructure) -> NDArray[np.int64]:
    """Body index owning each DOF triple ``(u, v, theta)``, shape (n_dof // 3,)."""
    return structure.triple_bodies()


def triple_angles(structure: InstantaneousStructure, q: FloatArray) -> FloatArray:
    """Angle of each DOF triple's body at configurations ``q`` (n_s, 3 n_bodies): (n_s, n_triples) rad."""
    return structure.triple_angles(q)


@numba.njit(cache=True, nogil=True)
def _rows_to_body_axes(A: FloatArray, c: FloatArray, s: FloatArray, out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out[k] = R_k^T A[k]`` for a stack (n_s, n, m): each DOF triple's rows ``(u, v)`` turned
    by minus its body's angle (``c``, ``s`` (n_s, n_tr)); the products and sums of the
    elementwise numpy form, in one pass without copies."""
    n_s, n, m = A.shape
    for k in range(n_s):
        for I in range(n // 3):
            ci, si = c[k, I], s[k, I]
            r0 = 3 * I
            for j in range(m):
                x0, x1 = A[k, r0, j], A[k, r0 + 1, j]
                out[k, r0, j] = ci * x0 + si * x1
                out[k, r0 + 1, j] = -si * x0 + ci * x1
                out[k, r0 + 2, j] = A[k, r0 + 2, j]


def _to_body_axes(A: FloatArray, c: FloatArray, s: FloatArray) -> FloatArray:
    """``R^T A`` of a stack (n_s, n, m) (`_rows_to_body_axes`)."""
    out = np.empty_like(A)
    _rows_to_body_axes(np.ascontiguousarray(A, dtype=np.float64), np.ascontiguousarray(c), np.ascontiguousarray(s), out)
    return out


@numba.njit(cache=True, nogil=True)
def _turn_symmetric(A: FloatArray, c: FloatArray, s: FloatArray, out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out[k] = sym(R_k^T A[k] R_k)`` for a stack of (n, n) matrices, ``R_k`` block-diagonal of
    each DOF triple's rotation ``[[c, -s, 0], [s, c, 0], [0, 0, 1]]`` (``c``, ``s`` (n_s, n_tr)),
    ``sym(X) = (X + X^T) / 2``: one pass per matrix instead of two turned copies and a transpose."""
    n_s, n = A.shape[0], A.shape[1]
    nt = n // 3
    tmp = np.empty((n, n))
    for k in range(n_s):
        a = A[k]
        # rows: R^T from the left
        for I in range(nt):
            ci, si = c[k, I], s[k, I]
            r0, r1 = 3 * I, 3 * I + 1
            for j in range(n):
                x0, x1 = a[r0, j], a[r1, j]
                tmp[r0, j] = ci * x0 + si * x1
                tmp[r1, j] = -si * x0 + ci * x1
                tmp[r0 + 2, j] = a[r0 + 2, j]
        # columns: R from the right
        o = out[k]
        for J in range(nt):
            cj, sj = c[k, J], s[k, J]
            q0, q1 = 3 * J, 3 * J + 1
            for i in range(n):
                x0, x1 = tmp[i, q0], tmp[i, q1]
                o[i, q0] = cj * x0 + sj * x1
                o[i, q1] = -sj * x0 + cj * x1
                o[i, q0 + 2] = tmp[i, q0 + 2]
        for i in range(n):
            for j in range(i + 1, n):
                m = 0.5 * (o[i, j] + o[j, i])
                o[i, j] = m
                o[j, i] = m


def _turned(A: FloatArray, c: FloatArray, s: FloatArray) -> FloatArray:
    """``sym(R^T A R)`` of a stack (n_s, n, n), compiled (`_turn_symmetric`)."""
    out = np.empty_like(A)
    _turn_symmetric(np.ascontiguousarray(A, dtype=np.float64), np.ascontiguousarray(c), np.ascontiguousarray(s), out)
    return out


def rotate_states(structure: InstantaneousStructure, states: list[StructureState], q: FloatArray) -> list[StructureState]:
    """The states in co-rotated coordinates ``z_c = R^T z`` (``q`` (n_s, 3 n_bodies) at the states),
    all instants at once (``R^T A R`` of the block-diagonal rotations, elementwise)."""
    C = np.stack([st.C for st in states if st.C is not None]) if states[0].C is not None else None
    stack = StackedStates(
        M=np.stack([st.M for st in states]), K=np.stack([st.K for st in states]), T=np.stack([st.T for st in states]),
        P=np.stack([st.P for st in states]), P_gravity=np.stack([st.P_gravity for st in states]),
        P_external=np.stack([st.P_external for st in states]),
        cylinder_stiffness=np.stack([st.cylinder_stiffness for st in states]), labels=[st.label for st in states], C=C,
    )
    return rotate_stack(structure, stack, q).as_list()


def turn_matrices(structure: InstantaneousStructure, A: FloatArray, q: FloatArray) -> FloatArray:
    """``sym(R^T A R)`` of a stack of (n_dof, n_dof) matrices at configurations ``q`` (as `rotate_stack` turns M, K, C)."""
    ang = triple_angles(structure, q)
    return _turned(A, np.cos(ang), np.sin(ang))


def rotate_stack(structure: InstantaneousStructure, stack: StackedStates, q: FloatArray) -> StackedStates:
    """`rotate_states` of stacked states."""
    ang = triple_angles(structure, q)
    c, s = np.cos(ang), np.sin(ang)

    def back(v: FloatArray) -> FloatArray:  # R^T v, stacked
        return rotate_triples(v, ang, inverse=True)

    return StackedStates(
        M=_turned(np.broadcast_to(stack.M, stack.K.shape), c, s), K=_turned(stack.K, c, s), T=_to_body_axes(stack.T, c, s),
        P=back(stack.P), P_gravity=back(stack.P_gravity), P_external=back(stack.P_external),
        cylinder_stiffness=stack.cylinder_stiffness, labels=stack.labels, C=None if stack.C is None else _turned(stack.C, c, s),
    )


def to_global(structure: InstantaneousStructure, q: FloatArray, z_c: FloatArray) -> FloatArray:
    """Global elastic displacements ``R(q) z_c`` from co-rotated ones, both (n_t, n_dof)."""
    return rotate_triples(z_c, triple_angles(structure, q))


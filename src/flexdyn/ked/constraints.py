"""Constraint matrices of the instantaneous structure and their null spaces, batched over time.

The constraints ``C z = 0`` are eliminated, ``z = T y``, with ``T`` an orthonormal basis of the
null space of ``C`` (QR or SVD of ``C^T``, stacked over the instants: for these small dense structures
much faster than the sparse slave/master elimination of `flexdyn.fem.assembly.constraint_map`;
the basis need not be the same from one instant to the next, because the integrators carry the
state in the full coordinates).
"""

from __future__ import annotations

from typing import Protocol

import numba
import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import SolverError
from flexdyn.ked.attachments import axial_rows

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["Joints", "block_index", "constraint_rows", "null_space_bases", "null_space_stack", "scatter_add", "unheld_dofs"]


class Joints(Protocol):
    """Attachment indices of the constraints (`flexdyn.ked.structure.InstantaneousStructure`
    holds them): pins (``pin_b = -1``: to the ground), sliders with their guide normals, driven
    pins (``motor_b = -1``: to the ground) and rigid cylinders (base and rod ends)."""

    pin_a: IntArray
    pin_b: IntArray
    slider_att: IntArray
    slider_normal: FloatArray
    motor_a: IntArray
    motor_b: IntArray
    cyl_rigid_base: IntArray
    cyl_rigid_rod: IntArray


def constraint_rows(joints: Joints, pos: FloatArray, G: FloatArray, host: IntArray, n: int) -> FloatArray:
    """The constraint matrices ``C`` (n_s, n_rows, n) of ``C z = 0`` for stacked attachment
    positions (n_s, k, 2), ``G`` (n_s, k, 3, 3) and hosts (k, 3) over ``n`` DOFs: pins (2 rows
    each: the translations of the point on both bodies agree, or vanish on the ground), sliders
    (across the guide; the rotation), driven pins (the relative rotation), rigid cylinders
    (length), in that order."""
    ns = len(pos)
    pieces: list[tuple[IntArray, IntArray, FloatArray]] = []  # (row, col, values (ns, m))
    row0 = 0

    def put(rows: IntArray, hosts: IntArray, values: FloatArray) -> None:
        ok = hosts >= 0
        pieces.append((np.broadcast_to(rows[:, None], hosts.shape)[ok], hosts[ok], values[:, ok]))

    npin = len(joints.pin_a)
    if npin:
        put(row0 + np.arange(2 * npin), np.repeat(host[joints.pin_a], 2, axis=0), G[:, joints.pin_a, :2, :].reshape(ns, 2 * npin, 3))
        has_b = joints.pin_b >= 0
        if np.any(has_b):
            bsel = joints.pin_b[has_b]
            rb = (row0 + 2 * np.flatnonzero(has_b)[:, None] + np.arange(2)).ravel()
            put(rb, np.repeat(host[bsel], 2, axis=0), -G[:, bsel, :2, :].reshape(ns, -1, 3))
        row0 += 2 * npin
    nsl = len(joints.slider_att)
    if nsl:
        Gs = G[:, joints.slider_att]
        put(row0 + 2 * np.arange(nsl), host[joints.slider_att], np.einsum("ki,skij->skj", joints.slider_normal, Gs[:, :, :2, :]))
        put(row0 + 2 * np.arange(nsl) + 1, host[joints.slider_att], Gs[:, :, 2, :])
        row0 += 2 * nsl
    nm = len(joints.motor_a)
    if nm:
        put(row0 + np.arange(nm), host[joints.motor_a], G[:, joints.motor_a, 2, :])
        has_b = joints.motor_b >= 0
        if np.any(has_b):
            bsel = joints.motor_b[has_b]
            put(row0 + np.flatnonzero(has_b), host[bsel], -G[:, bsel, 2, :])
        row0 += nm
    nc = len(joints.cyl_rigid_base)
    if nc:
        B, hosts, _ = axial_rows(pos, G, host, joints.cyl_rigid_base, joints.cyl_rigid_rod)
        put(row0 + np.arange(nc), hosts, B)
        row0 += nc
    C = np.zeros((ns, row0 * n))
    if row0:
        flat = np.concatenate([r * n + c_ for r, c_, _ in pieces])
        vals = np.concatenate([v for _, _, v in pieces], axis=1)
        scatter_add(C, flat, vals)
    return C.reshape(ns, row0, n)


def null_space_bases(C: FloatArray, n: int, times: FloatArray, name: str) -> list[FloatArray]:
    """`null_space_stack`, one basis per instant."""
    return list(null_space_stack(C, n, times, name))


def null_space_stack(C: FloatArray, n: int, times: FloatArray, name: str) -> FloatArray:
    """Orthonormal bases ``T`` (n_s, n, n - rank) of the null spaces of the stacked ``C`` (n_s, rows, n),
    by SVD of ``C^T``, rank decided at 1e-10 of the largest singular value. The rank must be the
    same at every instant and leave a free DOF, else the configuration is singular (SolverError
    at the first offending time).

    The joints touch few DOFs (17 of the forging structure's 57): a DOF whose column of ``C`` is
    zero at every instant is free, its unit vector in every null space (`unheld_dofs`: they are
    T's first columns, in that order; the solves use it). So only the touched
    columns are factored (the other columns are zero: the same singular values), and ``T`` is
    those unit vectors plus the touched columns' null space embedded; any orthonormal basis of
    the null space serves (the integrators carry the state in the full coordinates, and every
    output is invariant to the basis within it). The touched columns' null space is the
    Householder QR's (`_householder_null_spaces`) where the full rank of every instant's rows is
    certain by a bound at the SVD's threshold; otherwise (a redundant joint, a near-singular
    configuration) the SVD's, with its rank decision."""
    ns = len(C)
    if C.shape[1] == 0:
        return np.broadcast_to(np.eye(n), (ns, n, n)).copy()
    free = unheld_dofs(C)
    touched = np.setdiff1d(np.arange(n), free)
    r0 = 0
    sub = np.zeros((ns, len(touched), 0))
    if len(touched):
        Ct = np.ascontiguousarray(C[:, :, touched])
        m = C.shape[1]
        if m < len(touched):  # Householder QR of the touched columns' C^T, where its full rank is certain
            sub = np.empty((ns, len(touched), len(touched) - m))
            certain = np.empty(ns, dtype=np.bool_)
            _householder_null_spaces(Ct, sub, certain)
            r0 = m
        if m >= len(touched) or not bool(np.all(certain)):  # rank deficient or too near it to be sure: the SVD decides
            U, S, _ = np.linalg.svd(np.transpose(Ct, (0, 2, 1)), full_matrices=True)
            ranks = np.sum(S > 1e-10 * S[:, :1], axis=1)
            if np.any(ranks != ranks[0]) or ranks[0] >= n:
                bad = int(np.flatnonzero(ranks != ranks[0])[0]) if np.any(ranks != ranks[0]) else 0
                raise SolverError(
                    f"instantaneous structure of '{name}': the constraints change rank "
                    f"({int(ranks[0])} -> {int(ranks[bad])}) or leave no free DOF: a singular configuration",
                    time=float(times[bad]),
                )
            r0 = int(ranks[0])
            sub = U[:, :, r0:]
    T = np.zeros((ns, n, n - r0))
    T[:, free, np.arange(len(free))] = 1.0
    T[:, touched, len(free):] = sub
    return T


def unheld_dofs(C: FloatArray) -> IntArray:
    """The DOFs no row of the stacked ``C`` (n_s, rows, n) touches at any instant, ascending:
    `null_space_stack` makes their unit vectors the first columns of every ``T``, in this order."""
    return np.flatnonzero(~np.any(C != 0, axis=(0, 1)))


@numba.njit(cache=True, nogil=True)
def _householder_null_spaces(C: FloatArray, T: FloatArray, certain: NDArray[np.bool_]) -> None:  # pragma: no cover (compiled)
    """For each ``C[k]`` (m, n), m < n: ``T[k]`` (n, n - m) the last columns of the complete ``Q``
    of the Householder QR ``C[k]^T = Q R``, an orthonormal basis of the null space of ``C[k]``
    if its rank is m; ``certain[k]``: that rank is m beyond doubt, ``1 / ||R^-1||_F > 1e-10 ||R||_F``
    (``sigma_min >= 1 / ||R^-1||_F`` and ``sigma_max <= ||R||_F``, the singular values of ``C^T``
    those of ``R``: so the SVD's rule, ``sigma_min > 1e-10 sigma_max``, holds too)."""
    ns, m, n = C.shape
    r = n - m
    A = np.empty((n, m))
    tau = np.empty(m)
    w = np.empty(r)
    Rinv = np.zeros((m, m))
    for k in range(ns):
        for i in range(n):
            for j in range(m):
                A[i, j] = C[k, j, i]
        for j in range(m):  # reflector j: H = I - tau v v^T, v = (1, A[j+1:, j]), zeroes A[j+1:, j]
            alpha = A[j, j]
            xn = 0.0
            for i in range(j + 1, n):
                xn += A[i, j] * A[i, j]
            if xn == 0.0:
                tau[j] = 0.0
                continue
            beta = -np.copysign(np.sqrt(alpha * alpha + xn), alpha)
            tau[j] = (beta - alpha) / beta
            scale = 1.0 / (alpha - beta)
            for i in range(j + 1, n):
                A[i, j] *= scale
            A[j, j] = beta
            for c in range(j + 1, m):
                s = A[j, c]
                for i in range(j + 1, n):
                    s += A[i, j] * A[i, c]
                s *= tau[j]
                A[j, c] -= s
                for i in range(j + 1, n):
                    A[i, c] -= s * A[i, j]
        Tk = T[k]  # Q [0; I] = H_0 ... H_{m-1} [0; I]
        for i in range(n):
            for c in range(r):
                Tk[i, c] = 0.0
        for c in range(r):
            Tk[m + c, c] = 1.0
        for j in range(m - 1, -1, -1):
            if tau[j] == 0.0:
                continue
            for c in range(r):
                w[c] = Tk[j, c]
            for i in range(j + 1, n):
                for c in range(r):
                    w[c] += A[i, j] * Tk[i, c]
            for c in range(r):
                w[c] *= tau[j]
                Tk[j, c] -= w[c]
            for i in range(j + 1, n):
                for c in range(r):
                    Tk[i, c] -= A[i, j] * w[c]
        norm_r = 0.0
        for i in range(m):
            for j in range(i, m):
                norm_r += A[i, j] * A[i, j]
        norm_inv = 0.0
        ok = True
        for j in range(m):  # column j of R^-1, back substitution
            if A[j, j] == 0.0:
                ok = False
                break
            for i in range(j, -1, -1):
                s = 1.0 if i == j else 0.0
                for l in range(i + 1, j + 1):
                    s -= A[i, l] * Rinv[l, j]
                Rinv[i, j] = s / A[i, i]
                norm_inv += Rinv[i, j] * Rinv[i, j]
        certain[k] = ok and np.isfinite(norm_inv) and 1.0 / np.sqrt(norm_inv) > 1e-10 * np.sqrt(norm_r)


def block_index(hosts: IntArray, n: int) -> tuple[IntArray, NDArray[np.bool_]]:
    """Flat indices ``i * n + j`` of the (m x m) blocks over host DOFs (k, m), and their validity."""
    ii = hosts[:, :, None]
    jj = hosts[:, None, :]
    flat = ii * n + jj
    valid = (ii >= 0) & (jj >= 0)
    return flat, valid


def scatter_add(target: FloatArray, flat: IntArray, values: FloatArray) -> None:
    """``target[:, flat] += values`` with repeated indices summed; target (n_s, N), values (n_s, m)."""
    if flat.size == 0:
        return
    uniq, inverse = np.unique(flat, return_inverse=True)
    summed = np.zeros((target.shape[0], len(uniq)))
    np.add.at(summed.T, inverse, values.T)
    target[:, uniq] += summed


"""Newmark integration of the same piecewise-constant KED equations, as a cross-check.

Within a segment, ``substeps`` equal steps ``h`` of the Newmark family

    z_{j+1}  = z_j + h z'_j + h^2 ((1/2 - beta) a_j + beta a_{j+1})
    z'_{j+1} = z'_j + h ((1 - gamma) a_j + gamma a_{j+1})
    M a_{j+1} + C z'_{j+1} + K z_{j+1} = P

are taken; the default ``beta = 1/4, gamma = 1/2`` (average acceleration, the trapezoidal rule)
is unconditionally stable, second-order accurate, and conserves the energy
``z'^T M z' / 2 + z^T K z / 2 - P^T z`` of an undamped system with constant matrices exactly (up
to round-off), at the price of a period elongation of ``(omega h)^2 / 12``. At each segment start
the acceleration is recomputed from ``M a = P - C z' - K z`` with the new matrices, since the
piecewise-constant equations make it jump there while ``z`` and ``z'`` stay continuous.

Damping: ``damping_ratio`` zeta builds the modal damping matrix of all modes,
``C = (M phi) diag(2 zeta omega) (M phi)^T``, from a full eigen-solution of each changed
segment, so that the modal and Newmark solvers integrate the same equations.

Output between the step nodes is interpolated: cubic Hermite in ``z`` from ``z, z'`` at the two
nodes (error O(h^4), below the method's O(h^2)), linear in ``z'`` and ``a``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError
from flexdyn.ked.base import KedSolver
from flexdyn.ked.linalg import dense, factorize, modes
from flexdyn.ked.system import Matrix, SegmentMatrices, same_segment_matrices

FloatArray = NDArray[np.float64]

__all__ = ["Newmark"]


class Newmark(KedSolver):
    """Newmark-beta on the piecewise-constant KED equations.

    Options
    -------
    substeps : int
        Newmark steps per segment (``h = dt / substeps``).
    beta, gamma : float
        Newmark coefficients (default 1/4, 1/2: average acceleration).
    damping_ratio : float
        Modal damping ratio applied to every mode, ``0 <= zeta < 1``.
    n_frequencies : int
        Number of natural frequencies to report per segment (0: none; computing them costs an
        eigen-solution per changed segment).
    """

    name: ClassVar[str] = "newmark"
    option_defaults: ClassVar[dict[str, Any]] = {
        "substeps": 1,
        "beta": 0.25,
        "gamma": 0.5,
        "damping_ratio": 0.0,
        "n_frequencies": 0,
    }

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        o = self.options
        problems = []
        if not isinstance(o["substeps"], (int, np.integer)) or o["substeps"] < 1:
            problems.append(f"KED newmark: substeps = {o['substeps']!r} must be a positive integer")
        if not (0.0 < float(o["beta"]) <= 0.5 and 0.0 < float(o["gamma"]) <= 1.0):
            problems.append(f"KED newmark: beta = {o['beta']!r} must lie in (0, 1/2], gamma = {o['gamma']!r} in (0, 1]")
        zeta = float(o["damping_ratio"])
        if not 0.0 <= zeta < 1.0:
            problems.append(f"KED newmark: damping_ratio = {zeta!r} must lie in [0, 1)")
        if not isinstance(o["n_frequencies"], (int, np.integer)) or o["n_frequencies"] < 0:
            problems.append(f"KED newmark: n_frequencies = {o['n_frequencies']!r} must be a non-negative integer")
        if problems:
            raise ModelError(problems)
        self.n_freq = int(o["n_frequencies"])
        self._M: Matrix | None = None
        self._K: Matrix | None = None
        self._T: Matrix | None = None
        self._h = -1.0

    def _start(self, mats: SegmentMatrices, z0: FloatArray, zdot0: FloatArray) -> None:
        if self.n_freq > mats.n_reduced:
            raise ModelError(f"KED newmark: n_frequencies = {self.n_freq} exceeds the {mats.n_reduced} independent DOFs")
        self._q = z0.copy()
        self._v = zdot0.copy()

    def _segment(
        self, k: int, mats: SegmentMatrices, dt: float, taus: FloatArray, P_end: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        beta, gamma = float(self.options["beta"]), float(self.options["gamma"])
        zeta = float(self.options["damping_ratio"])
        n_sub = int(self.options["substeps"])
        h = dt / n_sub
        where = mats.label or f"segment {k}"
        changed = self._M is None or not same_segment_matrices(mats, self._M, self._K, self._T)
        if changed:
            Mr, Kr, T = mats.reduced()
            self._Mr, self._Kr, self._Td = Mr, Kr, T
            if zeta > 0.0 or self.n_freq > 0:
                n_eig = len(Mr) if zeta > 0.0 else self.n_freq
                omega, phi = modes(Mr, Kr, n_eig, where=where)
                self.stats.eigensolves += 1
                self._omega = omega[: self.n_freq]
                if zeta > 0.0:
                    mphi = Mr @ phi
                    self._C: FloatArray | None = (mphi * (2.0 * zeta * omega)) @ mphi.T
                else:
                    self._C = None
            else:
                self._omega = np.zeros(0)
                self._C = None
            self._solve_M = factorize(Mr, name="M" if T is None else "reduced mass T^T M T", where=where)
            self.stats.factorizations += 1
            if T is None:
                self._y, self._yv = self._q, self._v
            else:
                # mass-weighted projection of the state onto the new admissible displacements
                Mfull = dense(mats.M)
                self._y = self._solve_M(T.T @ (Mfull @ self._q))
                self._yv = self._solve_M(T.T @ (Mfull @ self._v))
        if abs(h - self._h) <= 1e-10 * h:
            # same step up to round-off of the time grid: reuse the factorisation, and step with
            # exactly the h it was built for (the segment then ends within 1e-10 dt of t_k+1)
            h = self._h
        if changed or h != self._h:
            S = self._Mr + beta * h * h * self._Kr
            if self._C is not None:
                S = S + gamma * h * self._C
            self._solve_S: Callable[[FloatArray], FloatArray] = factorize(S, name="Newmark matrix M + gamma h C + beta h^2 K", where=where)
            self.stats.factorizations += 1
            self._h = h
        self._M, self._K, self._T = mats.M, mats.K, mats.T
        K, C, T = self._Kr, self._C, self._Td
        P = mats.P if T is None else T.T @ mats.P
        P_e = None if P_end is None else (P_end if T is None else T.T @ P_end)

        r = len(K)
        Q = np.empty((n_sub + 1, r))
        Vn = np.empty_like(Q)
        An = np.empty_like(Q)
        q, v = self._y, self._yv
        rhs = P - K @ q
        if C is not None:
            rhs = rhs - C @ v
        a = self._solve_M(rhs)
        Q[0], Vn[0], An[0] = q, v, a
        c1, c2 = (0.5 - beta) * h * h, (1.0 - gamma) * h
        for j in range(n_sub):
            q_pred = q + h * v + c1 * a
            v_pred = v + c2 * a
            P_j = P if P_e is None else P + (P_e - P) * ((j + 1) / n_sub)
            rhs = P_j - K @ q_pred
            if C is not None:
                rhs = rhs - C @ v_pred
            a = self._solve_S(rhs)
            q = q_pred + beta * h * h * a
            v = v_pred + gamma * h * a
            Q[j + 1], Vn[j + 1], An[j + 1] = q, v, a
        self._y, self._yv = q, v
        self._q = q if T is None else T @ q
        self._v = v if T is None else T @ v
        self.stats.steps += n_sub

        if len(taus) == 0:
            empty = np.zeros((0, mats.n_dof))
            return empty, empty, empty, self._omega
        j = np.clip((taus / h).astype(int), 0, n_sub - 1)
        s = np.clip(taus / h - j, 0.0, 1.0)[:, None]
        h00 = (1 + 2 * s) * (1 - s) ** 2
        h10 = s * (1 - s) ** 2
        h01 = s * s * (3 - 2 * s)
        h11 = s * s * (s - 1)
        zs = h00 * Q[j] + h10 * h * Vn[j] + h01 * Q[j + 1] + h11 * h * Vn[j + 1]
        vs = (1 - s) * Vn[j] + s * Vn[j + 1]
        acc = (1 - s) * An[j] + s * An[j + 1]
        if T is not None:
            zs, vs, acc = zs @ T.T, vs @ T.T, acc @ T.T
        return zs, vs, acc, self._omega

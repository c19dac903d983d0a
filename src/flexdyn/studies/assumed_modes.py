"""An independent "analytical" model of a single flexible link on a hub: assumed modes.

Written separately from the finite-element engine (it imports nothing from
`flexdyn.nonlinear` or `flexdyn.fem`), so that the two can check each other.

Model
-----
An Euler-Bernoulli link of length L (bending stiffness EI, mass per length rhoA, rotary inertia
per length rhoI) is clamped to a hub turning by theta about a fixed axis, with a point mass m_t
at its tip and a hub inertia J_h. The transverse deflection in the hub (rotating) frame is
w(x, t) = sum_i phi_i(x) q_i(t), with the clamped-free modes phi_i of the link *with its tip
mass*, normalised to unit modal mass (int rhoA phi_i phi_j dx + m_t phi_i(L) phi_j(L) = delta_ij).

The kinetic energy, to second order in w and including the axial foreshortening
u_f(x) = 1/2 int_0^x w'^2 of the deflected link, is

    T = 1/2 J(q) thetadot^2 + thetadot b^T qdot + 1/2 qdot^T qdot,
    J(q) = J0 + q^T (I - Kg) q,   J0 = J_h + rhoA L^3/3 + rhoI L + m_t L^2,
    b_i = int rhoA x phi_i dx + m_t L phi_i(L),
    Kg_ij = int phi_i' phi_j' [rhoA (L^2 - x^2)/2 + m_t L] dx       (centrifugal stiffening),

and V = 1/2 q^T diag(omega_i^2) q. Lagrange's equations:

    qddot + b thetaddot + [diag(omega^2) - thetadot^2 (I - Kg)] q = 0
    J(q) thetaddot + b^T qddot + 2 thetadot q^T (I - Kg) qdot = tau(t)

either with the hub torque tau(t) given (theta free), or with theta(t) prescribed (then only the
first equation). Dropping Kg gives the classical *linear floating-frame model without geometric
stiffening*, which diverges once thetadot exceeds the first frequency (Simo & Vu-Quoc 1986;
Kane, Ryan & Banerjee 1987).

Section forces at x: M = EI w''(x), V = -EI w'''(x), and the axial force from the centrifugal
load N = thetadot^2 [rhoA (L^2 - x^2)/2 + m_t L].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from flexdyn.errors import ModelError, SolverError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class FlexibleLink:
    """A uniform link clamped to a hub (SI).

    length (m), EI (N m^2), rhoA (kg/m), rhoI (kg m, rotary inertia per length, enters only the
    hub inertia), tip_mass (kg), hub_inertia (kg m^2).
    """

    length: float
    EI: float
    rhoA: float
    rhoI: float = 0.0
    tip_mass: float = 0.0
    hub_inertia: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        for key in ("length", "EI", "rhoA"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                problems.append(f"flexible link: {key} = {v!r} must be positive")
        for key in ("rhoI", "tip_mass", "hub_inertia"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0):
                problems.append(f"flexible link: {key} = {v!r} must be non-negative")
        if problems:
            raise ModelError(problems)

    @property
    def rigid_hub_inertia(self) -> float:
        """J0 = J_h + rhoA L^3/3 + rhoI L + m_t L^2, kg m^2."""
        L = self.length
        return self.hub_inertia + self.rhoA * L**3 / 3.0 + self.rhoI * L + self.tip_mass * L**2


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeSet:
    """Clamped-free modes with tip mass: ``beta`` (1/m), ``omega`` (rad/s) and shape coefficients.

    phi_i(x) = A_i [cosh(b x) - cos(b x)] + B_i [sinh(b x) - sin(b x)], b = beta_i.
    """

    link: FlexibleLink
    beta: FloatArray
    A: FloatArray
    B: FloatArray
    omega: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "omega", self.beta**2 * math.sqrt(self.link.EI / self.link.rhoA))

    def shape(self, x: FloatArray | float, derivative: int = 0) -> FloatArray:
        """phi_i^(k)(x) for every mode, shape (n_x, n_modes) (x in m)."""
        xa = np.atleast_1d(np.asarray(x, dtype=float))[:, None]
        b = self.beta[None, :]
        bx = b * xa
        ch, sh, c, s = np.cosh(bx), np.sinh(bx), np.cos(bx), np.sin(bx)
        # derivatives of (cosh - cos) and (sinh - sin), cycling with period 4
        u = [ch - c, sh + s, ch + c, sh - s]
        v = [sh - s, ch - c, sh + s, ch + c]
        k = derivative % 4
        return np.asarray(b**derivative * (self.A[None, :] * u[k] + self.B[None, :] * v[k]), dtype=float)


def _tip_conditions(bL: float, mu: float) -> FloatArray:
    """2x2 matrix of [phi''(L), phi'''(L) + mu (bL)^... ] conditions for unit A, B (dimensionless)."""
    ch, sh, c, s = math.cosh(bL), math.sinh(bL), math.cos(bL), math.sin(bL)
    # phi''(L)/b^2 = A (ch + c) + B (sh + s) = 0
    # phi'''(L)/b^3 = -(m_t b / rhoA) phi(L): A (sh - s) + B (ch + c) + mu bL [A (ch - c) + B (sh - s)] = 0
    return np.array([[ch + c, sh + s], [sh - s + mu * bL * (ch - c), ch + c + mu * bL * (sh - s)]])


def clamped_free_modes(link: FlexibleLink, n_modes: int) -> ModeSet:
    """The first ``n_modes`` bending modes of the link clamped at x = 0 with the tip mass at x = L.

    Roots of det = 0 (the classical frequency equation
    1 + cos(bL) cosh(bL) + mu bL [cos(bL) sinh(bL) - sin(bL) cosh(bL)] = 0, mu = m_t/(rhoA L)),
    bracketed on a fine grid and refined with Brent's method; shapes normalised to unit modal
    mass including the tip mass.
    """
    if not (isinstance(n_modes, int) and n_modes >= 1):
        raise ModelError(f"assumed modes: n_modes = {n_modes!r} must be an integer >= 1")
    L = link.length
    mu = link.tip_mass / (link.rhoA * L)

    def det(bL: float | FloatArray) -> FloatArray:
        # determinant of the 2x2 tip conditions, scaled by 1/(cosh^2 (1 + mu bL)) to stay O(1)
        ch, sh, c, s = np.cosh(bL), np.sinh(bL), np.cos(bL), np.sin(bL)
        a11, a12 = ch + c, sh + s
        a21, a22 = sh - s + mu * bL * (ch - c), ch + c + mu * bL * (sh - s)
        return np.asarray((a11 * a22 - a12 * a21) / (ch**2 * (1.0 + mu * bL)), dtype=float)

    roots: list[float] = []
    grid = np.linspace(0.05, 4.0 * (n_modes + 1), 4000 * (n_modes + 1))
    vals = det(grid)
    sign_change = np.nonzero((vals[:-1] == 0.0) | (vals[:-1] * vals[1:] < 0))[0]
    for i in sign_change[:n_modes]:
        roots.append(brentq(lambda z: float(det(z)), grid[i], grid[i + 1], xtol=1e-14))
    if len(roots) < n_modes:
        raise SolverError(f"assumed modes: found only {len(roots)} of {n_modes} roots of the frequency equation")
    bLs = np.asarray(roots)
    A = np.empty(n_modes)
    B = np.empty(n_modes)
    for i, bL in enumerate(bLs):
        mat = _tip_conditions(float(bL), mu)
        # null vector of the first row: A (ch + c) + B (sh + s) = 0
        A[i], B[i] = mat[0, 1], -mat[0, 0]
    modes = ModeSet(link=link, beta=bLs / L, A=A, B=B)
    x, w = _quadrature(L)
    phi = modes.shape(x)
    phiL = modes.shape(L)[0]
    mass = link.rhoA * (phi * w[:, None]).T @ phi + link.tip_mass * np.outer(phiL, phiL)
    scale = 1.0 / np.sqrt(np.diag(mass))
    return ModeSet(link=link, beta=modes.beta, A=A * scale, B=B * scale)


@lru_cache(maxsize=4)
def _gauss_legendre(n: int) -> tuple[FloatArray, FloatArray]:
    xg, wg = np.polynomial.legendre.leggauss(n)
    return xg, wg


def _quadrature(L: float, n: int = 200) -> tuple[FloatArray, FloatArray]:
    """Gauss-Legendre points and weights on [0, L]; 200 points integrate the products of the
    first ~10 mode shapes (and their derivatives) to round-off."""
    xg, wg = _gauss_legendre(n)
    return 0.5 * L * (xg + 1.0), 0.5 * L * wg


@dataclass(frozen=True, slots=True, kw_only=True)
class ModalMatrices:
    """Modal mass (identity up to round-off), stiffness diag(omega^2), coupling b, stiffening Kg."""

    mass: FloatArray
    stiffness: FloatArray
    b: FloatArray
    Kg: FloatArray
    J0: float


def modal_matrices(modes: ModeSet) -> ModalMatrices:
    """Integrals of the assumed-modes model (Gauss-Legendre, 200 points)."""
    link = modes.link
    L = link.length
    x, w = _quadrature(L)
    phi = modes.shape(x)
    dphi = modes.shape(x, 1)
    phiL = modes.shape(L)[0]
    mass = link.rhoA * (phi * w[:, None]).T @ phi + link.tip_mass * np.outer(phiL, phiL)
    b = link.rhoA * (phi * (w * x)[:, None]).sum(axis=0) + link.tip_mass * L * phiL
    tension_per_omega2 = link.rhoA * (L**2 - x**2) / 2.0 + link.tip_mass * L
    Kg = (dphi * (w * tension_per_omega2)[:, None]).T @ dphi
    return ModalMatrices(mass=mass, stiffness=np.diag(modes.omega**2), b=b, Kg=Kg, J0=link.rigid_hub_inertia)


@dataclass(frozen=True, slots=True, kw_only=True)
class AssumedModesSolution:
    """Time histories: theta (rad), omega (rad/s), alpha (rad/s^2), q (n_t, n_modes), qdot."""

    modes: ModeSet
    time: FloatArray
    theta: FloatArray
    omega: FloatArray
    alpha: FloatArray
    q: FloatArray
    qdot: FloatArray
    n_function_evaluations: int

    def deflection(self, x: float, derivative: int = 0) -> FloatArray:
        """w^(k)(x, t) in the hub frame, (n_t,) (m, 1, 1/m, 1/m^2)."""
        return self.q @ self.modes.shape(x, derivative)[0]

    def section_forces(self, x: float) -> FloatArray:
        """[N, V, M] at x (N, N, N m), (n_t, 3): centrifugal axial force, V = -EI w''', M = EI w''."""
        link = self.modes.link
        N = self.omega**2 * (link.rhoA * (link.length**2 - x**2) / 2.0 + link.tip_mass * link.length)
        return np.column_stack((N, -link.EI * self.deflection(x, 3), link.EI * self.deflection(x, 2)))


def simulate_torque_driven(
    link: FlexibleLink,
    torque: Callable[[float], float],
    *,
    t_end: float,
    t_eval: Sequence[float] | FloatArray,
    n_modes: int = 3,
    stiffening: bool = True,
    rtol: float = 1e-8,
    atol: float = 1e-10,
) -> AssumedModesSolution:
    """Hub driven by the torque ``torque(t)`` (N m), starting at rest, undeformed."""
    modes = clamped_free_modes(link, n_modes)
    mm = modal_matrices(modes)
    n = n_modes
    Kg = mm.Kg if stiffening else np.zeros((n, n))
    S = mm.mass - Kg  # multiplies thetadot^2 (centrifugal softening minus stiffening)
    K = mm.stiffness
    b = mm.b

    # the modal mass is the identity (unit-mass normalisation), so the coupled accelerations
    # follow from the Schur complement of [[J(q), b^T], [b, I]]:
    # alpha = (tau - 2 w q^T S qd + b^T (K - w^2 S) q) / (J(q) - b^T b), qdd = -b alpha - (K - w^2 S) q
    bb = float(b @ b)

    def rhs(t: float, y: FloatArray) -> FloatArray:
        q, w, qd = y[1:1 + n], y[1 + n], y[2 + n:]
        Sq = S @ q
        Kq = K @ q - (w * w) * Sq
        alpha = (torque(t) - 2.0 * w * (Sq @ qd) + b @ Kq) / (mm.J0 + q @ Sq - bb)
        out = np.empty(2 * n + 2)
        out[0] = w
        out[1:1 + n] = qd
        out[1 + n] = alpha
        out[2 + n:] = -b * alpha - Kq
        return out

    y0 = np.zeros(2 * n + 2)
    # state layout: [theta, q (n), thetadot, qdot (n)]
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", t_eval=np.asarray(t_eval), rtol=rtol, atol=atol)
    if not sol.success:
        raise SolverError(f"assumed modes (torque driven): {sol.message}", time=float(sol.t[-1]) if len(sol.t) else 0.0)
    Y = sol.y.T
    alpha = np.array([rhs(t, y)[1 + n] for t, y in zip(sol.t, Y)])
    return AssumedModesSolution(
        modes=modes, time=sol.t, theta=Y[:, 0], omega=Y[:, 1 + n], alpha=alpha, q=Y[:, 1:1 + n], qdot=Y[:, 2 + n:],
        n_function_evaluations=int(sol.nfev),
    )


def simulate_prescribed(
    link: FlexibleLink,
    hub: Callable[[float], tuple[float, float, float]],
    *,
    t_end: float,
    t_eval: Sequence[float] | FloatArray,
    n_modes: int = 3,
    stiffening: bool = True,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    divergence_limit: float | None = None,
) -> AssumedModesSolution:
    """Hub angle prescribed: ``hub(t) -> (theta, thetadot, thetaddot)`` (rad, rad/s, rad/s^2).

    ``stiffening=False`` is the linear floating-frame model without geometric stiffening. With
    ``divergence_limit`` (modal amplitude, m kg^0.5) the integration stops once any |q_i|
    exceeds it; the solution then ends early.
    """
    modes = clamped_free_modes(link, n_modes)
    mm = modal_matrices(modes)
    n = n_modes
    Kg = mm.Kg if stiffening else np.zeros((n, n))
    S = mm.mass - Kg
    if np.abs(mm.mass - np.eye(n)).max() > 1e-8:
        raise SolverError(f"assumed modes: modal mass deviates from identity by {np.abs(mm.mass - np.eye(n)).max():.2e}")

    def rhs(t: float, y: FloatArray) -> FloatArray:
        q, qd = y[:n], y[n:]
        _, w, a = hub(t)
        qdd = -(mm.stiffness - w * w * S) @ q - mm.b * a
        return np.concatenate((qd, qdd))

    events = None
    if divergence_limit is not None:
        limit = float(divergence_limit)

        def diverged(t: float, y: FloatArray) -> float:
            return limit - float(np.abs(y[:n]).max())

        diverged.terminal = True  # type: ignore[attr-defined]
        events = [diverged]
    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(2 * n), method="DOP853", t_eval=np.asarray(t_eval), rtol=rtol,
                    atol=atol, events=events)
    if not sol.success:
        raise SolverError(f"assumed modes (prescribed hub): {sol.message}", time=float(sol.t[-1]) if len(sol.t) else 0.0)
    if len(sol.t) == 0:
        raise SolverError("assumed modes (prescribed hub): diverged before the first output time", time=0.0)
    hubs = np.array([hub(t) for t in sol.t])
    return AssumedModesSolution(
        modes=modes, time=sol.t, theta=hubs[:, 0], omega=hubs[:, 1], alpha=hubs[:, 2], q=sol.y[:n].T, qdot=sol.y[n:].T,
        n_function_evaluations=int(sol.nfev),
    )


def section_von_mises(points: Sequence[object], A: float, I: float, forces: FloatArray) -> FloatArray:
    """Maximum von Mises stress (Pa) over planar stress points (objects with y, c_Vy), (n_t,).

    sigma = N/A - M y/I, tau = c_Vy V, von Mises = sqrt(sigma^2 + 3 tau^2) (formulas of
    flexdyn.model.sections, restated here so this model stays independent).
    """
    y = np.array([p.y for p in points])  # type: ignore[attr-defined]
    cV = np.array([p.c_Vy for p in points])  # type: ignore[attr-defined]
    sigma = forces[:, 0:1] / A - forces[:, 2:3] * y[None, :] / I
    tau = forces[:, 1:2] * cV[None, :]
    return np.asarray(np.sqrt(sigma**2 + 3.0 * tau**2).max(axis=1), dtype=float)

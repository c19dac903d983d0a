"""Lie-group generalized-alpha for the spatial engine (Arnold & Bruls 2007; Bruls, Cardona &
Arnold 2012), index-3 constraints scaled, modified Newton with step halving.

Equations (`System3D`): ``r = M vdot + f(q, v, t) + G(q)^T lam = 0``, ``g(q, t) = 0`` with a
constant ``M`` in the velocity coordinates ``v = [xdot, W]``. One step ``h`` from ``n`` to
``n + 1``::

    (1 - alpha_m) a_{n+1} + alpha_m a_n = (1 - alpha_f) vdot_{n+1} + alpha_f vdot_n
    v_{n+1} = v_n + h (1 - gamma) a_n + h gamma a_{n+1}
    q_{n+1} = q_n o exp(h v_n + h^2 (1/2 - beta) a_n + h^2 beta a_{n+1})

(rotations are composed, never added). Coefficients from the spectral radius ``rho_inf``
(Chung & Hulbert): ``alpha_m = (2 rho - 1)/(rho + 1)``, ``alpha_f = rho/(rho + 1)``,
``gamma = 1/2 + alpha_f - alpha_m``, ``beta = (gamma + 1/2)^2 / 4``: second order, with
high-frequency dissipation set by ``rho_inf`` (1: none).

Newton on ``(vdot_{n+1}, lam_{n+1})`` with the iteration matrix ``[[S, G^T], [G T, 0]]``,
``S = M + gamma' C + beta' K T`` (``T`` the tangent operator of the step's increment, so that
convergence stays quadratic when the nodes turn by ``h |W|`` per step), ``gamma' = h gamma c``, ``beta' = h^2 beta c``,
``c = (1 - alpha_f)/(1 - alpha_m)``; the constraint rows are divided by ``beta'`` (Bottasso,
Bauchau & Cardona 2007) so the matrix stays well conditioned for small ``h``. The matrix is
factorised (sparse LU, SuperLU: the matrix is banded along the beams, and this avoids
multithreaded dense BLAS on small matrices) and reused over the iterations and up to
``reuse_steps`` steps (modified Newton; refreshed as soon as the contraction is poor). A step that fails is retried as two half steps, at most ``max_halvings``
times; then a `SolverError` names the time, the step, the residual and the node/element or joint
row with the largest residual.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from flexdyn.errors import SolverError
from flexdyn.progress import progress_bar
from flexdyn.nonlinear.integrator import GeneralizedAlpha, Trajectory
from flexdyn.results import SolverStats

FloatArray = NDArray[np.float64]

# refresh the iteration matrix when an iteration reduces the increment by less than this factor
CONTRACTION_LIMIT = 0.05

__all__ = ["Trajectory3D", "integrate_system", "consistent_accelerations"]


# the 2D integrator's trajectory type serves both engines
Trajectory3D = Trajectory


@dataclass(slots=True)
class _State:
    t: float
    q: Any
    v: FloatArray
    vdot: FloatArray
    a: FloatArray
    lam: FloatArray
    h_prev: float = 0.0
    vdot_prev: FloatArray | None = None
    lam_prev: FloatArray | None = None


@dataclass(slots=True)
class _Cache:
    """A factorised iteration matrix, its step size and age (steps)."""

    reuse_steps: int
    lambda_tol: float = 1e-4
    lu: Any = None
    h: float = 0.0
    age: int = 0


class _NewtonFailure(Exception):
    def __init__(self, reason: str, residual: float, index: int) -> None:
        self.reason = reason
        self.residual = residual
        self.index = index


def consistent_accelerations(system: Any, q: Any, v: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
    """``(vdot, lam)`` solving ``M vdot + G^T lam = -f``, ``G vdot = -(d^2 g/dt^2)|_{vdot=0}``."""
    n, m = system.n_tan, system.n_con
    zero = np.zeros(n)
    r, g, G, _, _ = system.evaluate(q, v, zero, np.zeros(m), t, tangent=False)
    if m == 0:
        return np.linalg.solve(system.mass, -r), np.zeros(0)
    A = np.zeros((n + m, n + m))
    A[:n, :n] = system.mass
    A[:n, n:] = G.T
    A[n:, :n] = G
    rhs = np.concatenate((-r, system.constraint_acceleration_rhs(q, v, t)))
    try:
        sol = spla.splu(sp.csc_matrix(A)).solve(rhs)
        if not np.all(np.isfinite(sol)):
            raise RuntimeError("non-finite")
    except RuntimeError:  # redundant constraints: the minimum-norm least-squares solution
        sol = np.linalg.lstsq(A, rhs, rcond=None)[0]
    return sol[:n], sol[n:]


def integrate_system(
    system: Any,
    *,
    t_end: float,
    dt: float,
    rho_inf: float = 0.9,
    t0: float = 0.0,
    initial_state: tuple[Any, FloatArray] | None = None,
    newton_tol: float = 1e-8,
    lambda_tol: float = 1e-4,
    max_iterations: int = 20,
    max_halvings: int = 8,
    output_every: int = 1,
    reuse_steps: int = 4,
    callback: Callable[[float, Any, FloatArray], None] | None = None,
    progress: bool = False,
) -> Trajectory3D:
    """Integrate ``system`` from ``t0`` to ``t_end`` (s) with the nominal step ``dt`` (s).

    Parameters
    ----------
    initial_state
        ``(q0, v0)``; default: the reference configuration at rest. ``v0`` must satisfy the
        velocity constraints (e.g. `System3D.rigid_motion_velocity`).
    newton_tol
        Newton stops when every configuration increment ``beta' |d vdot|`` is below
        ``newton_tol`` times the DOF's scale (the longest beam for translations, 1 rad).
    lambda_tol
        ... and every multiplier increment below ``lambda_tol`` times the largest multiplier (the
        index-3 multipliers, read as joint torques, converge more slowly than the configuration;
        1e-4 changes the percussion arm's torques by ~1e-5 relative against 1e-6).
    output_every
        Record every n-th nominal step (and the first and last).
    reuse_steps
        Keep a factorised iteration matrix for up to this many steps of the same size
        (refreshed earlier when Newton contracts poorly). 1 = refresh every step.
    progress
        Show a tqdm progress bar on stderr (hidden when stderr is not a terminal).

    Raises
    ------
    SolverError
        When a step fails even after ``max_halvings`` halvings.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"time step dt = {dt!r} s must be positive")
    if not (math.isfinite(t_end) and t_end > t0):
        raise ValueError(f"end time t_end = {t_end!r} s must exceed the start time {t0!r} s")
    if not (isinstance(output_every, int) and output_every >= 1):
        raise ValueError(f"output_every = {output_every!r} must be an integer >= 1")
    ga = GeneralizedAlpha(rho_inf=rho_inf)
    cache = _Cache(reuse_steps=max(1, int(reuse_steps)), lambda_tol=lambda_tol)
    wall0 = _time.perf_counter()
    stats = SolverStats()
    q0, v0 = initial_state if initial_state is not None else system.initial_state()
    vdot0, lam0 = consistent_accelerations(system, q0, np.asarray(v0, dtype=float), t0)
    state = _State(t=t0, q=q0, v=np.array(v0, dtype=float), vdot=vdot0, a=vdot0.copy(), lam=lam0)
    n_steps = int(math.ceil((t_end - t0) / dt - 1e-9))
    times, qs, vs, vds, lams = [t0], [state.q], [state.v], [state.vdot], [state.lam]
    with progress_bar(n_steps, "nonlinear 3D", enabled=progress) as advance:
        for k in range(1, n_steps + 1):
            t_next = t_end if k == n_steps else t0 + k * dt
            state = _advance(system, ga, state, t_next, newton_tol, max_iterations, max_halvings, stats, k, 0, cache)
            if callback is not None:
                callback(state.t, state.q, state.v)
            if k % output_every == 0 or k == n_steps:
                times.append(state.t)
                qs.append(state.q)
                vs.append(state.v)
                vds.append(state.vdot)
                lams.append(state.lam)
            advance()
    stats.wall_time_s = _time.perf_counter() - wall0
    stats.message = f"{stats.steps} steps, {stats.newton_iterations} Newton iterations"
    return Trajectory3D(
        time=np.asarray(times), q=qs, v=np.asarray(vs), vdot=np.asarray(vds),
        lam=np.asarray(lams).reshape(len(times), -1), stats=stats,
    )


def _advance(
    system: Any, ga: GeneralizedAlpha, state: _State, t_next: float, tol: float, max_it: int,
    max_halvings: int, stats: SolverStats, step: int, depth: int, cache: _Cache,
) -> _State:
    try:
        return _step(system, ga, state, t_next, tol, max_it, stats, cache)
    except _NewtonFailure as failure:
        if depth >= max_halvings:
            n = system.n_tan
            i = failure.index
            where = system.describe_dof(i) if i < n else system.describe_constraint(i - n)
            raise SolverError(
                f"Newton did not converge ({failure.reason}) with step {t_next - state.t:.3g} s after {depth} halvings",
                time=t_next, step=step, residual=failure.residual, where=(where,),
            ) from None
        t_mid = 0.5 * (state.t + t_next)
        cache.lu = None
        half = _advance(system, ga, state, t_mid, tol, max_it, max_halvings, stats, step, depth + 1, cache)
        return _advance(system, ga, half, t_next, tol, max_it, max_halvings, stats, step, depth + 1, cache)


def _step(
    system: Any, ga: GeneralizedAlpha, s: _State, t1: float, tol: float, max_it: int, stats: SolverStats,
    cache: _Cache,
) -> _State:
    h = t1 - s.t
    am, af, gam, bet = ga.alpha_m, ga.alpha_f, ga.gamma, ga.beta
    n, m = system.n_tan, system.n_con
    c = (1.0 - af) / (1.0 - am)
    gp = h * gam * c
    bp = h * h * bet * c
    M = system.mass
    scale = system.dof_scale
    if s.vdot_prev is not None and s.lam_prev is not None and s.h_prev > 0:
        # linear extrapolation of the accelerations and multipliers from the last two steps
        ratio = h / s.h_prev
        vdot1 = s.vdot + ratio * (s.vdot - s.vdot_prev)
        lam = s.lam + ratio * (s.lam - s.lam_prev)
    else:
        vdot1 = s.vdot.copy()
        lam = s.lam.copy()
    a_base = (af * s.vdot - am * s.a) / (1.0 - am)
    v_base = s.v + h * (1.0 - gam) * s.a
    dq_base = h * s.v + h * h * (0.5 - bet) * s.a
    if cache.lu is not None and (abs(cache.h - h) > 1e-12 * h or cache.age >= cache.reuse_steps):
        cache.lu = None
    lu = cache.lu
    prev_err = math.inf
    last_res = math.nan
    rhs = np.zeros(n + m)
    for it in range(max_it):
        a1 = a_base + c * vdot1
        dq = dq_base + h * h * bet * a1
        q1 = system.integrate(s.q, dq)
        v1 = v_base + h * gam * a1
        need_tangent = lu is None
        r, g, G, K, C = system.evaluate(q1, v1, vdot1, lam, t1, tangent=need_tangent)
        stats.newton_iterations += 1
        rhs[:n] = -r
        rhs[n:] = -g / bp
        last_res = float(np.linalg.norm(rhs[:n]) + np.linalg.norm(g))
        if not math.isfinite(last_res):
            bad = np.flatnonzero(~np.isfinite(rhs))
            raise _NewtonFailure("non-finite residual", math.inf, int(bad[0]) if bad.size else 0)
        if need_tangent:
            assert K is not None and C is not None
            A = np.zeros((n + m, n + m))
            # K and G act on configuration changes; dq enters through the tangent operator T(dq)
            A[:n, :n] = M + gp * C + bp * system.times_tangent_operator(K, dq)
            A[:n, n:] = G.T
            A[n:, :n] = system.times_tangent_operator(G, dq)
            try:
                lu = spla.splu(sp.csc_matrix(A))
            except (ValueError, RuntimeError):
                raise _NewtonFailure("singular iteration matrix", last_res, int(np.argmax(np.abs(rhs)))) from None
            stats.factorizations += 1
            cache.lu, cache.h, cache.age = lu, h, 0
        sol = lu.solve(rhs)
        vdot1 = vdot1 + sol[:n]
        lam = lam + sol[n:]
        err = float(np.max(np.abs(sol[:n]) * bp / scale)) if n else 0.0
        if m:
            # the multipliers converge more slowly than the configuration in the index-3 form:
            # their increment must also be small, relative to the largest multiplier (scaled so
            # that err <= tol means |d lam| <= lambda_tol max|lam|)
            lam_err = float(np.max(np.abs(sol[n:])) / max(float(np.max(np.abs(lam))), 1e-300))
            err = max(err, lam_err * tol / cache.lambda_tol)
        if not math.isfinite(err):
            raise _NewtonFailure("non-finite increment", last_res, int(np.argmax(np.abs(rhs))))
        if err <= tol:
            a1 = a_base + c * vdot1
            q1 = system.integrate(s.q, dq_base + h * h * bet * a1)
            v1 = v_base + h * gam * a1
            stats.steps += 1
            cache.age += 1
            if it >= 4:
                cache.lu = None  # slow convergence: a fresh tangent for the next step
            return _State(t=t1, q=q1, v=v1, vdot=vdot1, a=a1, lam=lam, h_prev=h, vdot_prev=s.vdot, lam_prev=s.lam)
        if it >= 1 and err > CONTRACTION_LIMIT * prev_err:
            lu = cache.lu = None  # poor contraction: refresh the tangent
        prev_err = err
    raise _NewtonFailure(f"{max_it} iterations, last scaled increment {prev_err:.2e}", last_res,
                         int(np.argmax(np.abs(rhs))))

"""Generalized-alpha for constrained, stiff second-order systems (index 3, scaled): the one
integrator of both nonlinear engines (planar `System2D` and spatial `System3D`).

The discretised system is

    M vdot + f(q, v, t) + G(q)^T lam = 0,      g(q, t) = 0

with constant mass ``M`` in the tangent coordinates. The scheme is the one of Arnold & Bruls
(2007), in its Lie-group form (Bruls, Cardona & Arnold 2012) so that 3D rotations are updated by
composition, never by addition:

    q_{n+1} = q_n o exp(h dq_n),  dq_n = v_n + h (1/2 - beta) a_n + h beta a_{n+1}
    v_{n+1} = v_n + h (1 - gamma) a_n + h gamma a_{n+1}
    (1 - alpha_m) a_{n+1} + alpha_m a_n = (1 - alpha_f) vdot_{n+1} + alpha_f vdot_n

with Chung-Hulbert parameters from the spectral radius at infinity ``rho_inf``:
alpha_m = (2 rho - 1)/(rho + 1), alpha_f = rho/(rho + 1), gamma = 1/2 + alpha_f - alpha_m,
beta = (gamma + 1/2)^2 / 4. Second-order accurate; high frequencies damped to rho_inf.

Newton on the unknown accelerations ``vdot_u`` and the multipliers, with the iteration matrix

    [ M + gamma' C + beta' K T ,  G^T ]        gamma' = h gamma c, beta' = h^2 beta c,
    [ G T                      ,  0   ]        c = (1 - alpha_f)/(1 - alpha_m)

(``T`` the tangent operator of the step's increment, the identity in 2D: convergence stays
quadratic when the nodes turn by ``h |W|`` per step) and the constraint rows divided by
``beta'`` (Bottasso, Bauchau & Cardona 2007), so the matrix stays well conditioned as h -> 0.
The matrix is factorised (dense LAPACK LU up to `DENSE_LIMIT` unknowns, sparse SuperLU above:
the matrix is banded along the beams; a problem may assemble and factorise it itself,
`StepProblem.factor_iteration_matrix`: the spatial engine's fixed band pattern) and reused over
the iterations and up to ``reuse_steps`` steps of the same size (modified Newton), refreshed as soon as an iteration contracts by less
than `CONTRACTION_LIMIT`, after a slow step, and before any retry. A step whose Newton
iteration fails is retried as two half steps, down to ``max_halvings``; then a `SolverError`
names the time, step, residual and the element or joint of the largest residual.

The planar engine takes its steps in compiled batches (`BatchSteps`,
`flexdyn.nonlinear.stepper2d`: the same step in numba, band storage and a banded LU); a step
a batch cannot take comes back to `_step` here.

The engines differ only through `StepProblem`: which DOFs are unknown (2D eliminates supports
and prescribed angles, which ``impose`` sets; 3D keeps every DOF), how configurations are
composed (``integrate``) and the tangent operator. `simulate_problem` (2D) and
`flexdyn.nonlinear.spatial.integrator3d.integrate_system` (3D) wrap `integrate`.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dgetrf as _dgetrf
from scipy.linalg.lapack import dgetrs as _dgetrs
from threadpoolctl import threadpool_limits

from flexdyn.errors import SolverError
from flexdyn.progress import progress_bar
from flexdyn.results import SolverStats

FloatArray = NDArray[np.float64]

# refresh the iteration matrix when an iteration reduces the increment by less than this factor
CONTRACTION_LIMIT = 0.05
# a Newton increment moving the configuration by more than this many times its DOF scales (the
# model's size, 1 rad) is divergence, rejected at once: halving attempts that blew up used to go
# on to overflow in the residual (RuntimeWarnings) before being rejected
DIVERGENCE_LIMIT = 1e6
# a residual entry above this is treated as non-finite (its square would overflow)
RESIDUAL_LIMIT = 1e150
# largest iteration matrix factorised densely (LAPACK); above it SuperLU. Measured on the
# benchmark mechanisms: dense getrf + getrs beats splu below ~200 unknowns (no CSC conversion)
DENSE_LIMIT = 200
# planar engine: an iteration on an old matrix converges linearly, so it must bring the
# increment below this fraction of the tolerance. Accelerations are only loosely fixed by the
# (position-scaled) increment test, and errors left in them accumulate as spurious vibration:
# on the spin-up study (20 ms steps) a factor 1 raised the residual tip vibration after 15 s
# from 3.9e-4 L (full Newton) to 3.0e-3 L; 1e-3 gives 3.9e-4 L again. (The spatial engine
# keeps 1: its multiplier test bounds the iteration error instead.)
MODIFIED_TOL_FACTOR_2D = 1e-3


class MechanicalProblem(Protocol):
    """What `simulate_problem` needs from a planar discretised system (see `System2D`)."""

    n_tan: int  # size of the tangent (velocity) vector
    free: NDArray[np.int64]  # indices of the unknown tangent DOFs
    n_con: int  # number of Lagrange-multiplier constraint rows
    dof_scale: FloatArray  # (n_tan,) characteristic size of each DOF (m or rad)
    mass_free: FloatArray  # (n_free, n_free) constant mass matrix of the free DOFs

    def constraint_jacobian(self, q: Any) -> FloatArray: ...

    def initial_state(self) -> tuple[Any, FloatArray]: ...

    def integrate(self, q: Any, dq: FloatArray) -> Any: ...

    def impose(self, q: Any, v: FloatArray, vdot: FloatArray, t: float) -> None: ...

    def evaluate(
        self, q: Any, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float, *, tangent: bool
    ) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray | None]: ...

    def constraint_acceleration_rhs(self, q: Any, v: FloatArray, t: float) -> FloatArray: ...

    def describe_dof(self, i: int) -> str: ...

    def describe_constraint(self, k: int) -> str: ...


class StepProblem(Protocol):
    """The integrator's view of a discretised system (both engines).

    ``free`` are the unknown DOFs (of ``n_tan``); ``mass_u`` and ``scale_u`` their mass matrix
    and DOF scales; ``evaluate`` returns the residual ``r_u``, the constraint values ``g``, the
    constraint Jacobian ``G_u`` (on the unknowns) and, with ``tangent``, ``K_uu = dr/dq`` and
    ``C_uu = dr/dv`` (``C`` may be ``None``: no velocity dependence).
    """

    n_tan: int
    n_con: int
    free: NDArray[np.int64]
    mass_u: FloatArray
    mass_u_sparse: Any  # the same in scipy sparse form, where `evaluate` may return a sparse K
    scale_u: FloatArray

    def integrate(self, q: Any, dq: FloatArray) -> Any: ...

    def impose(self, q: Any, v: FloatArray, vdot: FloatArray, t: float) -> None: ...

    def evaluate(self, q: Any, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float, *, tangent: bool
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, FloatArray | None]: ...

    def tangent_map(self, A: FloatArray, dq: FloatArray) -> FloatArray: ...

    def constraint_acceleration_rhs(self, q: Any, v: FloatArray, t: float) -> FloatArray: ...

    def describe(self, i: int) -> str: ...

    # optional: ``factor_iteration_matrix(K, C, G, dq, bp, gp)`` returns a factorised iteration
    # matrix (an object with ``solve(b)``) from ``evaluate``'s tangents, raising ValueError when
    # singular; without it the integrator assembles the matrix above and factorises it itself


class BatchSteps(Protocol):
    """Takes many steps of `_step` at once (compiled): ``run(ga, state, times, record, newton,
    stats)`` returns the number of steps taken (fewer than ``len(times)`` when one failed, which
    `integrate` then takes itself), the new state and the (t, q, v, vdot, lam) of the steps
    flagged in ``record``."""

    def run(self, ga: GeneralizedAlpha, state: _State, times: FloatArray, record: NDArray[np.bool_],
            newton: NewtonSettings, stats: SolverStats) -> tuple[int, _State, list[tuple[float, Any, FloatArray, FloatArray, FloatArray]]]: ...


# steps per compiled batch (`BatchSteps`): its signal tables and recorded states stay small
BATCH_STEPS = 2000


@dataclass(frozen=True, slots=True, kw_only=True)
class GeneralizedAlpha:
    """Coefficients of the generalized-alpha scheme for a spectral radius ``rho_inf`` in [0, 1]."""

    rho_inf: float = 0.9
    alpha_m: float = field(init=False)
    alpha_f: float = field(init=False)
    gamma: float = field(init=False)
    beta: float = field(init=False)

    def __post_init__(self) -> None:
        r = self.rho_inf
        if not (math.isfinite(r) and 0.0 <= r <= 1.0):
            raise ValueError(f"generalized-alpha: rho_inf = {r!r} must lie in [0, 1]")
        am = (2.0 * r - 1.0) / (r + 1.0)
        af = r / (r + 1.0)
        g = 0.5 + af - am
        object.__setattr__(self, "alpha_m", am)
        object.__setattr__(self, "alpha_f", af)
        object.__setattr__(self, "gamma", g)
        object.__setattr__(self, "beta", 0.25 * (g + 0.5) ** 2)


@dataclass(slots=True, kw_only=True)
class Trajectory:
    """States at the output times: ``q`` (list of configurations), ``v``, ``vdot`` (n_t, n_tan), ``lam``."""

    time: FloatArray
    q: list[Any]
    v: FloatArray
    vdot: FloatArray
    lam: FloatArray
    stats: SolverStats


@dataclass(frozen=True, slots=True, kw_only=True)
class NewtonSettings:
    """Convergence and reuse settings of the Newton iteration in each step.

    ``tol``: every configuration increment ``beta' |d vdot|`` below ``tol`` times its DOF scale;
    ``lambda_tol``: and (if not ``None``) every multiplier increment below ``lambda_tol`` times
    the largest multiplier; ``min_iterations``: iterations taken at least; ``max_iterations``;
    ``reuse_steps``: steps one factorised iteration matrix may serve (1: refreshed every step);
    ``modified_tol_factor``: an iteration on an old matrix must reach ``modified_tol_factor * tol``;
    ``discard_poor``: an old matrix's poorly contracting increment is discarded and the step
    continues in full Newton (else it is kept and the tangent refreshed).
    """

    tol: float = 1e-8
    lambda_tol: float | None = None
    min_iterations: int = 1
    max_iterations: int = 12
    max_halvings: int = 8
    reuse_steps: int = 4
    modified_tol_factor: float = 1.0
    discard_poor: bool = False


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


class _Factor:
    """An LU factorisation of the iteration matrix: dense LAPACK for small, SuperLU for large."""

    def __init__(self, A: Any) -> None:
        self.dense = not sp.issparse(A) and A.shape[0] <= DENSE_LIMIT
        if self.dense:
            lu, piv, info = _dgetrf(A)
            if info != 0:
                raise ValueError("singular")
            self.lu, self.piv = lu, piv
        else:
            self.splu = spla.splu(A.tocsc() if sp.issparse(A) else sp.csc_matrix(A))

    def solve(self, b: FloatArray) -> FloatArray:
        if self.dense:
            x, _ = _dgetrs(self.lu, self.piv, b)
            return np.asarray(x)
        return np.asarray(self.splu.solve(b))


@dataclass(slots=True)
class _Cache:
    """A factorised iteration matrix, its step size and age (steps)."""

    lu: Any = None  # a `_Factor`, or the problem's own (`StepProblem.factor_iteration_matrix`)
    h: float = 0.0
    age: int = 0


class _NewtonFailure(Exception):
    def __init__(self, reason: str, residual: float, index: int) -> None:
        self.reason = reason
        self.residual = residual
        self.index = index


def solve_or_least_squares(A: FloatArray, b: FloatArray) -> FloatArray:
    """Solve ``A x = b``; for a singular ``A`` (massless DOFs, redundant constraints) the
    minimum-norm least-squares solution."""
    _, _, x, info = _dgesv(A, b)
    if info == 0 and np.all(np.isfinite(x)):
        return np.asarray(x)
    return np.asarray(np.linalg.lstsq(A, b, rcond=None)[0], dtype=np.float64)


def consistent_state(problem: StepProblem, t0: float, q0: Any, v0: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(vdot, lam)`` consistent with ``(q0, v0)``: ``M vdot + G^T lam = -f``, ``G vdot = -(d^2 g/dt^2)|_{vdot=0}``."""
    n_tan, m, free = problem.n_tan, problem.n_con, problem.free
    vdot = np.zeros(n_tan)
    lam = np.zeros(m)
    problem.impose(q0, v0, vdot, t0)
    r, _, G, _, _ = problem.evaluate(q0, v0, vdot, lam, t0, tangent=False)
    nu = len(free)
    if m:
        A = np.zeros((nu + m, nu + m))
        A[:nu, :nu] = problem.mass_u
        A[:nu, nu:] = G.T
        A[nu:, :nu] = G
        sol = solve_or_least_squares(A, np.concatenate((-r, problem.constraint_acceleration_rhs(q0, v0, t0))))
        vdot[free] = vdot[free] + sol[:nu]
        lam = sol[nu:]
    else:
        vdot[free] = vdot[free] + solve_or_least_squares(problem.mass_u, -r)
    return vdot, lam


def integrate(
    problem: StepProblem,
    *,
    t_end: float,
    dt: float,
    rho_inf: float = 0.9,
    t0: float = 0.0,
    initial_state: tuple[Any, FloatArray],
    newton: NewtonSettings = NewtonSettings(),
    output_every: int = 1,
    callback: Callable[[float, Any, FloatArray], None] | None = None,
    progress: bool = False,
    label: str = "nonlinear",
    batch_steps: BatchSteps | None = None,
) -> Trajectory:
    """Integrate ``problem`` from ``t0`` to ``t_end`` (s) with the nominal step ``dt`` (s),
    recording every ``output_every``-th step (and the first and last). ``batch_steps`` (without
    a ``callback``) takes the steps in compiled batches (`flexdyn.nonlinear.stepper2d`)."""
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"time step dt = {dt!r} s must be positive")
    if not (math.isfinite(t_end) and t_end > t0):
        raise ValueError(f"end time t_end = {t_end!r} s must exceed the start time {t0!r} s")
    if not (isinstance(output_every, int) and output_every >= 1):
        raise ValueError(f"output_every = {output_every!r} must be an integer >= 1")
    ga = GeneralizedAlpha(rho_inf=rho_inf)
    cache = _Cache()
    wall0 = _time.perf_counter()
    stats = SolverStats()
    q0, v0 = initial_state
    v0 = np.array(v0, dtype=float)
    vdot0, lam0 = consistent_state(problem, t0, q0, v0)
    state = _State(t=t0, q=q0, v=v0, vdot=vdot0, a=vdot0.copy(), lam=lam0)
    n_steps = int(math.ceil((t_end - t0) / dt - 1e-9))
    times, qs, vs, vds, lams = [t0], [state.q], [state.v], [state.vdot], [state.lam]
    # one BLAS thread: multithreaded LAPACK on these small matrices spins on a busy machine
    # (the percussion arm: 22 s CPU for 1.5 s of work with the default threads)
    batch = batch_steps if callback is None else None
    with threadpool_limits(1, "blas"), progress_bar(n_steps, label, enabled=progress) as advance:
        k = 1
        while k <= n_steps:
            if batch is not None:
                # a compiled batch of steps (`BatchSteps`); a step it cannot take is taken below
                ks = np.arange(k, min(n_steps, k + BATCH_STEPS - 1) + 1)
                t_batch = np.where(ks == n_steps, t_end, t0 + ks * dt)
                record = (ks % output_every == 0) | (ks == n_steps)
                done, state, recs = batch.run(ga, state, t_batch, record, newton, stats)
                for t_r, q_r, v_r, vd_r, lam_r in recs:
                    times.append(t_r)
                    qs.append(q_r)
                    vs.append(v_r)
                    vds.append(vd_r)
                    lams.append(lam_r)
                for _ in range(done):
                    advance()
                k += done
                cache.lu = None
                if done == len(ks):
                    continue
            if k > n_steps:
                break
            t_next = t_end if k == n_steps else t0 + k * dt
            state = _advance(problem, ga, state, t_next, newton, stats, k, 0, cache)
            if callback is not None:
                callback(state.t, state.q, state.v)
            if k % output_every == 0 or k == n_steps:
                times.append(state.t)
                qs.append(state.q)
                vs.append(state.v)
                vds.append(state.vdot)
                lams.append(state.lam)
            advance()
            k += 1
    stats.wall_time_s = _time.perf_counter() - wall0
    stats.message = f"{stats.steps} steps, {stats.newton_iterations} Newton iterations"
    return Trajectory(
        time=np.asarray(times), q=qs, v=np.asarray(vs), vdot=np.asarray(vds),
        lam=np.asarray(lams).reshape(len(times), -1), stats=stats,
    )


def _advance(
    problem: StepProblem, ga: GeneralizedAlpha, state: _State, t_next: float, newton: NewtonSettings,
    stats: SolverStats, step: int, depth: int, cache: _Cache,
) -> _State:
    try:
        return _step(problem, ga, state, t_next, newton, stats, cache)
    except _NewtonFailure as failure:
        if depth >= newton.max_halvings:
            raise SolverError(
                f"Newton did not converge ({failure.reason}) with step {t_next - state.t:.3g} s after {depth} halvings",
                time=t_next, step=step, residual=failure.residual, where=(problem.describe(failure.index),),
            ) from None
        t_mid = 0.5 * (state.t + t_next)
        cache.lu = None
        half = _advance(problem, ga, state, t_mid, newton, stats, step, depth + 1, cache)
        return _advance(problem, ga, half, t_next, newton, stats, step, depth + 1, cache)


def _step(
    problem: StepProblem, ga: GeneralizedAlpha, s: _State, t1: float, newton: NewtonSettings, stats: SolverStats,
    cache: _Cache,
) -> _State:
    h = t1 - s.t
    am, af, gam, bet = ga.alpha_m, ga.alpha_f, ga.gamma, ga.beta
    m = problem.n_con
    free = problem.free
    nu = len(free)
    c = (1.0 - af) / (1.0 - am)
    gp = h * gam * c
    bp = h * h * bet * c
    tol = newton.tol
    if s.vdot_prev is not None and s.lam_prev is not None and s.h_prev > 0:
        # linear extrapolation of the accelerations and multipliers from the last two steps:
        # it halves the first Newton correction where accelerations turn with the body
        ratio = h / s.h_prev
        vdot1 = s.vdot + ratio * (s.vdot - s.vdot_prev)
        lam = s.lam + ratio * (s.lam - s.lam_prev)
    else:
        vdot1 = s.vdot.copy()
        lam = s.lam.copy()
    a_base = (af * s.vdot - am * s.a) / (1.0 - am)
    v_base = s.v + h * (1.0 - gam) * s.a
    dq_base = h * s.v + h * h * (0.5 - bet) * s.a
    hhb, hg = h * h * bet, h * gam
    if cache.lu is not None and (abs(cache.h - h) > 1e-12 * h or cache.age >= newton.reuse_steps):
        cache.lu = None
    lu = cache.lu
    inc_scale = bp / problem.scale_u
    prev_err = math.inf
    last_res = math.nan
    full_newton = newton.reuse_steps == 0
    rhs = np.zeros(nu + m)
    # `StepProblem.factor_iteration_matrix` (optional): the problem's own assembly and LU
    custom_factor = getattr(problem, "factor_iteration_matrix", None)
    for it in range(newton.max_iterations):
        a1 = a_base + c * vdot1
        dq = dq_base + hhb * a1
        q1 = problem.integrate(s.q, dq)
        v1 = v_base + hg * a1
        problem.impose(q1, v1, vdot1, t1)
        need_tangent = lu is None
        r, g, G, K, C = problem.evaluate(q1, v1, vdot1, lam, t1, tangent=need_tangent)
        stats.newton_iterations += 1
        rhs[:nu] = -r
        if m:
            rhs[nu:] = -g / bp
        largest = float(np.max(np.abs(rhs))) if rhs.size else 0.0
        if not largest <= RESIDUAL_LIMIT:  # also NaN; checked before squaring (r @ r would overflow)
            bad = np.flatnonzero(~(np.abs(rhs) <= RESIDUAL_LIMIT))
            raise _NewtonFailure("non-finite residual", math.inf, int(bad[0]) if bad.size else 0)
        last_res = float(math.sqrt(float(r @ r)) + (math.sqrt(float(g @ g)) if m else 0.0))
        if need_tangent and custom_factor is not None:
            # the problem assembles and factorises its own matrix (3D: a fixed band pattern)
            try:
                lu = custom_factor(K, C, G, dq, bp, gp)
            except (ValueError, RuntimeError):
                raise _NewtonFailure("singular iteration matrix", last_res, int(np.argmax(np.abs(rhs)))) from None
            stats.factorizations += 1
            cache.lu, cache.h, cache.age = lu, h, 0
        elif need_tangent:
            assert K is not None
            A: Any
            if sp.issparse(K):  # a large model: assemble and factorise sparse
                S = problem.mass_u_sparse + bp * problem.tangent_map(K, dq)
                if C is not None:
                    S = S + gp * sp.csr_matrix(C)
                A = (sp.bmat([[S, sp.csr_matrix(G.T)], [sp.csr_matrix(problem.tangent_map(G, dq)), None]], format="csc")
                     if m else S.tocsc())
            else:
                A = np.zeros((nu + m, nu + m))
                S = problem.mass_u + bp * problem.tangent_map(K, dq)
                if C is not None:
                    S += gp * C
                A[:nu, :nu] = S
                if m:
                    A[:nu, nu:] = G.T
                    A[nu:, :nu] = problem.tangent_map(G, dq)
            try:
                lu = _Factor(A)
            except (ValueError, RuntimeError):
                raise _NewtonFailure("singular iteration matrix", last_res, int(np.argmax(np.abs(rhs)))) from None
            stats.factorizations += 1
            cache.lu, cache.h, cache.age = lu, h, 0
        assert lu is not None
        sol = lu.solve(rhs)
        du = sol[:nu]
        err = float(np.max(np.abs(du) * inc_scale)) if nu else 0.0
        if m and newton.lambda_tol is not None:
            # the multipliers converge more slowly than the configuration in the index-3 form:
            # their increment must also be small, relative to the largest multiplier (scaled so
            # that err <= tol means |d lam| <= lambda_tol max|lam|)
            lam_err = float(np.max(np.abs(sol[nu:])) / max(float(np.max(np.abs(lam + sol[nu:]))), 1e-300))
            err = max(err, lam_err * tol / newton.lambda_tol)
        if not err <= DIVERGENCE_LIMIT:  # also NaN
            # a diverging attempt: reject it before its configuration is evaluated (its forces
            # would overflow); the step is then halved
            raise _NewtonFailure("diverging increment", last_res, int(np.argmax(np.abs(rhs))))
        accept = err <= (tol if need_tangent else newton.modified_tol_factor * tol) and it + 1 >= newton.min_iterations
        poor = not accept and not need_tangent and it >= 1 and err > CONTRACTION_LIMIT * prev_err
        if poor and not newton.discard_poor:
            lu = cache.lu = None  # keep the increment, refresh the tangent for the next iteration
        elif poor:
            # an old matrix contracts poorly (then a small increment does not mean a small error:
            # the error left is ~ err rho / (1 - rho)): discard this increment and continue from
            # the same point with a fresh tangent at every iteration (full Newton)
            full_newton = True
            lu = cache.lu = None
            continue
        vdot1[free] += du
        lam = lam + sol[nu:]
        if accept:
            a1 = a_base + c * vdot1
            q1 = problem.integrate(s.q, dq_base + hhb * a1)
            v1 = v_base + hg * a1
            problem.impose(q1, v1, vdot1, t1)
            a1 = a_base + c * vdot1  # prescribed accelerations as imposed
            stats.steps += 1
            cache.age += 1
            if it >= 4:
                cache.lu = None  # slow convergence: a fresh tangent for the next step
            return _State(t=t1, q=q1, v=v1, vdot=vdot1, a=a1, lam=lam, h_prev=h, vdot_prev=s.vdot, lam_prev=s.lam)
        if full_newton:
            lu = cache.lu = None
        prev_err = err
    raise _NewtonFailure(f"{newton.max_iterations} iterations, last scaled increment {prev_err:.2e}", last_res,
                         int(np.argmax(np.abs(rhs))))


class _PlanarView:
    """`StepProblem` view of a planar `MechanicalProblem` (`System2D`): supports and prescribed
    angles are eliminated (``impose`` sets them), configurations add."""

    def __init__(self, problem: Any) -> None:
        self.p = problem
        self.n_tan = problem.n_tan
        self.n_con = problem.n_con
        self.free = problem.free
        self.mass_u = problem.mass_free
        self.mass_u_sparse = getattr(problem, "mass_free_sparse", None)
        self.scale_u = problem.dof_scale[problem.free]
        self.integrate = problem.integrate
        self.impose = problem.impose
        self.constraint_acceleration_rhs = problem.constraint_acceleration_rhs
        self._full = getattr(problem, "evaluate_with_jacobian", None)

    def evaluate(self, q: Any, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float, *, tangent: bool
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
        if self._full is not None:
            return self._full(q, v, vdot, lam, t, tangent=tangent)
        r, g, K, C = self.p.evaluate(q, v, vdot, lam, t, tangent=tangent)
        G = self.p.constraint_jacobian(q) if self.n_con else np.zeros((0, len(self.free)))
        return r, g, G, K, C

    def tangent_map(self, A: FloatArray, dq: FloatArray) -> FloatArray:
        return A

    def describe(self, i: int) -> str:
        nf = len(self.free)
        if i < nf:
            return str(self.p.describe_dof(int(self.free[i])))
        return str(self.p.describe_constraint(i - nf))


def simulate_problem(
    problem: MechanicalProblem,
    *,
    t_end: float,
    dt: float,
    rho_inf: float = 0.9,
    t0: float = 0.0,
    newton_tol: float = 1e-8,
    max_iterations: int = 12,
    max_halvings: int = 8,
    output_every: int = 1,
    reuse_steps: int = 4,
    progress: bool = False,
) -> Trajectory:
    """Integrate the planar ``problem`` from ``t0`` to ``t_end`` with nominal step ``dt`` (s).

    Outputs every ``output_every``-th nominal step (and the initial state). Newton converges when
    the largest DOF increment, divided by the DOF's ``dof_scale``, is below ``newton_tol``, after
    at least two iterations (the position test alone is loose on accelerations and multipliers
    when h is small: their increments are scaled by h^2 beta). ``reuse_steps``: steps one
    factorised iteration matrix may serve (modified Newton with a fallback to full Newton when
    it contracts poorly; 1 = a fresh tangent at every step's first iteration, 0 = at every
    iteration). ``progress`` shows a tqdm bar on stderr (hidden when stderr is not a terminal).

    Raises
    ------
    SolverError
        When a step still fails after ``max_halvings`` halvings.
    """
    view = _PlanarView(problem)
    batch_factory = getattr(problem, "batch_stepper", None)
    batch = batch_factory() if batch_factory is not None else None
    settings = NewtonSettings(tol=newton_tol, min_iterations=2, max_iterations=max_iterations,
                              max_halvings=max_halvings, reuse_steps=max(0, int(reuse_steps)),
                              modified_tol_factor=MODIFIED_TOL_FACTOR_2D, discard_poor=True)
    return integrate(view, t_end=t_end, dt=dt, rho_inf=rho_inf, t0=t0, initial_state=problem.initial_state(),
                     newton=settings, output_every=output_every, progress=progress, batch_steps=batch)

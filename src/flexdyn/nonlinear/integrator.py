"""Generalized-alpha for constrained, stiff second-order systems (index 3, scaled).

The discretised system (a `MechanicalProblem`) is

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
Newton on (a_{n+1}, lam_{n+1}) with the iteration matrix

    [ M (1-alpha_m)/(1-alpha_f) + h gamma C + h^2 beta K ,  G^T ]
    [ G                                                  ,  0   ]

and the constraint equation scaled by 1/(h^2 beta) (Bottasso, Bauchau & Cardona 2007), so the
matrix stays well conditioned as h -> 0. A step whose Newton iteration fails is retried as two
half steps, down to ``max_halvings``; then a `SolverError` names the time, step, residual and the
element or joint of the largest residual.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from scipy.linalg.lapack import dgesv as _dgesv

from flexdyn.errors import SolverError
from flexdyn.progress import progress_bar
from flexdyn.results import SolverStats

FloatArray = NDArray[np.float64]


class MechanicalProblem(Protocol):
    """What the integrator needs from a discretised system (see `System2D`; the spatial engine has its own integrator)."""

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


@dataclass(slots=True)
class _State:
    t: float
    q: Any
    v: FloatArray
    vdot: FloatArray
    a: FloatArray
    lam: FloatArray
    vdot_rate: FloatArray | None = None  # (vdot_n - vdot_{n-1}) / h_n, for the predictor


def consistent_initial_state(problem: MechanicalProblem, t0: float, q0: Any, v0: FloatArray) -> _State:
    """Accelerations and multipliers consistent with the initial state (solve M vdot + G^T lam = -f)."""
    n_tan, free, m = problem.n_tan, problem.free, problem.n_con
    vdot = np.zeros(n_tan)
    lam = np.zeros(m)
    problem.impose(q0, v0, vdot, t0)
    r, g, K, C = problem.evaluate(q0, v0, vdot, lam, t0, tangent=True)
    Mff = problem.mass_free
    nf = len(free)
    if m:
        G = problem.constraint_jacobian(q0)
        A = np.zeros((nf + m, nf + m))
        A[:nf, :nf] = Mff
        A[:nf, nf:] = G.T
        A[nf:, :nf] = G
        rhs = np.concatenate((-r, problem.constraint_acceleration_rhs(q0, v0, t0)))
        sol = _solve_or_least_squares(A, rhs)
        vdot[free] = sol[:nf]
        lam = sol[nf:]
    else:
        vdot[free] = _solve_or_least_squares(Mff, -r)
    return _State(t=t0, q=q0, v=v0.copy(), vdot=vdot, a=vdot.copy(), lam=lam)


def _solve_or_least_squares(A: FloatArray, b: FloatArray) -> FloatArray:
    """Solve ``A x = b``; for a singular ``A`` (massless DOFs) the minimum-norm least-squares solution."""
    _, _, x, info = _dgesv(A, b)
    if info == 0 and np.all(np.isfinite(x)):
        return np.asarray(x)
    return np.asarray(np.linalg.lstsq(A, b, rcond=None)[0], dtype=np.float64)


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
    progress: bool = False,
) -> Trajectory:
    """Integrate ``problem`` from ``t0`` to ``t_end`` with nominal step ``dt`` (s).

    Outputs every ``output_every``-th nominal step (and the initial state). Newton converges when
    the largest DOF increment, divided by the DOF's ``dof_scale``, is below ``newton_tol``.
    ``progress`` shows a tqdm bar on stderr (hidden when stderr is not a terminal).

    Raises
    ------
    SolverError
        When a step still fails after ``max_halvings`` halvings.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"time step dt = {dt!r} s must be positive")
    if not (math.isfinite(t_end) and t_end > t0):
        raise ValueError(f"end time t_end = {t_end!r} s must exceed the start time {t0!r} s")
    ga = GeneralizedAlpha(rho_inf=rho_inf)
    wall0 = _time.perf_counter()
    stats = SolverStats()
    q0, v0 = problem.initial_state()
    state = consistent_initial_state(problem, t0, q0, v0)
    n_steps = int(math.ceil((t_end - t0) / dt - 1e-9))
    times = [t0]
    qs = [state.q]
    vs = [state.v.copy()]
    vds = [state.vdot.copy()]
    lams = [state.lam.copy()]
    with progress_bar(n_steps, "nonlinear", enabled=progress) as advance:
        for k in range(1, n_steps + 1):
            t_next = min(t0 + k * dt, t_end) if k == n_steps else t0 + k * dt
            state = _advance(problem, ga, state, t_next, newton_tol, max_iterations, max_halvings, stats, step=k)
            if k % output_every == 0 or k == n_steps:
                times.append(state.t)
                qs.append(state.q)
                vs.append(state.v.copy())
                vds.append(state.vdot.copy())
                lams.append(state.lam.copy())
            advance()
    stats.wall_time_s = _time.perf_counter() - wall0
    return Trajectory(
        time=np.asarray(times), q=qs, v=np.asarray(vs), vdot=np.asarray(vds),
        lam=np.asarray(lams).reshape(len(times), -1), stats=stats,
    )


def _advance(
    problem: MechanicalProblem,
    ga: GeneralizedAlpha,
    state: _State,
    t_next: float,
    tol: float,
    max_it: int,
    max_halvings: int,
    stats: SolverStats,
    step: int,
    depth: int = 0,
) -> _State:
    try:
        return _step(problem, ga, state, t_next, tol, max_it, stats, step)
    except _NewtonFailure as failure:
        if depth >= max_halvings:
            raise SolverError(
                f"Newton did not converge ({failure.reason}) even with step {t_next - state.t:.3g} s "
                f"after {depth} halvings",
                time=t_next,
                step=step,
                residual=failure.residual,
                where=(failure.where,),
            ) from None
        t_mid = 0.5 * (state.t + t_next)
        half = _advance(problem, ga, state, t_mid, tol, max_it, max_halvings, stats, step, depth + 1)
        return _advance(problem, ga, half, t_next, tol, max_it, max_halvings, stats, step, depth + 1)


class _NewtonFailure(Exception):
    def __init__(self, reason: str, residual: float, where: str) -> None:
        self.reason = reason
        self.residual = residual
        self.where = where


def _step(
    problem: MechanicalProblem,
    ga: GeneralizedAlpha,
    s: _State,
    t1: float,
    tol: float,
    max_it: int,
    stats: SolverStats,
    step: int,
) -> _State:
    h = t1 - s.t
    am, af, gam, bet = ga.alpha_m, ga.alpha_f, ga.gamma, ga.beta
    new_step = getattr(problem, "new_step", None)
    if new_step is not None:
        new_step()  # a problem that reuses its tangent recomputes it once per step
    free = problem.free
    nf = len(free)
    m = problem.n_con
    Mff = problem.mass_free
    # predictor: vdot extrapolated linearly from the last step (constant at the first step);
    # it halves the first Newton correction where accelerations turn with the body
    vdot_pred = s.vdot if s.vdot_rate is None else s.vdot + h * s.vdot_rate
    a1 = ((1.0 - af) * vdot_pred + af * s.vdot - am * s.a) / (1.0 - am)
    lam = s.lam.copy()
    c_vdot = (1.0 - am) / (1.0 - af)
    scale = problem.dof_scale[free]
    base_dq = s.v + h * (0.5 - bet) * s.a
    base_v = s.v + h * (1.0 - gam) * s.a
    inv_h2b = 1.0 / (h * h * bet)
    A = np.zeros((nf + m, nf + m)) if m else None
    last_res = float("nan")
    err = float("nan")
    h2b = h * h * bet
    hg = h * gam
    vdot_base = (am * s.a - af * s.vdot) / (1.0 - af)
    inc_scale = h2b / scale
    rhs = np.zeros(nf + m)
    for it in range(max_it):
        q1 = problem.integrate(s.q, h * (base_dq + h * bet * a1))
        v1 = base_v + hg * a1
        vdot1 = vdot_base + c_vdot * a1
        problem.impose(q1, v1, vdot1, t1)
        r, g, K, C = problem.evaluate(q1, v1, vdot1, lam, t1, tangent=True)
        stats.newton_iterations += 1
        stats.factorizations += 1
        assert K is not None
        J = c_vdot * Mff + h2b * K
        if C is not None:
            J += hg * C
        if m:
            assert A is not None
            A[:nf, :nf] = J
            G = problem.constraint_jacobian(q1)
            A[:nf, nf:] = G.T
            A[nf:, :nf] = G
            rhs[:nf] = -r
            rhs[nf:] = -g * inv_h2b
            mat = A
        else:
            rhs = -r
            mat = J
        last_res = float(np.sqrt(rhs @ rhs))
        if not math.isfinite(last_res):
            i = int(np.argmax(np.where(np.isfinite(rhs), np.abs(rhs), np.inf)))
            raise _NewtonFailure("non-finite residual", float("inf"), _where(problem, i, nf))
        _, _, sol, info = _dgesv(mat, rhs)
        if info != 0:
            i = int(np.argmax(np.abs(rhs)))
            raise _NewtonFailure("singular iteration matrix", last_res, _where(problem, i, nf))
        da = sol[:nf]
        a1[free] += da
        if m:
            lam += sol[nf:]
        err = float(np.max(np.abs(da) * inc_scale)) if nf else 0.0
        if not math.isfinite(err):
            raise _NewtonFailure("non-finite increment", last_res, _where(problem, int(np.argmax(np.abs(rhs))), nf))
        if err <= tol and it >= 1:  # at least two iterations: the position test alone is loose on
            # accelerations and multipliers when h is small (their increments are scaled by h^2 beta)
            q1 = problem.integrate(s.q, h * (base_dq + h * bet * a1))
            v1 = base_v + hg * a1
            vdot1 = vdot_base + c_vdot * a1
            problem.impose(q1, v1, vdot1, t1)
            stats.steps += 1
            return _State(t=t1, q=q1, v=v1, vdot=vdot1, a=a1, lam=lam, vdot_rate=(vdot1 - s.vdot) / h)
    i = int(np.argmax(np.abs(rhs)))
    raise _NewtonFailure(f"{max_it} iterations, last scaled increment {err:.2e}", last_res, _where(problem, i, nf))


def _where(problem: MechanicalProblem, i: int, nf: int) -> str:
    if i < nf:
        return problem.describe_dof(int(problem.free[i]))
    return problem.describe_constraint(i - nf)

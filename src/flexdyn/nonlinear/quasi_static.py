"""The one static solver of the nonlinear engines (2D and 3D), and the static states of a planar
system: the start, the static path, the lowest frequency.

``solve_equilibrium``   Newton on ``r(q, lam) = 0``, ``g(q, t) = 0`` with the load raised in equal
                        increments; the engine supplies a `StaticProblem` (how a configuration is
                        updated: vector add in 2D, ``q o exp(dq)`` on the rotation group in 3D; how
                        the saddle-point system is solved: dense LU in 2D, sparse LU in 3D; how a
                        residual row is named in a diagnosis). Returns a `StaticState` ``(q, lam)``.
``static_newton``       one increment on a planar system (`System2D`)
``quasi_static_start``  deform the start configuration to static equilibrium (at rest under
                        gravity and the loads; optionally with the rigid motion's inertia forces)
``static_path``         static equilibrium at given times along the prescribed motion (the sag the
                        structure would have if it moved infinitely slowly)
``lowest_frequency``    lowest natural frequency linearised about the start
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from flexdyn.errors import ModelError, SolverError
from flexdyn.fem.modal import constrained_modes

FloatArray = NDArray[np.float64]


class StaticState(NamedTuple):
    """A static equilibrium: configuration ``q`` (the engine's type) and multipliers ``lam``."""

    q: Any
    lam: FloatArray


class StaticProblem(Protocol):
    """What `solve_equilibrium` needs from an engine.

    ``scale`` (n,) is the scale of each unknown (m or rad: convergence and step limits are
    relative to it). ``linearise`` returns the residual ``r`` (n,) including ``G^T lam``, the
    constraint values ``g`` (m,), the tangent ``K`` (n, n) and the constraint Jacobian ``G``
    (m, n). ``update`` applies an increment of the unknowns. ``solve`` solves
    ``[[K, G^T], [G, 0]] x = rhs`` and raises `np.linalg.LinAlgError` (or returns non-finite
    values) when the tangent is singular. ``describe`` names row ``i`` of ``[r; g]``.
    ``singular_hint`` says what a singular tangent means for this engine's models.
    """

    scale: FloatArray
    singular_hint: str

    def linearise(self, q: Any, lam: FloatArray, t: float, factor: float) -> tuple[FloatArray, FloatArray, Any, Any]: ...

    def update(self, q: Any, dx: FloatArray) -> Any: ...

    def solve(self, K: Any, G: Any, rhs: FloatArray) -> FloatArray: ...

    def describe(self, i: int) -> str: ...


def saddle_matrix(K: FloatArray, G: FloatArray | None) -> FloatArray:
    """The dense saddle-point matrix ``[[K, G^T], [G, 0]]`` (``K`` alone without constraints)."""
    if G is None or G.shape[0] == 0:
        return K
    n, m = K.shape[0], G.shape[0]
    A = np.zeros((n + m, n + m))
    A[:n, :n] = K
    A[:n, n:] = G.T
    A[n:, :n] = G
    return A


def solve_equilibrium(problem: StaticProblem, q: Any, lam: FloatArray, t: float, *, n_increments: int = 1,
                      max_step: float | None = None, tol: float = 1e-10, max_iterations: int = 30,
                      step: int | None = None) -> StaticState:
    """Static equilibrium of ``problem`` at time ``t`` from ``(q, lam)``: the load factor raised
    to 1 in ``n_increments`` equal steps, Newton on each.

    An increment has converged when every unknown's Newton increment is below ``tol`` of its
    scale. ``max_step`` limits an increment to that many scales (rad, or beam lengths: a damped
    Newton, so that a linear predictor cannot throw a stiff beam far outside its convergence
    basin). A failure is reported at step ``step`` (default: the increment's number).

    Raises
    ------
    SolverError
        For a singular tangent or no convergence: names the time, step, load factor, residual,
        the DOF or joint of the largest residual and what to try.
    """
    for k in range(1, n_increments + 1):
        q, lam = _newton(problem, q, lam, t, k / n_increments, max_step, tol, max_iterations,
                         k if step is None else step)
    return StaticState(q, lam)


def _newton(problem: StaticProblem, q: Any, lam: FloatArray, t: float, factor: float, max_step: float | None,
            tol: float, max_iterations: int, step: int | None) -> tuple[Any, FloatArray]:
    n = len(problem.scale)
    rhs = np.zeros(n + len(lam))
    for _ in range(max_iterations):
        r, g, K, G = problem.linearise(q, lam, t, factor)
        rhs = -np.concatenate((r, g))
        try:
            sol = problem.solve(K, G, rhs)
            if not np.all(np.isfinite(sol)):
                raise np.linalg.LinAlgError("non-finite solution")
        except (np.linalg.LinAlgError, RuntimeError):
            raise SolverError(f"singular static tangent at load factor {factor:.3g}: {problem.singular_hint}",
                              time=t, step=step, residual=float(np.linalg.norm(rhs)),
                              where=(_worst_row(problem, rhs),)) from None
        err = float(np.max(np.abs(sol[:n]) / problem.scale))
        damp = min(1.0, max_step / err) if max_step is not None and err > 0 else 1.0
        q = problem.update(q, damp * sol[:n])
        lam = lam + damp * sol[n:]
        if err < tol:
            return q, lam
        if not math.isfinite(err):
            break
    raise SolverError(f"static Newton did not converge at load factor {factor:.3g} in {max_iterations} iterations "
                      "(try more load increments or iterations; a load beyond a limit point has no equilibrium)",
                      time=t, step=step, residual=float(np.linalg.norm(rhs)), where=(_worst_row(problem, rhs),))


def _worst_row(problem: StaticProblem, rhs: FloatArray) -> str:
    return problem.describe(int(np.argmax(np.abs(rhs))))


class PlanarStatic:
    """`StaticProblem` of a `System2D`: the free DOFs are the unknowns (vector add), dense LU;
    ``extra_force`` (n_tan,) is added to the residual (e.g. d'Alembert forces)."""

    singular_hint = "a mechanism without support?"

    def __init__(self, system: Any, extra_force: FloatArray | None = None) -> None:
        self.system = system
        self.extra_force = extra_force
        self.scale = system.dof_scale[system.free]

    def linearise(self, q: FloatArray, lam: FloatArray, t: float, factor: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        r, g, K, G = self.system.static_linearisation(q, lam, t, factor)
        if self.extra_force is not None:
            r = r + self.extra_force[self.system.free]
        return r, g, K, G

    def update(self, q: FloatArray, dx: FloatArray) -> FloatArray:
        q = q.copy()
        q[self.system.free] += dx
        return q

    def solve(self, K: FloatArray, G: FloatArray | None, rhs: FloatArray) -> FloatArray:
        return np.asarray(np.linalg.solve(saddle_matrix(K, G), rhs))

    def describe(self, i: int) -> str:
        nf = len(self.scale)
        return self.system.describe_dof(int(self.system.free[i])) if i < nf else self.system.describe_constraint(i - nf)


def static_newton(system: Any, q: FloatArray, lam: FloatArray, t: float, *, extra_force: FloatArray | None = None,
                  factor: float = 1.0, max_step: float | None = None, tol: float = 1e-10, max_iterations: int = 30,
                  step: int | None = None) -> StaticState:
    """One Newton solve (at load ``factor``) of the planar ``system`` from ``(q, lam)``, the
    prescribed DOFs set to their values at ``t``: ``F_int(q) + G^T lam - factor f_ext(t) +
    extra_force = 0``, ``g(q, t) = 0``; see `solve_equilibrium`."""
    problem, q = planar_problem(system, q, t, extra_force)
    return StaticState(*_newton(problem, q, lam, t, factor, max_step, tol, max_iterations, step))


def planar_problem(system: Any, q: FloatArray, t: float, extra_force: FloatArray | None = None
                   ) -> tuple[PlanarStatic, FloatArray]:
    """The `StaticProblem` of the planar ``system`` at ``t`` and a copy of ``q`` with its
    prescribed DOFs set to their values at ``t``."""
    zero = np.zeros(system.n_tan)
    q = q.copy()
    system.impose(q, zero.copy(), zero.copy(), t)
    return PlanarStatic(system, extra_force), q


def quasi_static_start(system: Any, t0: float, *, inertia: bool = False) -> None:
    """Deform the start configuration to equilibrium with the loads and gravity at rest (with
    ``inertia``: also the d'Alembert forces ``-M a_rigid`` of the rigid motion at ``t0``),
    constraints held; sets the system's start configuration and ``start_multipliers``."""
    q, _ = system.initial_state()
    a_rigid = system.rigid_acceleration0 if system.rigid_acceleration0 is not None else np.zeros(system.n_tan)
    extra = system.mass @ a_rigid if inertia else None
    q, lam = static_newton(system, q, np.zeros(system.n_con), t0, extra_force=extra, step=0)  # the start is step 0
    system.start_multipliers = lam
    system.node_X0 = np.column_stack((q[0::3], q[1::3]))
    system.node_theta0 = q[2::3].copy()


def static_path(system: Any, times: FloatArray, guesses: list[FloatArray]) -> list[FloatArray]:
    """Static equilibrium configurations at ``times`` (gravity and loads, prescribed motions
    at each time), each found by Newton from the matching ``guesses`` (e.g. the dynamic states)."""
    if len(times) != len(guesses):
        raise ValueError(f"static_path: {len(times)} times but {len(guesses)} guesses")
    lam = getattr(system, "start_multipliers", None)
    lam = np.zeros(system.n_con) if lam is None else lam
    out = []
    with threadpool_limits(1, "blas"):  # small dense saddle-point solves: one thread is faster
        for t, q in zip(times, guesses):
            qs, lam = static_newton(system, np.asarray(q, dtype=float), lam, float(t))
            out.append(qs)
    return out


def lowest_frequency(system: Any, t: float) -> float:
    """Lowest natural angular frequency (rad/s) of ``system`` linearised about its start
    configuration (constraints held, geometric stiffness of the preloads included)."""
    q, _ = system.initial_state()
    lam = getattr(system, "start_multipliers", None)
    lam = np.zeros(system.n_con) if lam is None else lam
    zero = np.zeros(system.n_tan)
    system.impose(q, zero.copy(), zero.copy(), t)
    # the soft first mode sits under stiff entries (~2e11 N/m on the forging machine): round-off
    # in K moves it by ~1e-10; the numpy assembly keeps the frequency the study has reported
    _, _, K, G = system.static_linearisation(q, lam, t, 1.0, compiled=False)
    try:
        w2, _ = constrained_modes(K, system.mass_free, G, 1)
    except SolverError as exc:
        raise ModelError(f"model '{system.model.name}': the constraints leave no free motion, so it has no "
                         "natural frequency") from exc
    if not w2[0] > 0:
        raise ModelError(f"model '{system.model.name}': the linearised start has no positive frequency "
                         f"(lowest eigenvalue {w2[0]:.3g} 1/s^2): a mechanism without support?")
    return float(math.sqrt(w2[0]))

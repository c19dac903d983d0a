"""The spatial engine's entry to the shared Lie-group generalized-alpha integrator
(`flexdyn.nonlinear.integrator`): every DOF of a `System3D` is unknown, rotations compose
``R exp(dtheta)`` and the iteration matrix carries the tangent operator ``T(dq)``.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from flexdyn.nonlinear.integrator import NewtonSettings, Trajectory, consistent_state, integrate

FloatArray = NDArray[np.float64]

__all__ = ["Trajectory3D", "integrate_system", "consistent_accelerations"]

# the 2D integrator's trajectory type serves both engines
Trajectory3D = Trajectory


class _SpatialView:
    """`flexdyn.nonlinear.integrator.StepProblem` view of a `System3D`: nothing is eliminated."""

    def __init__(self, system: Any) -> None:
        self.s = system
        self.n_tan = system.n_tan
        self.n_con = system.n_con
        self.free = np.arange(system.n_tan, dtype=np.int64)
        self.mass_u = system.mass
        # above the dense limit `System3D.evaluate` returns sparse tangents (CSR)
        self.mass_u_sparse = sp.csr_matrix(system.mass) if getattr(system, "sparse", False) else None
        self.scale_u = system.dof_scale
        self.integrate = system.integrate
        self.impose = system.impose
        self.evaluate = system.evaluate
        self.tangent_map = system.times_tangent_operator
        self.constraint_acceleration_rhs = system.constraint_acceleration_rhs
        # large models: the system assembles its iteration matrix on a fixed band pattern
        self.factor_iteration_matrix: Callable[..., Any] | None = (
            self._factor_band if getattr(system, "pattern", None) is not None else None)

    def _factor_band(self, K: Any, C: Any, G: FloatArray, dq: FloatArray, bp: float, gp: float) -> Any:
        return self.s.factor_iteration_matrix(K, G, dq, bp, gp)

    def describe(self, i: int) -> str:
        n = self.n_tan
        return str(self.s.describe_dof(i) if i < n else self.s.describe_constraint(i - n))


def consistent_accelerations(system: Any, q: Any, v: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
    """``(vdot, lam)`` solving ``M vdot + G^T lam = -f``, ``G vdot = -(d^2 g/dt^2)|_{vdot=0}``."""
    return consistent_state(_SpatialView(system), t, q, np.asarray(v, dtype=float))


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
    state = initial_state if initial_state is not None else system.initial_state()
    settings = NewtonSettings(tol=newton_tol, lambda_tol=lambda_tol, min_iterations=1, max_iterations=max_iterations,
                              max_halvings=max_halvings, reuse_steps=max(1, int(reuse_steps)))
    return integrate(_SpatialView(system), t_end=t_end, dt=dt, rho_inf=rho_inf, t0=t0, initial_state=state,
                     newton=settings, output_every=output_every, callback=callback, progress=progress,
                     label="nonlinear 3D")

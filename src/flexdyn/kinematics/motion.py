"""The motion solve of a planar mechanism: assembly, then positions, velocities and accelerations
along a time grid (`iterate_motion`, `solve_kinematics`), and point paths (`point_trajectory`)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from flexdyn.errors import KinematicsError
from flexdyn.kinematics.constraints import ConstraintSystem, KinematicsOptions, _rot, compile_system
from flexdyn.kinematics.jacobian import ScaledLU, SparseScaledLU, _involved, _scaled, factorize
from flexdyn.kinematics.topology import check_locked, check_mobility, check_strokes, independent_loops
from flexdyn.model.mechanism import Mechanism

FloatArray = NDArray[np.float64]


def assemble(system: ConstraintSystem, q_guess: FloatArray, drive: FloatArray, options: KinematicsOptions) -> tuple[FloatArray, int]:
    """Close every loop from an approximate pose by damped Newton (Gauss-Newton steps from a
    least-squares solve, halved until the residual norm decreases).

    Returns
    -------
    q, iterations

    Raises
    ------
    KinematicsError
        If the residual cannot be brought below the tolerance, naming the constraints with the
        largest residuals (mm) and the loops they close.
    """
    tol = options.position_tolerance * system.length_scale
    q = q_guess.copy()
    phi = system.scaled_residual(system.residual(q, drive))
    norm = float(np.linalg.norm(phi))
    for it in range(options.assembly_iterations):
        if np.max(np.abs(phi), initial=0.0) < tol:
            return q, it
        J = _scaled(system, system.jacobian(q))
        step, *_ = np.linalg.lstsq(J, -phi, rcond=1e-12)
        dq = step * system.col_scale
        alpha = 1.0
        while alpha > 1e-6:
            trial = q + alpha * dq
            phi_t = system.scaled_residual(system.residual(trial, drive))
            norm_t = float(np.linalg.norm(phi_t))
            if norm_t < (1 - 1e-4 * alpha) * norm:
                break
            alpha *= 0.5
        else:
            break
        q, phi, norm = trial, phi_t, norm_t
    if np.max(np.abs(phi), initial=0.0) < tol:
        return q, options.assembly_iterations
    raise _assembly_error(system, phi)


def _assembly_error(system: ConstraintSystem, phi: FloatArray) -> KinematicsError:
    res = sorted(((float(np.linalg.norm(phi[g.rows])), g.name) for g in system.groups), reverse=True)
    worst = [(r, n) for r, n in res[:3] if r > 0]
    loops = independent_loops(system.mechanism)
    worst_names = {n for _, n in worst}
    in_loops = [loop for loop in loops if worst_names & set(loop)]
    loop_text = "; ".join(" - ".join(loop) for loop in in_loops) or "no closed loop"
    listed = ", ".join(f"{n} {r * 1e3:.4g} mm" for r, n in worst)
    return KinematicsError(
        f"mechanism '{system.mechanism.name}' cannot be assembled in case '{system.case.name}': the loop "
        f"closure leaves residuals {listed} (loop: {loop_text}); check the point coordinates, the link lengths "
        "and the drivers' values at the start time",
        time=float(system.case.t_start),
        where=[n for _, n in worst],
    )


def _singular_error(system: ConstraintSystem, q: FloatArray, t: float, why: str) -> KinematicsError:
    J = _scaled(system, system.jacobian(q))
    U, s, _ = np.linalg.svd(J)
    names = _involved(system, U[:, -1])
    ratio = s[-1] / s[0] if s[0] > 0 else 0.0
    return KinematicsError(
        f"singular configuration ({why}; smallest/largest singular value of the scaled constraint "
        f"Jacobian {ratio:.3g}): the mechanism is at or near a limit (dead-centre) position of the "
        f"constraints {', '.join(names)}",
        time=t,
        where=names,
    )


def prepare_motion(system: ConstraintSystem, times: FloatArray, options: KinematicsOptions,
                   q_guess: FloatArray | None = None) -> tuple[FloatArray, int, tuple[FloatArray, FloatArray, FloatArray]]:
    """What precedes the tracking over ``times``: the strokes, locked lengths and mobility
    checked, the pose assembled at ``times[0]`` (from ``q_guess``, default the assembly pose).
    Returns ``(q, assembly iterations, (values, rates, accelerations) of the drivers)``."""
    q0 = system.mechanism.assembly_pose() if q_guess is None else q_guess
    values, rates, accels = system.driver_values(times)
    check_strokes(system, times, values, options.stroke_slack)
    check_locked(system, options.stroke_slack)
    check_mobility(system, q0)
    q, iterations = assemble(system, q0, values[:, 0], options)
    return q, iterations, (values, rates, accels)


@dataclass(slots=True)
class KinematicState:
    """The kinematic solution at one time, with the factorized Jacobian for dynamics."""

    index: int
    t: float
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    lu: ScaledLU | SparseScaledLU
    newton_iterations: int


def iterate_motion(
    system: ConstraintSystem,
    times: FloatArray,
    options: KinematicsOptions | None = None,
    q_guess: FloatArray | None = None,
) -> Iterator[KinematicState]:
    """Assemble at ``times[0]`` and track the mechanism over ``times``, yielding each state.

    The predictor is a second-order Taylor step from the previous state; Newton corrects it.
    Checks mobility, strokes and locked lengths first; raises `KinematicsError` on a singular
    configuration or a failed corrector (with the time and the constraints involved).
    """
    opts = options or KinematicsOptions()
    q, iterations, (values, rates, accels) = prepare_motion(system, times, opts, q_guess)
    tol = opts.position_tolerance * system.length_scale
    sparse = opts.use_sparse(system.n_coords)
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    for k, t in enumerate(times):
        t = float(t)
        if k > 0:
            h = t - float(times[k - 1])
            q_prev = q
            q = q + h * qd + 0.5 * h * h * qdd
            iterations = 0
            converged = False
            for iterations in range(1, opts.max_iterations + 1):
                phi = system.residual(q, values[:, k])
                lu = factorize(system, q, sparse)
                if lu.rcond < opts.singular_rcond:
                    raise _singular_error(system, q, t, f"reciprocal condition number {lu.rcond:.3g}")
                dq = lu.solve(-phi)
                q = q + dq
                if np.max(np.abs(system.scaled_residual(system.residual(q, values[:, k])))) < tol:
                    converged = True
                    break
            if not converged:
                phi = system.scaled_residual(system.residual(q, values[:, k]))
                # a corrector that fails next to a near-singular pose has met a limit position
                # (the driven value has no solution beyond it)
                for q_check in (q_prev, q):
                    sv = np.linalg.svd(_scaled(system, system.jacobian(q_check)), compute_uv=False)
                    if sv[-1] < 1e-3 * sv[0]:
                        raise _singular_error(
                            system, q_check, t, f"no solution found after t = {float(times[k - 1]):.6g} s"
                        )
                g = system.group_of_row(int(np.argmax(np.abs(phi))))
                raise KinematicsError(
                    f"position corrector did not converge in {opts.max_iterations} iterations (largest residual "
                    f"{np.max(np.abs(phi)) * 1e3:.3g} mm at {g.name}); reduce the output step dt",
                    time=t,
                    where=[g.name],
                )
        lu = factorize(system, q, sparse)
        if lu.rcond < opts.singular_rcond:
            raise _singular_error(system, q, t, f"reciprocal condition number {lu.rcond:.3g}")
        qd = lu.solve(system.velocity_rhs(rates[:, k]))
        qdd = lu.solve(system.gamma(q, qd, accels[:, k]))
        yield KinematicState(index=k, t=t, q=q.copy(), qd=qd, qdd=qdd, lu=lu, newton_iterations=iterations)


@dataclass(frozen=True, slots=True, kw_only=True)
class KinematicMotion:
    """Positions, velocities and accelerations of every body over time.

    Attributes
    ----------
    time
        s, (n_t,).
    q, qd, qdd
        Body coordinates and their rates, (n_t, 3 n_bodies): x, y in m, theta in rad.
    newton_iterations
        Total corrector iterations.
    """

    system: ConstraintSystem
    time: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    newton_iterations: int


def solve_kinematics(
    mech: Mechanism, case_name: str | None = None, *, times: FloatArray | None = None,
    options: KinematicsOptions | None = None,
) -> KinematicMotion:
    """Kinematics of ``mech`` in a load case over its time grid (or ``times``, s)."""
    case = mech.case(case_name)
    system = compile_system(mech, case)
    grid = case.times() if times is None else np.asarray(times, dtype=float)
    from flexdyn.kinematics.tracking import track_motion  # it runs iterate_motion where it must

    with threadpool_limits(1, "blas"):  # small dense factorizations: one thread is faster
        tracked = track_motion(system, grid, options)
    return KinematicMotion(system=system, time=grid, q=tracked.q, qd=tracked.qd, qdd=tracked.qdd,
                           newton_iterations=int(tracked.iterations.sum()))


def point_trajectory(mech: Mechanism, q: FloatArray, point: str, body: str | None = None) -> FloatArray:
    """Global path of a named point, (n_t, 2) m, from body coordinates ``q`` (n_t, 3 n_bodies).

    ``body`` defaults to the first body carrying the point; a point on no body is fixed.
    """
    carriers = mech.carriers(point)
    name = body if body is not None else (carriers[0] if carriers else None)
    q2 = np.atleast_2d(q)
    if name is None:
        return np.tile(np.asarray(mech.points[point], dtype=float), (len(q2), 1))
    i = mech.body_index(name)
    s = np.asarray(mech.bodies[i].local_points[point], dtype=float)
    theta = q2[:, 3 * i + 2]
    As = _rot(theta, np.broadcast_to(s, (len(q2), 2)))
    return np.asarray(q2[:, 3 * i : 3 * i + 2] + As)

"""The motion along a time grid in one compiled (numba) loop: `track_motion`.

`flexdyn.kinematics.motion.iterate_motion` does, per time, a Taylor predictor, Newton on the
positions, then the velocities and accelerations from the factorised Jacobian. On the study
mechanisms (15 coordinates) each of its steps is ~70 small numpy and LAPACK calls, ~0.2 ms of
Python for microseconds of arithmetic (docs/decisions.md, "the kinematic tracking compiled").
`track_motion` runs the same steps in one numba call: the same predictor, the same Newton stop
(every scaled residual below ``position_tolerance L``), the same rows (pins, sliders, cylinders,
motors; formulas of `flexdyn.kinematics.constraints`, which the tests compare it with), and the
scaled Jacobian factorised by LU with partial pivoting.

Where `iterate_motion` would raise (a singular Jacobian, a corrector that does not converge)
the kernel stops and `track_motion` reruns `iterate_motion`, which raises its own message. The
kernel's singularity test uses the exact reciprocal condition number ``1/(|A|_1 |A^-1|_1)``,
which is never above LAPACK's estimate (``gecon`` estimates ``|A^-1|_1`` from below): whatever
the kernel accepts, `iterate_motion` accepts too. Sparse systems (`KinematicsOptions.use_sparse`)
keep `iterate_motion`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from flexdyn.kinematics.constraints import ConstraintSystem, KinematicsOptions
from flexdyn.kinematics.jacobian import ScaledLU, SparseScaledLU
from flexdyn.kinematics.motion import KinematicState, iterate_motion, prepare_motion

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_jit = numba.njit(cache=True, nogil=True)

#: kernel status: every time solved, a singular Jacobian, a corrector that did not converge
_OK, _SINGULAR, _NO_CONVERGENCE = 0, 1, 2


@_jit
def _positions(q: FloatArray, att: IntArray, s: FloatArray, pos: FloatArray, As: FloatArray
               ) -> None:  # pragma: no cover - compiled
    """`Attachments.positions`; ``att`` rows (body, x, y, theta index), -1 for the ground."""
    for k in range(s.shape[0]):
        th = q[att[k, 3]] if att[k, 3] >= 0 else 0.0
        c, sn = math.cos(th), math.sin(th)
        ax = c * s[k, 0] - sn * s[k, 1]
        ay = sn * s[k, 0] + c * s[k, 1]
        As[k, 0] = ax
        As[k, 1] = ay
        pos[k, 0] = (q[att[k, 1]] if att[k, 1] >= 0 else 0.0) + ax
        pos[k, 1] = (q[att[k, 2]] if att[k, 2] >= 0 else 0.0) + ay


@_jit
def _guide(q: FloatArray, other: int, n0x: float, n0y: float) -> tuple[float, float, float]:  # pragma: no cover
    """Rotated guide normal and the guide's angle (`ConstraintSystem._slider_geometry`)."""
    th = q[3 * other + 2] if other >= 0 else 0.0
    c, sn = math.cos(th), math.sin(th)
    return c * n0x - sn * n0y, sn * n0x + c * n0y, th


@_jit
def _residual(q: FloatArray, drive: FloatArray, att: IntArray, s: FloatArray, pins: IntArray, sl: IntArray,
              sl_normal: FloatArray, cyl: IntArray, cyl_target: FloatArray, motors: IntArray, motor_phi0: FloatArray,
              n_cd: int, pos: FloatArray, As: FloatArray, phi: FloatArray) -> None:  # pragma: no cover - compiled
    """`ConstraintSystem.residual`. Tables: ``pins`` (a, b, row x, row y), ``sl`` (point, guide
    point, body, guide body, row 0, row 1), ``cyl`` (base, rod, row, driver or -1), ``motors``
    (a, b, row)."""
    _positions(q, att, s, pos, As)
    for i in range(pins.shape[0]):
        a, b = pins[i, 0], pins[i, 1]
        phi[pins[i, 2]] = pos[a, 0] - pos[b, 0]
        phi[pins[i, 3]] = pos[a, 1] - pos[b, 1]
    for i in range(sl.shape[0]):
        nx, ny, th_g = _guide(q, sl[i, 3], sl_normal[i, 0], sl_normal[i, 1])
        dx = pos[sl[i, 0], 0] - pos[sl[i, 1], 0]
        dy = pos[sl[i, 0], 1] - pos[sl[i, 1], 1]
        phi[sl[i, 4]] = nx * dx + ny * dy
        phi[sl[i, 5]] = q[3 * sl[i, 2] + 2] - th_g
    for i in range(cyl.shape[0]):
        dx = pos[cyl[i, 1], 0] - pos[cyl[i, 0], 0]
        dy = pos[cyl[i, 1], 1] - pos[cyl[i, 0], 1]
        target = drive[cyl[i, 3]] if cyl[i, 3] >= 0 else cyl_target[i]
        phi[cyl[i, 2]] = math.sqrt(dx * dx + dy * dy) - target
    for i in range(motors.shape[0]):
        th_b = q[3 * motors[i, 1] + 2] if motors[i, 1] >= 0 else 0.0
        phi[motors[i, 2]] = q[3 * motors[i, 0] + 2] - th_b - (drive[n_cd + i] - motor_phi0[i])


@_jit
def _add_point(J: FloatArray, row: int, body: int, wx: float, wy: float, As: FloatArray, k: int
               ) -> None:  # pragma: no cover - compiled
    """Row ``row`` += ``w . d(r + A s)/dq`` of attachment ``k`` on ``body`` (none on the ground)."""
    if body < 0:
        return
    J[row, 3 * body] += wx
    J[row, 3 * body + 1] += wy
    J[row, 3 * body + 2] += -wx * As[k, 1] + wy * As[k, 0]


@_jit
def _jacobian(q: FloatArray, att: IntArray, pos: FloatArray, As: FloatArray, pins: IntArray, sl: IntArray,
              sl_normal: FloatArray, cyl: IntArray, motors: IntArray, J: FloatArray) -> None:  # pragma: no cover
    """`ConstraintSystem.jacobian` at the positions ``pos``, ``As`` of ``q`` (from `_residual`)."""
    J[:, :] = 0.0
    for i in range(pins.shape[0]):
        a, b = pins[i, 0], pins[i, 1]
        _add_point(J, pins[i, 2], att[a, 0], 1.0, 0.0, As, a)
        _add_point(J, pins[i, 3], att[a, 0], 0.0, 1.0, As, a)
        _add_point(J, pins[i, 2], att[b, 0], -1.0, 0.0, As, b)
        _add_point(J, pins[i, 3], att[b, 0], 0.0, -1.0, As, b)
    for i in range(sl.shape[0]):
        nx, ny, _ = _guide(q, sl[i, 3], sl_normal[i, 0], sl_normal[i, 1])
        a, g = sl[i, 0], sl[i, 1]
        r0, r1 = sl[i, 4], sl[i, 5]
        _add_point(J, r0, att[a, 0], nx, ny, As, a)
        _add_point(J, r0, att[g, 0], -nx, -ny, As, g)
        J[r1, 3 * sl[i, 2] + 2] += 1.0
        if sl[i, 3] >= 0:
            # d(n_g . d)/d theta_g also turns the normal: perp(n_g) . d
            dx = pos[a, 0] - pos[g, 0]
            dy = pos[a, 1] - pos[g, 1]
            J[r0, 3 * sl[i, 3] + 2] += -ny * dx + nx * dy
            J[r1, 3 * sl[i, 3] + 2] -= 1.0
    for i in range(cyl.shape[0]):
        base, rod = cyl[i, 0], cyl[i, 1]
        dx = pos[rod, 0] - pos[base, 0]
        dy = pos[rod, 1] - pos[base, 1]
        length = math.sqrt(dx * dx + dy * dy)
        ux, uy = dx / length, dy / length
        _add_point(J, cyl[i, 2], att[rod, 0], ux, uy, As, rod)
        _add_point(J, cyl[i, 2], att[base, 0], -ux, -uy, As, base)
    for i in range(motors.shape[0]):
        J[motors[i, 2], 3 * motors[i, 0] + 2] += 1.0
        if motors[i, 1] >= 0:
            J[motors[i, 2], 3 * motors[i, 1] + 2] -= 1.0


@_jit
def _gamma(q: FloatArray, qd: FloatArray, accel: FloatArray, att: IntArray, pos: FloatArray, As: FloatArray,
           pins: IntArray, sl: IntArray, sl_normal: FloatArray, cyl: IntArray, motors: IntArray, n_cd: int,
           vel: FloatArray, quad: FloatArray, g: FloatArray) -> None:  # pragma: no cover - compiled
    """`ConstraintSystem.gamma` at the positions ``pos``, ``As`` of ``q``."""
    g[:] = 0.0
    for k in range(As.shape[0]):  # Attachments.velocities and .quadratic
        w = qd[att[k, 3]] if att[k, 3] >= 0 else 0.0
        vel[k, 0] = (qd[att[k, 1]] if att[k, 1] >= 0 else 0.0) - As[k, 1] * w
        vel[k, 1] = (qd[att[k, 2]] if att[k, 2] >= 0 else 0.0) + As[k, 0] * w
        quad[k, 0] = -As[k, 0] * (w * w)
        quad[k, 1] = -As[k, 1] * (w * w)
    for i in range(pins.shape[0]):
        g[pins[i, 2]] = -(quad[pins[i, 0], 0] - quad[pins[i, 1], 0])
        g[pins[i, 3]] = -(quad[pins[i, 0], 1] - quad[pins[i, 1], 1])
    for i in range(sl.shape[0]):
        # (n_g . d)'' = n_g'' . d + 2 n_g' . d' + n_g . d'' with n_g' = perp(n_g) w_g
        nx, ny, _ = _guide(q, sl[i, 3], sl_normal[i, 0], sl_normal[i, 1])
        w_g = qd[3 * sl[i, 3] + 2] if sl[i, 3] >= 0 else 0.0
        a, b = sl[i, 0], sl[i, 1]
        dx, dy = pos[a, 0] - pos[b, 0], pos[a, 1] - pos[b, 1]
        dvx, dvy = vel[a, 0] - vel[b, 0], vel[a, 1] - vel[b, 1]
        dqx, dqy = quad[a, 0] - quad[b, 0], quad[a, 1] - quad[b, 1]
        perp_n_dv = -ny * dvx + nx * dvy
        g[sl[i, 4]] = w_g ** 2 * (nx * dx + ny * dy) - 2 * w_g * perp_n_dv - (nx * dqx + ny * dqy)
    for i in range(cyl.shape[0]):
        base, rod = cyl[i, 0], cyl[i, 1]
        dx, dy = pos[rod, 0] - pos[base, 0], pos[rod, 1] - pos[base, 1]
        length = math.sqrt(dx * dx + dy * dy)
        ux, uy = dx / length, dy / length
        dvx, dvy = vel[rod, 0] - vel[base, 0], vel[rod, 1] - vel[base, 1]
        dqx, dqy = quad[rod, 0] - quad[base, 0], quad[rod, 1] - quad[base, 1]
        udv = ux * dvx + uy * dvy
        value = -(ux * dqx + uy * dqy) - ((dvx * dvx + dvy * dvy) - udv ** 2) / length
        if cyl[i, 3] >= 0:
            value += accel[cyl[i, 3]]
        g[cyl[i, 2]] = value
    for i in range(motors.shape[0]):
        g[motors[i, 2]] = accel[n_cd + i]


@_jit
def _factor(J: FloatArray, row_scale: FloatArray, col_scale: FloatArray, lu: FloatArray, piv: IntArray,
            work: FloatArray) -> float:  # pragma: no cover - compiled
    """LU (partial pivoting) of the scaled ``Dr J Dc`` into ``lu``, ``piv``; returns its exact
    reciprocal 1-norm condition number (0 when a pivot vanishes)."""
    n = J.shape[0]
    anorm = 0.0
    for j in range(n):
        col = 0.0
        for i in range(n):
            lu[i, j] = J[i, j] / row_scale[i] * col_scale[j]
            col += abs(lu[i, j])
        anorm = max(anorm, col)
    for k in range(n):
        p = k
        big = abs(lu[k, k])
        for i in range(k + 1, n):
            if abs(lu[i, k]) > big:
                big, p = abs(lu[i, k]), i
        piv[k] = p
        if big == 0.0:
            return 0.0
        if p != k:
            for j in range(n):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, n):
            lu[i, k] *= inv
            f = lu[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    lu[i, j] -= f * lu[k, j]
    if anorm == 0.0:
        return 0.0
    inorm = 0.0  # |A^-1|_1: the largest column sum of the inverse, column by column
    for j in range(n):
        work[:] = 0.0
        work[j] = 1.0
        _lu_solve(lu, piv, work)
        col = 0.0
        for i in range(n):
            col += abs(work[i])
        inorm = max(inorm, col)
    return 1.0 / (anorm * inorm) if inorm > 0.0 and math.isfinite(inorm) else 0.0


@_jit
def _lu_solve(lu: FloatArray, piv: IntArray, x: FloatArray) -> None:  # pragma: no cover - compiled
    """``x <- A^-1 x`` with the factors of `_factor`."""
    n = lu.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
    for i in range(n):
        acc = x[i]
        for j in range(i):
            acc -= lu[i, j] * x[j]
        x[i] = acc
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for j in range(i + 1, n):
            acc -= lu[i, j] * x[j]
        x[i] = acc / lu[i, i]


@_jit
def _scaled_solve(lu: FloatArray, piv: IntArray, row_scale: FloatArray, col_scale: FloatArray, b: FloatArray,
                  out: FloatArray) -> None:  # pragma: no cover - compiled
    """``out = x`` with ``J x = b`` (`ScaledLU.solve`)."""
    for i in range(b.shape[0]):
        out[i] = b[i] / row_scale[i]
    _lu_solve(lu, piv, out)
    for i in range(b.shape[0]):
        out[i] *= col_scale[i]


@_jit
def solve_transposed(lu: FloatArray, piv: IntArray, row_scale: FloatArray, col_scale: FloatArray,
                     b: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``x`` with ``J^T x = b`` for each state: ``lu`` (n_t, n, n), ``piv`` (n_t, n) from
    `track`, ``b`` (n_t, n) (`ScaledLU.solve_transposed`)."""
    n_t, n = b.shape
    out = np.empty((n_t, n))
    y = np.empty(n)
    for t in range(n_t):
        for i in range(n):
            y[i] = b[t, i] * col_scale[i]
        # (P^T L U)^T x = U^T L^T P x = y: forward with U^T, back with L^T, then undo P
        for i in range(n):
            acc = y[i]
            for j in range(i):
                acc -= lu[t, j, i] * y[j]
            y[i] = acc / lu[t, i, i]
        for i in range(n - 1, -1, -1):
            acc = y[i]
            for j in range(i + 1, n):
                acc -= lu[t, j, i] * y[j]
            y[i] = acc
        for k in range(n - 1, -1, -1):
            p = piv[t, k]
            if p != k:
                y[k], y[p] = y[p], y[k]
        for i in range(n):
            out[t, i] = y[i] / row_scale[i]
    return out


@_jit
def track(q0: FloatArray, times: FloatArray, values: FloatArray, rates: FloatArray, accels: FloatArray,
          settings: FloatArray, att: IntArray, s: FloatArray, pins: IntArray, sl: IntArray, sl_normal: FloatArray,
          cyl: IntArray, cyl_target: FloatArray, motors: IntArray, motor_phi0: FloatArray, n_cd: int,
          driver_rows: IntArray, row_scale: FloatArray, col_scale: FloatArray, q_out: FloatArray, qd_out: FloatArray,
          qdd_out: FloatArray, iterations: IntArray, lu_out: FloatArray, piv_out: IntArray
          ) -> tuple[int, int]:  # pragma: no cover - compiled
    """The loop of `iterate_motion` from the assembled pose ``q0`` (``settings``: position
    tolerance in m, corrector iterations, singular rcond; the tables as `_residual`'s): fills
    ``q_out``, ``qd_out``, ``qdd_out`` (n_t, n), the corrector ``iterations`` per time and, where
    ``lu_out`` has n_t rows, each time's factors. Returns ``(status, index)``: `_OK`, or where and
    why it stopped."""
    tol, max_iterations, rcond_min = settings[0], int(settings[1]), settings[2]
    n, m = q0.shape[0], row_scale.shape[0]
    n_att = s.shape[0]
    pos, As = np.empty((n_att, 2)), np.empty((n_att, 2))
    vel, quad = np.empty((n_att, 2)), np.empty((n_att, 2))
    phi, rhs, dq = np.empty(m), np.empty(m), np.empty(n)
    J, lu, work = np.empty((m, n)), np.empty((m, n)), np.empty(n)
    piv = np.empty(n, dtype=np.int64)
    keep = lu_out.shape[0] == times.shape[0]
    q = q0.copy()
    qd = np.zeros(n)
    qdd = np.zeros(n)
    for k in range(times.shape[0]):
        drive = values[:, k]
        if k > 0:
            h = times[k] - times[k - 1]
            for i in range(n):
                q[i] = q[i] + h * qd[i] + 0.5 * h * h * qdd[i]
            converged = False
            count = 0
            for count in range(1, max_iterations + 1):
                _residual(q, drive, att, s, pins, sl, sl_normal, cyl, cyl_target, motors, motor_phi0, n_cd, pos, As,
                          phi)
                _jacobian(q, att, pos, As, pins, sl, sl_normal, cyl, motors, J)
                if _factor(J, row_scale, col_scale, lu, piv, work) < rcond_min:
                    return _SINGULAR, k
                for i in range(m):
                    rhs[i] = -phi[i]
                _scaled_solve(lu, piv, row_scale, col_scale, rhs, dq)
                for i in range(n):
                    q[i] += dq[i]
                _residual(q, drive, att, s, pins, sl, sl_normal, cyl, cyl_target, motors, motor_phi0, n_cd, pos, As,
                          phi)
                worst = 0.0
                for i in range(m):
                    worst = max(worst, abs(phi[i] / row_scale[i]))
                if worst < tol:
                    converged = True
                    break
            if not converged:
                return _NO_CONVERGENCE, k
            iterations[k] = count
        else:
            _residual(q, drive, att, s, pins, sl, sl_normal, cyl, cyl_target, motors, motor_phi0, n_cd, pos, As, phi)
        _jacobian(q, att, pos, As, pins, sl, sl_normal, cyl, motors, J)
        if _factor(J, row_scale, col_scale, lu, piv, work) < rcond_min:
            return _SINGULAR, k
        rhs[:] = 0.0
        for i in range(driver_rows.shape[0]):
            rhs[driver_rows[i]] = rates[i, k]
        _scaled_solve(lu, piv, row_scale, col_scale, rhs, qd)
        _gamma(q, qd, accels[:, k], att, pos, As, pins, sl, sl_normal, cyl, motors, n_cd, vel, quad, rhs)
        _scaled_solve(lu, piv, row_scale, col_scale, rhs, qdd)
        q_out[k] = q
        qd_out[k] = qd
        qdd_out[k] = qdd
        if keep:
            lu_out[k] = lu
            piv_out[k] = piv
    return _OK, times.shape[0]


@dataclass(frozen=True, slots=True)
class TrackedMotion:
    """`track_motion`'s result: positions, velocities, accelerations (n_t, n); corrector
    iterations per time (the first: the assembly's); with ``factors``, each time's scaled LU
    factors (``lu``, ``piv`` from the kernel, or ``solvers`` from `iterate_motion`)."""

    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    iterations: IntArray
    lu: FloatArray
    piv: IntArray
    row_scale: FloatArray
    col_scale: FloatArray
    solvers: tuple[ScaledLU | SparseScaledLU, ...] | None = None

    def solve_transposed(self, b: FloatArray) -> FloatArray:
        """``x`` with ``J^T x = b`` at every time: ``b`` (n_t, n) (needs ``factors``)."""
        if self.solvers is not None:
            return np.array([lu.solve_transposed(rhs) for lu, rhs in zip(self.solvers, b)]).reshape(b.shape)
        if len(self.lu) != len(b):
            raise ValueError("TrackedMotion.solve_transposed: the motion was tracked without factors")
        return np.asarray(solve_transposed(self.lu, self.piv, self.row_scale, self.col_scale, b))


def compiled_applies(system: ConstraintSystem, options: KinematicsOptions) -> bool:
    """The compiled loop serves dense, square systems (what `iterate_motion` factorises by LU)."""
    return not options.use_sparse(system.n_coords) and system.n_rows == system.n_coords and system.n_coords > 0


def track_motion(system: ConstraintSystem, times: FloatArray, options: KinematicsOptions | None = None, *,
                 factors: bool = False) -> TrackedMotion:
    """`iterate_motion`'s states over ``times``, in one compiled call where `compiled_applies`
    (else, and wherever the kernel stops, by `iterate_motion` itself, which raises its errors)."""
    opts = options or KinematicsOptions()
    grid = np.asarray(times, dtype=float)
    n_t, n = len(grid), system.n_coords
    if not compiled_applies(system, opts):
        return _python_states(system, iterate_motion(system, grid, opts), n_t, factors)
    q0, iterations0, (values, rates, accels) = prepare_motion(system, grid, opts)
    att = system.att
    n_cd = int(np.count_nonzero(system.cyl_driven))
    cyl_drive = np.full(len(system.cyl_rows), -1, dtype=np.int64)
    cyl_drive[system.cyl_driven] = np.arange(n_cd)
    q, qd, qdd = np.zeros((n_t, n)), np.zeros((n_t, n)), np.zeros((n_t, n))
    iterations = np.zeros(n_t, dtype=np.int64)
    lu = np.zeros((n_t if factors else 0, n, n))
    piv = np.zeros((n_t if factors else 0, n), dtype=np.int64)
    status, _ = track(
        q0, grid, values, rates, accels,
        np.array([opts.position_tolerance * system.length_scale, opts.max_iterations, opts.singular_rcond]),
        _table(np.where(att.on, att.body, -1), _index(att._ix), _index(att._iy), _index(att._it)), att.s,
        _table(system.pin_a, system.pin_b, system.pin_rows[0::2], system.pin_rows[1::2]),
        _table(system.slider_at, system.slider_guide, system.slider_body, system.slider_other,
               system.slider_rows[0::2], system.slider_rows[1::2]),
        np.ascontiguousarray(system.slider_normal, dtype=float).reshape(-1, 2),
        _table(system.cyl_base, system.cyl_rod, system.cyl_rows, cyl_drive),
        np.asarray(system.cyl_locked_length, dtype=float),
        _table(system.motor_a, system.motor_b, system.motor_rows), np.asarray(system.motor_phi0, dtype=float),
        n_cd, system.driver_rows, system.row_scale, system.col_scale, q, qd, qdd, iterations, lu, piv)
    if status != _OK:  # the Python loop meets the same trouble and says what it is
        return _python_states(system, iterate_motion(system, grid, opts), n_t, factors)
    iterations[0] = iterations0
    return TrackedMotion(q=q, qd=qd, qdd=qdd, iterations=iterations, lu=lu, piv=piv, row_scale=system.row_scale,
                         col_scale=system.col_scale)


def _table(*columns: IntArray) -> IntArray:
    """Integer columns side by side (n, k), C-contiguous (one array type for the kernel)."""
    n = len(columns[0])
    return np.ascontiguousarray(np.column_stack([np.asarray(c, dtype=np.int64).reshape(n) for c in columns])
                                if n else np.zeros((0, len(columns)), dtype=np.int64))


def _index(extended: IntArray) -> IntArray:
    """`Attachments`' indices into ``q`` extended by three zeros, with -1 for the ground."""
    return np.where(extended >= 0, extended, -1).astype(np.int64)


def _python_states(system: ConstraintSystem, states: Iterator[KinematicState], n_t: int, factors: bool
                   ) -> TrackedMotion:
    n = system.n_coords
    q, qd, qdd = np.zeros((n_t, n)), np.zeros((n_t, n)), np.zeros((n_t, n))
    iterations = np.zeros(n_t, dtype=np.int64)
    solvers = []
    for state in states:
        k = state.index
        q[k], qd[k], qdd[k], iterations[k] = state.q, state.qd, state.qdd, state.newton_iterations
        if factors:
            solvers.append(state.lu)
    return TrackedMotion(q=q, qd=qd, qdd=qdd, iterations=iterations, lu=np.zeros((0, n, n)),
                         piv=np.zeros((0, n), dtype=np.int64), row_scale=system.row_scale, col_scale=system.col_scale,
                         solvers=tuple(solvers) if factors else None)


__all__ = ["TrackedMotion", "compiled_applies", "solve_transposed", "track", "track_motion"]

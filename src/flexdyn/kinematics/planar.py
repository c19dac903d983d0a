"""Closed-loop kinematics of planar mechanisms in Cartesian body coordinates.

Each body has ``q_b = (x, y, theta)`` (CoM position, m; rotation from the assembly pose, rad;
see `flexdyn.model.mechanism`). The constraints ``Phi(q, t) = 0`` are, row by row:

=================  ====  ==========================================================================
pin                2     ``r_a + A_a s_a - r_b - A_b s_b``               (b may be the ground)
slider             2     ``n_g . (r + A s - r_g - A_g s_g)`` and ``theta - theta_g``
                         (n_g = A_g n0 normal to the guide, fixed in the guide body g,
                         which may be the ground)
cylinder           1     ``|r_rod + A s_rod - r_base - A s_base| - l(t)``  (l constant if locked)
motor (pin angle)  1     ``theta_a - theta_b - (phi(t) - phi0)``
=================  ====  ==========================================================================

Positions are found by Newton's method, velocities from ``Phi_q qdot = -Phi_t`` and
accelerations from ``Phi_q qddot = gamma`` with
``gamma = -(Phi_q qdot)_q qdot - 2 Phi_qt qdot - Phi_tt``.

For conditioning and for the tolerance, the rotation columns are scaled by the characteristic
length L of the mechanism and the rotation rows by 1/L, so that every entry is dimensionless
and every residual a length (m). The reciprocal condition number of this scaled Jacobian
(LAPACK ``gecon``, 1-norm) detects singular configurations.

Lagrange multipliers (used by `flexdyn.rigid`) follow ``M qddot + Phi_q^T lambda = Q``: the
constraint force on the bodies is ``-Phi_q^T lambda``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from flexdyn.errors import KinematicsError
from flexdyn.model.mechanism import LoadCase, Mechanism

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


SPARSE_FROM = 150  # coordinates (50 bodies): dense and sparse LU break even there (benchmarks/kinematics.py)


@dataclass(frozen=True, slots=True, kw_only=True)
class KinematicsOptions:
    """Solver settings.

    Parameters
    ----------
    position_tolerance
        Newton stops when every scaled residual is below this fraction of the characteristic
        length L (1).
    max_iterations
        Newton iterations per time step.
    assembly_iterations
        Damped Newton iterations to assemble the initial pose.
    singular_rcond
        A scaled Jacobian with reciprocal condition number below this is singular (1). Sound
        configurations of the examples stay above 1e-2; at 1e-6 velocities are amplified a
        million times, which no machine survives.
    stroke_slack
        Lengths may leave the stroke by this much before it is an error, m.
    linear_solver
        ``"dense"`` (LAPACK LU with a condition estimate), ``"sparse"`` (SuperLU) or ``"auto"``
        (sparse from `SPARSE_FROM` coordinates on; benchmarks/kinematics.py measured the switch).
    """

    position_tolerance: float = 1e-11
    max_iterations: int = 25
    assembly_iterations: int = 200
    singular_rcond: float = 1e-6
    stroke_slack: float = 1e-9
    linear_solver: str = "auto"

    def __post_init__(self) -> None:
        if self.linear_solver not in ("auto", "dense", "sparse"):
            raise ValueError(f"linear_solver = {self.linear_solver!r} must be 'auto', 'dense' or 'sparse'")

    def use_sparse(self, n_coords: int) -> bool:
        """Sparse LU for large systems (``auto``: from `SPARSE_FROM` coordinates on)."""
        return self.linear_solver == "sparse" or (self.linear_solver == "auto" and n_coords >= SPARSE_FROM)


@dataclass(frozen=True, slots=True)
class ConstraintGroup:
    """The rows of one joint, cylinder or motor in ``Phi``."""

    name: str
    kind: str  # "pin", "slider", "locked", "cylinder", "motor"
    rows: slice
    bodies: tuple[str, ...]


_ZERO3 = np.zeros(3)


def _rot(theta: FloatArray, s: FloatArray) -> FloatArray:
    """``A(theta) s`` for stacked angles (..,) and vectors (.., 2)."""
    c, sn = np.cos(theta), np.sin(theta)
    return np.stack([c * s[..., 0] - sn * s[..., 1], sn * s[..., 0] + c * s[..., 1]], axis=-1)


class Attachments:
    """Points fixed to bodies (``body >= 0``, ``s`` in the body frame) or to the ground
    (``body = -1``, ``s`` global).

    Parameters
    ----------
    body
        Body index per point, (k,).
    s
        Body-frame (or, for the ground, global) coordinates, (k, 2) m.
    """

    __slots__ = ("body", "s", "on", "b", "col_x", "col_y", "col_t", "_ix", "_iy", "_it")

    def __init__(self, body: IntArray, s: FloatArray) -> None:
        self.body = np.asarray(body, dtype=np.int64)
        self.s = np.asarray(s, dtype=float).reshape(-1, 2)
        self.on = self.body >= 0
        self.b = np.where(self.on, self.body, 0)
        self.col_x = 3 * self.b
        self.col_y = 3 * self.b + 1
        self.col_t = 3 * self.b + 2
        # indices into q extended by three zeros: the ground reads (0, 0, 0), so that a ground
        # point's position is s, its A s is s and its velocity zero, without branching
        self._ix = np.where(self.on, self.col_x, -3)
        self._iy = np.where(self.on, self.col_y, -2)
        self._it = np.where(self.on, self.col_t, -1)

    def positions(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Global positions (k, 2) and ``A s`` (k, 2); for ground points ``A s = s``."""
        qe = np.concatenate((q, _ZERO3))
        theta = qe[self._it]
        c, sn = np.cos(theta), np.sin(theta)
        sx, sy = self.s[:, 0], self.s[:, 1]
        As = np.empty_like(self.s)
        As[:, 0] = c * sx - sn * sy
        As[:, 1] = sn * sx + c * sy
        pos = np.empty_like(self.s)
        pos[:, 0] = qe[self._ix] + As[:, 0]
        pos[:, 1] = qe[self._iy] + As[:, 1]
        return pos, As

    def velocities(self, qd: FloatArray, As: FloatArray) -> FloatArray:
        """Global velocities (k, 2): ``r' + B s theta'`` with ``B s = perp(A s)``."""
        qe = np.concatenate((qd, _ZERO3))
        w = qe[self._it]
        v = np.empty_like(As)
        v[:, 0] = qe[self._ix] - As[:, 1] * w
        v[:, 1] = qe[self._iy] + As[:, 0] * w
        return v

    def quadratic(self, qd: FloatArray, As: FloatArray) -> FloatArray:
        """Velocity-dependent acceleration ``-A s theta'^2`` (k, 2)."""
        w = np.concatenate((qd, _ZERO3))[self._it]
        return -As * (w * w)[:, None]

    def subset(self, index: IntArray) -> Attachments:
        return Attachments(self.body[index], self.s[index])


def _join(*arrays: IntArray) -> IntArray:
    return np.concatenate(arrays).astype(np.int64) if arrays else np.zeros(0, dtype=np.int64)


@dataclass(slots=True)
class ConstraintSystem:
    """The constraints of one mechanism in one load case, compiled into index arrays.

    Build it with `compile_system`. Every point used by a constraint is one row of `att`; the
    constraint types index into it. Drivers' signals are evaluated once on a time grid by
    `driver_values`.
    """

    mechanism: Mechanism
    case: LoadCase
    n_coords: int
    n_rows: int
    groups: tuple[ConstraintGroup, ...]
    length_scale: float
    att: Attachments
    pin_a: IntArray
    pin_b: IntArray
    pin_rows: IntArray
    slider_at: IntArray
    slider_guide: IntArray
    slider_body: IntArray
    slider_other: IntArray
    slider_normal: FloatArray
    slider_rows: IntArray
    cyl_base: IntArray
    cyl_rod: IntArray
    cyl_rows: IntArray
    cyl_names: tuple[str, ...]
    cyl_driven: NDArray[np.bool_]
    cyl_locked_length: FloatArray
    motor_a: IntArray
    motor_b: IntArray
    motor_phi0: FloatArray
    motor_rows: IntArray
    motor_names: tuple[str, ...]
    driver_names: tuple[str, ...]
    driver_rows: IntArray
    row_scale: FloatArray = field(repr=False)
    col_scale: FloatArray = field(repr=False)
    # Jacobian pattern: position-type usages (row, attachment, constant weight) and constants
    use_row: IntArray = field(repr=False, default_factory=lambda: np.zeros(0, np.int64))
    use_att: IntArray = field(repr=False, default_factory=lambda: np.zeros(0, np.int64))
    use_w: FloatArray = field(repr=False, default_factory=lambda: np.zeros((0, 2)))
    use_cyl: IntArray = field(repr=False, default_factory=lambda: np.zeros(0, np.int64))
    use_sl: IntArray = field(repr=False, default_factory=lambda: np.zeros(0, np.int64))
    const_flat: IntArray = field(repr=False, default_factory=lambda: np.zeros(0, np.int64))
    const_val: FloatArray = field(repr=False, default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        rows, atts, ws, cyl, sls = [], [], [], [], []

        def use(r: IntArray, a: IntArray, w: FloatArray, c: IntArray, sl: IntArray) -> None:
            keep = self.att.on[a]
            rows.append(r[keep])
            atts.append(a[keep])
            ws.append(w[keep])
            cyl.append(c[keep])
            sls.append(sl[keep])

        npin = len(self.pin_a)
        ex = np.tile([1.0, 0.0], (npin, 1))
        ey = np.tile([0.0, 1.0], (npin, 1))
        none = np.full(npin, -1)
        use(self.pin_rows[0::2], self.pin_a, ex, none, none)
        use(self.pin_rows[1::2], self.pin_a, ey, none, none)
        use(self.pin_rows[0::2], self.pin_b, -ex, none, none)
        use(self.pin_rows[1::2], self.pin_b, -ey, none, none)
        nsl = len(self.slider_at)
        isl = np.arange(nsl)
        nosl = np.full(nsl, -1)
        # slider rows: weights +-n_g, set per evaluation (the guide may rotate)
        use(self.slider_rows[0::2], self.slider_at, np.tile([1.0, 1.0], (nsl, 1)), nosl, isl)
        use(self.slider_rows[0::2], self.slider_guide, np.tile([-1.0, -1.0], (nsl, 1)), nosl, isl)
        ncyl = len(self.cyl_rows)
        idx = np.arange(ncyl)
        nocyl = np.full(ncyl, -1)
        use(self.cyl_rows, self.cyl_rod, np.tile([1.0, 1.0], (ncyl, 1)), idx, nocyl)
        use(self.cyl_rows, self.cyl_base, np.tile([-1.0, -1.0], (ncyl, 1)), idx, nocyl)
        self.use_row = _join(*rows)
        self.use_att = _join(*atts)
        self.use_w = np.concatenate(ws).reshape(-1, 2) if ws else np.zeros((0, 2))
        self.use_cyl = _join(*cyl)
        self.use_sl = _join(*sls)
        n = self.n_coords
        flat = [self.slider_rows[1::2] * n + 3 * self.slider_body + 2, self.motor_rows * n + 3 * self.motor_a + 2]
        vals = [np.ones(len(self.slider_body)), np.ones(len(self.motor_a))]
        ong = self.slider_other >= 0
        flat.append(self.slider_rows[1::2][ong] * n + 3 * self.slider_other[ong] + 2)
        vals.append(-np.ones(int(ong.sum())))
        onb = self.motor_b >= 0
        flat.append(self.motor_rows[onb] * n + 3 * self.motor_b[onb] + 2)
        vals.append(-np.ones(int(onb.sum())))
        self.const_flat = _join(*flat)
        self.const_val = np.concatenate(vals)

    # ------------------------------------------------------------------------------------------
    def group_of_row(self, row: int) -> ConstraintGroup:
        for g in self.groups:
            if g.rows.start <= row < g.rows.stop:
                return g
        raise IndexError(row)

    def driver_values(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Driver signals on ``times``: value, rate, acceleration, each (n_drivers, n_t)."""
        n = len(self.driver_names)
        vals = np.zeros((3, n, len(times)))
        for i, name in enumerate(self.driver_names):
            jet = self.case.drivers[name].evaluate(times)
            for k in range(3):
                vals[k, i] = jet[k]
        return vals[0], vals[1], vals[2]

    def _slider_geometry(self, q: FloatArray, pos: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Rotated guide normals n_g (k, 2), guide angles (k,) and d = P - P_g (k, 2)."""
        th_g = np.concatenate((q, _ZERO3))[np.where(self.slider_other >= 0, 3 * self.slider_other + 2, -1)]
        c, sn = np.cos(th_g), np.sin(th_g)
        n0 = self.slider_normal
        normal = np.stack([c * n0[:, 0] - sn * n0[:, 1], sn * n0[:, 0] + c * n0[:, 1]], axis=1)
        d = pos[self.slider_at] - pos[self.slider_guide]
        return normal, th_g, d

    def _n_cyl_driven(self) -> int:
        return int(np.count_nonzero(self.cyl_driven))

    def residual(self, q: FloatArray, drive: FloatArray) -> FloatArray:
        """``Phi(q, t)`` with the driver values ``drive`` (n_drivers,) at t."""
        phi = np.empty(self.n_rows)
        pos, _ = self.att.positions(q)
        d = pos[self.pin_a] - pos[self.pin_b]
        phi[self.pin_rows[0::2]] = d[:, 0]
        phi[self.pin_rows[1::2]] = d[:, 1]
        if len(self.slider_at):
            normal, th_g, d = self._slider_geometry(q, pos)
            phi[self.slider_rows[0::2]] = np.sum(normal * d, axis=1)
            phi[self.slider_rows[1::2]] = q[3 * self.slider_body + 2] - th_g
        length = np.linalg.norm(pos[self.cyl_rod] - pos[self.cyl_base], axis=1)
        target = self.cyl_locked_length.copy()
        n_cd = self._n_cyl_driven()
        target[self.cyl_driven] = drive[:n_cd]
        phi[self.cyl_rows] = length - target
        th_a = q[3 * self.motor_a + 2]
        th_b = np.where(self.motor_b >= 0, q[3 * np.maximum(self.motor_b, 0) + 2], 0.0)
        phi[self.motor_rows] = th_a - th_b - (drive[n_cd:] - self.motor_phi0)
        return phi

    def jacobian(self, q: FloatArray) -> FloatArray:
        """``Phi_q``, shape (n_rows, n_coords)."""
        rows, cols, vals = self._jacobian_triplets(q)
        n = self.n_coords
        flat = rows * n + cols
        J = np.bincount(flat, weights=vals, minlength=self.n_rows * n).astype(float)
        return np.asarray(J.reshape(self.n_rows, n))

    def _jacobian_triplets(self, q: FloatArray) -> tuple[IntArray, IntArray, FloatArray]:
        """(rows, columns, values) of ``Phi_q``; duplicates are to be summed."""
        pos, As = self.att.positions(q)
        w = self.use_w.copy()
        if len(self.cyl_rows):
            d = pos[self.cyl_rod] - pos[self.cyl_base]
            u = d / np.linalg.norm(d, axis=1)[:, None]
            is_cyl = self.use_cyl >= 0
            w[is_cyl] = w[is_cyl] * u[self.use_cyl[is_cyl]]
        extra_rows: IntArray = np.zeros(0, np.int64)
        extra_cols: IntArray = np.zeros(0, np.int64)
        extra_vals: FloatArray = np.zeros(0)
        if len(self.slider_at):
            normal, _, d = self._slider_geometry(q, pos)
            is_sl = self.use_sl >= 0
            w[is_sl] = w[is_sl] * normal[self.use_sl[is_sl]]
            # d(n_g . d)/d theta_g also turns the normal: perp(n_g) . d
            ong = self.slider_other >= 0
            extra_rows = self.slider_rows[0::2][ong]
            extra_cols = 3 * self.slider_other[ong] + 2
            extra_vals = (-normal[ong, 1] * d[ong, 0] + normal[ong, 0] * d[ong, 1])
        a = self.use_att
        As_u = As[a]
        n = self.n_coords
        r = self.use_row
        rows = np.concatenate([r, r, r, self.const_flat // n, extra_rows])
        cols = np.concatenate([self.att.col_x[a], self.att.col_y[a], self.att.col_t[a], self.const_flat % n, extra_cols])
        vals = np.concatenate([w[:, 0], w[:, 1], -w[:, 0] * As_u[:, 1] + w[:, 1] * As_u[:, 0], self.const_val, extra_vals])
        return rows, cols, vals

    def jacobian_sparse(self, q: FloatArray, *, scaled: bool = False) -> sp.csc_matrix:
        """``Phi_q`` as a sparse CSC matrix (duplicates summed); with ``scaled``, ``Dr J Dc``
        (rotation rows times L, rotation columns over L)."""
        rows, cols, vals = self._jacobian_triplets(q)
        n = self.n_coords
        if scaled:
            vals = vals * self.col_scale[cols] / self.row_scale[rows]
        return sp.csc_matrix((vals, (rows, cols)), shape=(self.n_rows, n))

    def velocity_rhs(self, rate: FloatArray) -> FloatArray:
        """``-Phi_t``: the driver rates (m/s, rad/s) in the driver rows, zero elsewhere."""
        rhs = np.zeros(self.n_rows)
        rhs[self.driver_rows] = rate
        return rhs

    def gamma(self, q: FloatArray, qd: FloatArray, accel: FloatArray) -> FloatArray:
        """Right-hand side of ``Phi_q qddot = gamma`` with driver accelerations ``accel``."""
        g = np.zeros(self.n_rows)
        pos, As = self.att.positions(q)
        quad = self.att.quadratic(qd, As)
        dquad = quad[self.pin_a] - quad[self.pin_b]
        g[self.pin_rows[0::2]] = -dquad[:, 0]
        g[self.pin_rows[1::2]] = -dquad[:, 1]
        if len(self.slider_at):
            # (n_g . d)'' = n_g'' . d + 2 n_g' . d' + n_g . d'' with n_g' = perp(n_g) w_g
            normal, _, d = self._slider_geometry(q, pos)
            w_g = np.concatenate((qd, _ZERO3))[np.where(self.slider_other >= 0, 3 * self.slider_other + 2, -1)]
            vel = self.att.velocities(qd, As)
            dv = vel[self.slider_at] - vel[self.slider_guide]
            dquad = quad[self.slider_at] - quad[self.slider_guide]
            perp_n_dv = -normal[:, 1] * dv[:, 0] + normal[:, 0] * dv[:, 1]
            g[self.slider_rows[0::2]] = (
                w_g**2 * np.sum(normal * d, axis=1) - 2 * w_g * perp_n_dv - np.sum(normal * dquad, axis=1)
            )
        if len(self.cyl_rows):
            d = pos[self.cyl_rod] - pos[self.cyl_base]
            length = np.linalg.norm(d, axis=1)
            u = d / length[:, None]
            vel = self.att.velocities(qd, As)
            dv = vel[self.cyl_rod] - vel[self.cyl_base]
            dq = quad[self.cyl_rod] - quad[self.cyl_base]
            udv = np.sum(u * dv, axis=1)
            g_cyl = -np.sum(u * dq, axis=1) - (np.sum(dv * dv, axis=1) - udv**2) / length
            n_cd = self._n_cyl_driven()
            g_cyl[self.cyl_driven] += accel[:n_cd]
            g[self.cyl_rows] = g_cyl
        g[self.motor_rows] = accel[self._n_cyl_driven():]
        return g

    def cylinder_lengths(self, q: FloatArray) -> FloatArray:
        pos, _ = self.att.positions(q)
        return np.asarray(np.linalg.norm(pos[self.cyl_rod] - pos[self.cyl_base], axis=1))

    def motor_angles(self, q: FloatArray) -> FloatArray:
        th_a = q[..., 3 * self.motor_a + 2]
        th_b = np.where(self.motor_b >= 0, q[..., 3 * np.maximum(self.motor_b, 0) + 2], 0.0)
        return np.asarray(th_a - th_b + self.motor_phi0)

    def scaled_residual(self, phi: FloatArray) -> FloatArray:
        """Residual with rotation rows times L: every entry in m."""
        return phi / self.row_scale


def compile_system(mech: Mechanism, case: LoadCase) -> ConstraintSystem:
    """Build the constraint arrays of ``mech`` in ``case`` (driven cylinders and motors from
    ``case.drivers``, locked cylinders at their assembly-pose length)."""
    index = {b.name: i for i, b in enumerate(mech.bodies)}
    L = mech.characteristic_length()
    att_body: list[int] = []
    att_s: list[tuple[float, float]] = []

    def attach(body: str | None, point: str) -> int:
        if body is None:
            xy = mech.points[point]
            att_body.append(-1)
            att_s.append((float(xy[0]), float(xy[1])))
        else:
            local = mech.bodies[index[body]].local_points[point]
            att_body.append(index[body])
            att_s.append((float(local[0]), float(local[1])))
        return len(att_body) - 1

    groups: list[ConstraintGroup] = []
    row = 0

    def add(name: str, kind: str, n: int, bodies: tuple[str, ...]) -> IntArray:
        nonlocal row
        groups.append(ConstraintGroup(name, kind, slice(row, row + n), bodies))
        rows = np.arange(row, row + n, dtype=np.int64)
        row += n
        return rows

    pa, pb, pin_rows = [], [], []
    for pin in mech.pins:
        pa.append(attach(pin.body, pin.point))
        pb.append(attach(pin.other, pin.point))
        pin_rows.append(add(pin.name, "pin", 2, (pin.body, pin.other or "ground")))
    sl, sl_guide, sl_body, sl_other, sl_n, sl_rows = [], [], [], [], [], []
    for slider in mech.sliders:
        sl.append(attach(slider.body, slider.point))
        # the guide line passes through the point's assembly-pose position, fixed in the guide
        xy = mech.points[slider.point]
        if slider.other is None:
            att_body.append(-1)
            att_s.append((float(xy[0]), float(xy[1])))
        else:
            com = mech.bodies[index[slider.other]].com
            att_body.append(index[slider.other])
            att_s.append((float(xy[0] - com[0]), float(xy[1] - com[1])))
        sl_guide.append(len(att_body) - 1)
        sl_body.append(index[slider.body])
        sl_other.append(index[slider.other] if slider.other is not None else -1)
        dx, dy = slider.direction
        sl_n.append((-dy, dx))
        sl_rows.append(add(slider.name, "slider", 2, (slider.body, slider.other or "ground")))
    cylinders = {c.name: c for c in mech.cylinders}
    driven_cyl = [n for n in case.drivers if n in cylinders]
    order = [*case.locked, *driven_cyl]
    cb, cr, c_rows, locked_len, driven_flags = [], [], [], [], []
    for name in order:
        cyl = cylinders[name]
        cb.append(attach(cyl.base_body, cyl.base))
        cr.append(attach(cyl.rod_body, cyl.rod_end))
        driven = name in case.drivers
        c_rows.append(add(name, "cylinder" if driven else "locked", 1, (cyl.base_body or "ground", cyl.rod_body or "ground")))
        locked_len.append(math.dist(mech.points[cyl.base], mech.points[cyl.rod_end]))
        driven_flags.append(driven)
    pins = {p.name: p for p in mech.pins}
    motors = [n for n in case.drivers if n in pins]
    m_a, m_b, m_phi0, m_rows = [], [], [], []
    for name in motors:
        pin = pins[name]
        assert pin.reference is not None
        m_a.append(index[pin.body])
        m_b.append(index[pin.other] if pin.other is not None else -1)
        p, r = mech.points[pin.point], mech.points[pin.reference]
        m_phi0.append(math.atan2(r[1] - p[1], r[0] - p[0]))
        m_rows.append(add(name, "motor", 1, (pin.body, pin.other or "ground")))
    n_rows = row
    n_coords = 3 * len(mech.bodies)
    row_scale = np.ones(n_rows)
    for g in groups:
        if g.kind == "motor":
            row_scale[g.rows] = 1.0 / L
        if g.kind == "slider":
            row_scale[g.rows.start + 1] = 1.0 / L
    col_scale = np.ones(n_coords)
    col_scale[2::3] = 1.0 / L
    cyl_rows = _join(*c_rows)
    driven_arr = np.asarray(driven_flags, dtype=bool)
    driver_rows = _join(cyl_rows[driven_arr], *m_rows)
    ints = lambda v: np.asarray(v, dtype=np.int64)  # noqa: E731
    return ConstraintSystem(
        mechanism=mech,
        case=case,
        n_coords=n_coords,
        n_rows=n_rows,
        groups=tuple(groups),
        length_scale=L,
        att=Attachments(ints(att_body), np.asarray(att_s, dtype=float).reshape(-1, 2)),
        pin_a=ints(pa),
        pin_b=ints(pb),
        pin_rows=_join(*pin_rows),
        slider_at=ints(sl),
        slider_guide=ints(sl_guide),
        slider_body=ints(sl_body),
        slider_other=ints(sl_other),
        slider_normal=np.asarray(sl_n, dtype=float).reshape(-1, 2),
        slider_rows=_join(*sl_rows),
        cyl_base=ints(cb),
        cyl_rod=ints(cr),
        cyl_rows=cyl_rows,
        cyl_names=tuple(order),
        cyl_driven=driven_arr,
        cyl_locked_length=np.asarray(locked_len, dtype=float),
        motor_a=ints(m_a),
        motor_b=ints(m_b),
        motor_phi0=np.asarray(m_phi0, dtype=float),
        motor_rows=_join(*m_rows),
        motor_names=tuple(motors),
        driver_names=(*driven_cyl, *motors),
        driver_rows=driver_rows,
        row_scale=row_scale,
        col_scale=col_scale,
    )


# ---------------------------------------------------------------------------------------------
# linear algebra on the scaled Jacobian
_GETRS = sla.lapack.dgetrs


class ScaledLU:
    """LU factors of ``Dr J Dc`` (rows scaled to m, rotation columns to m) with its rcond."""

    __slots__ = ("lu", "piv", "rcond", "row_scale", "col_scale")

    def __init__(self, J: FloatArray, row_scale: FloatArray, col_scale: FloatArray) -> None:
        scaled = (J / row_scale[:, None]) * col_scale[None, :]
        # row_scale holds 1/L for rotation rows: dividing multiplies them by L (entries -> 1)
        self.row_scale = row_scale
        self.col_scale = col_scale
        anorm = float(np.max(np.sum(np.abs(scaled), axis=0))) if scaled.size else 0.0
        lu, piv, info = sla.lapack.dgetrf(scaled)
        self.lu, self.piv = lu, piv
        if info > 0 or anorm == 0.0:
            self.rcond = 0.0
        else:
            rcond, _ = sla.lapack.dgecon(lu, anorm, norm="1")
            self.rcond = float(rcond)

    def solve(self, b: FloatArray) -> FloatArray:
        """``x`` with ``J x = b``."""
        y, _ = _GETRS(self.lu, self.piv, b / self.row_scale, trans=0)
        return np.asarray(y * self.col_scale)

    def solve_transposed(self, b: FloatArray) -> FloatArray:
        """``x`` with ``J^T x = b``."""
        y, _ = _GETRS(self.lu, self.piv, b * self.col_scale, trans=1)
        return np.asarray(y / self.row_scale)


class SparseScaledLU:
    """SuperLU factors of the scaled sparse Jacobian, with the same interface as `ScaledLU`.

    ``rcond`` is screened cheaply by the ratio of the smallest to the largest pivot of U; only
    when that ratio is below 1e-3 is the 1-norm condition estimated (``onenormest`` of the
    inverse, a few extra solves).
    """

    __slots__ = ("lu", "rcond", "row_scale", "col_scale")

    def __init__(self, scaled: sp.csc_matrix, row_scale: FloatArray, col_scale: FloatArray) -> None:
        """``scaled`` is the already scaled Jacobian ``Dr J Dc`` (`jacobian_sparse` with ``scaled``)."""
        self.row_scale = row_scale
        self.col_scale = col_scale
        try:
            self.lu = spla.splu(scaled)
        except RuntimeError:  # exactly singular
            self.lu = None
            self.rcond = 0.0
            return
        pivots = np.abs(self.lu.U.diagonal())
        ratio = float(pivots.min() / pivots.max()) if pivots.size and pivots.max() > 0 else 0.0
        if ratio >= 1e-3:
            self.rcond = ratio
            return
        n = scaled.shape[0]
        lu = self.lu
        inverse = spla.LinearOperator(
            (n, n), matvec=lambda x: lu.solve(np.asarray(x, dtype=float).ravel()),
            rmatvec=lambda x: lu.solve(np.asarray(x, dtype=float).ravel(), trans="T"), dtype=float,
        )
        anorm = float(abs(scaled).sum(axis=0).max())
        self.rcond = float(1.0 / (anorm * spla.onenormest(inverse)))

    def solve(self, b: FloatArray) -> FloatArray:
        """``x`` with ``J x = b``."""
        assert self.lu is not None
        return np.asarray(self.lu.solve(b / self.row_scale) * self.col_scale)

    def solve_transposed(self, b: FloatArray) -> FloatArray:
        """``x`` with ``J^T x = b``."""
        assert self.lu is not None
        return np.asarray(self.lu.solve(b * self.col_scale, trans="T") / self.row_scale)


def factorize(system: ConstraintSystem, q: FloatArray, sparse: bool) -> ScaledLU | SparseScaledLU:
    """Factorize the scaled Jacobian at ``q``, dense or sparse."""
    if sparse:
        return SparseScaledLU(system.jacobian_sparse(q, scaled=True), system.row_scale, system.col_scale)
    return ScaledLU(system.jacobian(q), system.row_scale, system.col_scale)


def _scaled(system: ConstraintSystem, J: FloatArray) -> FloatArray:
    return (J / system.row_scale[:, None]) * system.col_scale[None, :]


def _involved(system: ConstraintSystem, vector: FloatArray, threshold: float = 0.2) -> list[str]:
    """Names of constraint groups whose rows carry a large share of a left singular vector."""
    weights = []
    for g in system.groups:
        weights.append((float(np.linalg.norm(vector[g.rows])), g.name))
    top = max((w for w, _ in weights), default=0.0)
    return [name for w, name in sorted(weights, reverse=True) if w >= threshold * top and w > 0]


# ---------------------------------------------------------------------------------------------
# topology: loops for messages
def independent_loops(mech: Mechanism) -> list[list[str]]:
    """Fundamental loops of the body-joint graph, each as the list of its joint/cylinder names."""
    edges: list[tuple[str, str, str]] = []
    for pin in mech.pins:
        edges.append((pin.name, pin.body, pin.other or "ground"))
    for s in mech.sliders:
        edges.append((s.name, s.body, s.other or "ground"))
    for c in mech.cylinders:
        edges.append((c.name, c.base_body or "ground", c.rod_body or "ground"))
    parent: dict[str, tuple[str, str] | None] = {"ground": None}
    adjacency: dict[str, list[tuple[str, str]]] = {}
    for name, a, b in edges:
        adjacency.setdefault(a, []).append((name, b))
        adjacency.setdefault(b, []).append((name, a))
    tree_edges: set[str] = set()
    roots = ["ground", *[b.name for b in mech.bodies]]
    for root in roots:
        if root in parent and root != "ground":
            continue
        parent.setdefault(root, None)
        queue = [root]
        while queue:
            node = queue.pop(0)
            for name, other in adjacency.get(node, []):
                if other not in parent:
                    parent[other] = (name, node)
                    tree_edges.add(name)
                    queue.append(other)

    def path_to_root(node: str) -> list[tuple[str, str]]:
        out = []
        while parent.get(node) is not None:
            edge = parent[node]
            assert edge is not None
            out.append((edge[0], node))
            node = edge[1]
        return out

    loops = []
    for name, a, b in edges:
        if name in tree_edges:
            continue
        pa, pb = path_to_root(a), path_to_root(b)
        ea = [e for e, _ in pa]
        eb = [e for e, _ in pb]
        common = set(ea) & set(eb)
        # a -> common ancestor -> b along the tree, then back to a through the closing edge
        loop = [e for e in ea if e not in common] + [e for e in reversed(eb) if e not in common] + [name]
        loops.append(loop)
    return loops


# ---------------------------------------------------------------------------------------------
def check_mobility(system: ConstraintSystem, q: FloatArray) -> int:
    """Check that the drivers match the degrees of freedom; return the number of DOF.

    Raises
    ------
    KinematicsError
        For redundant (over-constraining) joints, too many or too few drivers, naming them.
    """
    J = _scaled(system, system.jacobian(q))
    passive = [g for g in system.groups if g.kind in ("pin", "slider")]
    drivers = [g for g in system.groups if g.kind not in ("pin", "slider")]
    p_rows = np.concatenate([np.arange(g.rows.start, g.rows.stop) for g in passive]) if passive else np.zeros(0, int)
    n = system.n_coords
    tol = 1e-9

    def rank(rows: NDArray[np.int64]) -> tuple[int, FloatArray, FloatArray]:
        if len(rows) == 0:
            return 0, np.zeros(0), np.zeros((0, 0))
        U, s, _ = np.linalg.svd(J[rows], full_matrices=True)
        r = int(np.sum(s > tol * max(s[0], 1.0)))
        return r, s, U

    r_passive, _, U = rank(p_rows)
    if r_passive < len(p_rows):
        null = U[:, r_passive]
        vector = np.zeros(system.n_rows)
        vector[p_rows] = null
        names = _involved(system, vector)
        raise KinematicsError(
            f"mechanism '{system.mechanism.name}' is over-constrained in the assembly pose of the file: "
            f"{len(p_rows) - r_passive} joint equation(s) are redundant, so rigid-body joint forces are not "
            f"unique; remove or replace a pin (e.g. by a slider) among {', '.join(names)}, or, if that pose is a "
            "dead-centre (singular) position, draw the file pose away from it",
            where=names,
        )
    dof = n - r_passive
    names = [g.name for g in drivers]
    if len(drivers) > dof:
        raise KinematicsError(
            f"case '{system.case.name}': too many drivers: the mechanism has {dof} degree(s) of freedom but "
            f"{len(drivers)} drivers and locks ({', '.join(names)}); unlock or undrive {len(drivers) - dof} of them",
            where=names,
        )
    if len(drivers) < dof:
        raise KinematicsError(
            f"case '{system.case.name}': too few drivers: the mechanism has {dof} degree(s) of freedom but only "
            f"{len(drivers)} drivers and locks ({', '.join(names) or 'none'}); drive or lock {dof - len(drivers)} more "
            "(a cylinder, or a pin with a reference point)",
            where=names,
        )
    # every driver must remove one more degree of freedom
    rows = list(p_rows)
    current = r_passive
    for g in drivers:
        trial = np.asarray([*rows, *range(g.rows.start, g.rows.stop)], dtype=np.int64)
        r, _, U = rank(trial)
        if r > current:
            rows = list(trial)
            current = r
            continue
        vector = np.zeros(system.n_rows)
        vector[trial] = U[:, r]
        involved = [name for name in _involved(system, vector, 0.05) if name in names]
        others = [name for name in involved if name != g.name]
        raise KinematicsError(
            f"case '{system.case.name}': driver {g.name} does not control an independent motion in the "
            f"assembly pose: it fixes what {', '.join(others) or 'the joints'} already fix, so "
            f"{n - current} degree(s) of freedom stay undriven; drive another joint or cylinder",
            where=[g.name, *others],
        )
    return dof


def check_strokes(system: ConstraintSystem, times: FloatArray, values: FloatArray, slack: float) -> None:
    """Raise `KinematicsError` at the first time a driven cylinder length leaves its stroke."""
    mech = system.mechanism
    for i, name in enumerate(system.driver_names):
        if name not in system.cyl_names:
            continue
        cyl = mech.cylinder(name)
        lo, hi = cyl.min_length - slack, cyl.max_length + slack
        bad = (values[i] < lo) | (values[i] > hi) | ~np.isfinite(values[i])
        if np.any(bad):
            k = int(np.argmax(bad))
            raise KinematicsError(
                f"cylinder '{name}': length signal {values[i, k] * 1e3:.6g} mm is outside its stroke "
                f"[{cyl.min_length * 1e3:.6g}, {cyl.max_length * 1e3:.6g}] mm",
                time=float(times[k]),
                where=[name],
            )


def check_locked(system: ConstraintSystem, slack: float) -> None:
    mech = system.mechanism
    for name, driven, length in zip(system.cyl_names, system.cyl_driven, system.cyl_locked_length):
        if driven:
            continue
        cyl = mech.cylinder(name)
        if not (cyl.min_length - slack <= length <= cyl.max_length + slack):
            raise KinematicsError(
                f"cylinder '{name}' is locked at its assembly-pose length {length * 1e3:.6g} mm, outside its "
                f"stroke [{cyl.min_length * 1e3:.6g}, {cyl.max_length * 1e3:.6g}] mm",
                where=[name],
            )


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
    q0 = system.mechanism.assembly_pose() if q_guess is None else q_guess
    values, rates, accels = system.driver_values(times)
    check_strokes(system, times, values, opts.stroke_slack)
    check_locked(system, opts.stroke_slack)
    check_mobility(system, q0)
    q, iterations = assemble(system, q0, values[:, 0], opts)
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
    n = system.n_coords
    q = np.zeros((len(grid), n))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    total = 0
    with threadpool_limits(1, "blas"):  # small dense factorizations: one thread is faster
        for state in iterate_motion(system, grid, options):
            q[state.index], qd[state.index], qdd[state.index] = state.q, state.qd, state.qdd
            total += state.newton_iterations
    return KinematicMotion(system=system, time=grid, q=q, qd=qd, qdd=qdd, newton_iterations=total)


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

"""The compiled constraint system of a planar mechanism: `compile_system` -> `ConstraintSystem`.

Rows, scaling and the solver settings (`KinematicsOptions`) of `flexdyn.kinematics.planar`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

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
        """Global positions (k, 2) and ``A s`` (k, 2); for ground points ``A s = s``. Stacked
        coordinates ``q`` (..., n) give (..., k, 2)."""
        qe = _with_ground(q)
        theta = qe[..., self._it]
        c, sn = np.cos(theta), np.sin(theta)
        sx, sy = self.s[:, 0], self.s[:, 1]
        As = np.empty(theta.shape + (2,))
        As[..., 0] = c * sx - sn * sy
        As[..., 1] = sn * sx + c * sy
        pos = np.empty_like(As)
        pos[..., 0] = qe[..., self._ix] + As[..., 0]
        pos[..., 1] = qe[..., self._iy] + As[..., 1]
        return pos, As

    def velocities(self, qd: FloatArray, As: FloatArray) -> FloatArray:
        """Global velocities (k, 2): ``r' + B s theta'`` with ``B s = perp(A s)`` (stacked as
        `positions`)."""
        qe = _with_ground(qd)
        w = qe[..., self._it]
        v = np.empty_like(As)
        v[..., 0] = qe[..., self._ix] - As[..., 1] * w
        v[..., 1] = qe[..., self._iy] + As[..., 0] * w
        return v

    def quadratic(self, qd: FloatArray, As: FloatArray) -> FloatArray:
        """Velocity-dependent acceleration ``-A s theta'^2`` (k, 2) (stacked as `positions`)."""
        w = _with_ground(qd)[..., self._it]
        return -As * (w * w)[..., None]

    def subset(self, index: IntArray) -> Attachments:
        return Attachments(self.body[index], self.s[index])


def _with_ground(q: FloatArray) -> FloatArray:
    """``q`` (..., n) extended by the ground's three zero coordinates (..., n + 3)."""
    if q.ndim == 1:
        return np.concatenate((q, _ZERO3))
    return np.concatenate((q, np.zeros(q.shape[:-1] + (3,))), axis=-1)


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

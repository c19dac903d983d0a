"""Discretisation of a spatial `FlexibleSystem` on the Lie group (R^3 x SO(3))^n.

Every node has a position x (m) and a frame Lambda; the tangent DOFs per node are
``[dx (3), dpsi (3)]`` (global translation, body-frame spin) and the velocities
``[xdot, Omega]`` (Omega in the node frame). Beam nodes: one per element end; rigid bodies: one
node at the centre of mass, frame = body frame (aligned with the global axes at t = 0).

Mass: translational consistent beam mass (constant), rotary inertia of the sections lumped at
the nodes (half an element each), rigid bodies ``m I`` and ``J``; the rotational equations
``J Omegadot + Omega x J Omega = moments`` add the gyroscopic term and its velocity tangent.

Constraints (Lagrange multipliers, index 3): point coincidence (3 rows), revolute axis
alignment (2 rows: two unit vectors of ``a`` normal to the axis stay normal to the axis of
``b``), and an angle row ``sin(phi - phi_p(t)) = 0`` for a prescribed revolute or a clamp
(clamp: axis z, phi_p = 0). A joint to ground at a beam end or body centre fixes its
translations by elimination. The constraint Hessian terms are left out of the Newton matrix
(quasi-Newton; convergence stays fast because they are O(h^2) against the mass term).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.nonlinear import beam3d
from flexdyn.nonlinear.model import Anchor, AppliedTorque, FlexibleSystem, PrescribedAngle
from flexdyn.nonlinear.rotations import exp_so3, hat, log_so3
from flexdyn.nonlinear.signals import Signal

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(slots=True)
class State3D:
    """Configuration: positions (n_nodes, 3) m and frames (n_nodes, 3, 3)."""

    x: FloatArray
    R: FloatArray


@dataclass(frozen=True, slots=True)
class _Joint3D:
    name: str
    node_b: int
    d_b: FloatArray  # offset in b's frame
    node_a: int  # -1 = ground
    d_a: FloatArray
    ground_point: FloatArray
    axis_a: FloatArray  # joint axis in a's frame (ground: global)
    u1_a: FloatArray
    u2_a: FloatArray
    axis_b: FloatArray  # the same axis in b's frame
    v1_b: FloatArray  # u1 in b's frame at the reference pose
    position_rows: int  # first row of the 3 position rows, or -1 (eliminated)
    axis_rows: int  # first of 2 axis rows, or -1 (clamp handled as revolute + angle)
    angle_row: int  # -1 when the angle is free or torque driven
    signal: Signal | None
    torque: Signal | None


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _frame(x_axis: FloatArray, y_hint: tuple[float, ...] | None) -> FloatArray:
    ex = x_axis / np.linalg.norm(x_axis)
    if y_hint is not None:
        y = np.asarray(y_hint, dtype=float)
    else:
        y = np.cross([0.0, 0.0, 1.0], ex)
        if np.linalg.norm(y) < 1e-8:
            y = np.array([0.0, 1.0, 0.0])
    y = y - (y @ ex) * ex
    if np.linalg.norm(y) < 1e-10:
        raise ModelError(f"beam y_axis {y_hint!r} is parallel to the beam axis {tuple(ex)}")
    ey = y / np.linalg.norm(y)
    return np.column_stack((ex, ey, np.cross(ex, ey)))


def _normals(axis: FloatArray) -> tuple[FloatArray, FloatArray]:
    a = axis / np.linalg.norm(axis)
    trial = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u1 = trial - (trial @ a) * a
    u1 /= np.linalg.norm(u1)
    return u1, np.cross(a, u1)


class System3D:
    """The discretised spatial system: implements the integrator's `MechanicalProblem`."""

    reuse_tangent = True

    def __init__(self, model: FlexibleSystem) -> None:
        if model.dim != 3:
            raise ModelError(f"system '{model.name}': System3D needs dim = 3, got {model.dim}")
        self.model = model
        pc = ProblemCollector()
        X: list[FloatArray] = []
        F: list[FloatArray] = []
        labels: list[str] = []
        conn: list[tuple[int, int]] = []
        props: list[tuple[float, ...]] = []
        self.beam_elements: dict[str, slice] = {}
        self.beam_nodes: dict[str, IntArray] = {}
        self.element_labels: list[str] = []
        for beam in model.beams:
            p = beam.props
            x0 = np.asarray(beam.start, dtype=float)
            x1 = np.asarray(beam.end, dtype=float)
            try:
                frame = _frame(x1 - x0, beam.y_axis)
            except ModelError as exc:
                pc.add(f"beam '{beam.name}': {exc}")
                continue
            n = beam.n_elements
            first = len(X)
            for i in range(n + 1):
                X.append(x0 + (x1 - x0) * i / n)
                F.append(frame)
                labels.append(f"beam '{beam.name}' node {i} (s = {beam.length * i / n:.4g} m)")
            e0 = len(conn)
            for i in range(n):
                conn.append((first + i, first + i + 1))
                if p.GAz <= 0 or p.EIy <= 0 or p.GJ <= 0:
                    pc.add(f"beam '{beam.name}': a 3D beam needs GAz, EIy and GJ > 0 (give a section or full properties)")
                props.append((beam.length / n, p.EA, p.GAy, p.GAz, p.GJ, p.EIy, p.EIz, p.rhoA, p.rhoJ, p.rhoIy, p.rhoIz))
                self.element_labels.append(f"beam '{beam.name}' element {i}")
            self.beam_elements[beam.name] = slice(e0, len(conn))
            self.beam_nodes[beam.name] = np.arange(first, first + n + 1)
        self.body_node: dict[str, int] = {}
        for body in model.bodies:
            self.body_node[body.name] = len(X)
            X.append(np.asarray(body.position, dtype=float))
            F.append(np.eye(3))
            labels.append(f"rigid body '{body.name}'")
        pc.raise_if_any()
        self.n_nodes = len(X)
        self.n_tan = 6 * self.n_nodes
        self.node_X0 = np.asarray(X, dtype=float).reshape(-1, 3)
        self.node_R0 = np.asarray(F, dtype=float).reshape(-1, 3, 3)
        self.node_labels = labels
        self.conn = np.asarray(conn, dtype=np.int64).reshape(-1, 2)
        pr = np.asarray(props, dtype=float).reshape(-1, 11)
        self.L0 = pr[:, 0].copy()
        self.CN = pr[:, 1:4].copy()
        self.CM = pr[:, 4:7].copy()
        rhoA = pr[:, 7]
        rot_line = pr[:, 8:11]
        c = self.conn
        self.edofs = np.concatenate([6 * c[:, :1] + np.arange(6), 6 * c[:, 1:] + np.arange(6)], axis=1)
        n = self.n_tan
        M = np.zeros((n, n))
        for e, (a, b) in enumerate(c):
            m = rhoA[e] * self.L0[e]
            for k in range(3):
                ia, ib = 6 * a + k, 6 * b + k
                M[ia, ia] += m / 3.0
                M[ib, ib] += m / 3.0
                M[ia, ib] += m / 6.0
                M[ib, ia] += m / 6.0
            for node in (a, b):
                M[6 * node + 3: 6 * node + 6, 6 * node + 3: 6 * node + 6] += np.diag(rot_line[e] * self.L0[e] / 2.0)
        for body in model.bodies:
            k = self.body_node[body.name]
            M[6 * k: 6 * k + 3, 6 * k: 6 * k + 3] += body.mass * np.eye(3)
            M[6 * k + 3: 6 * k + 6, 6 * k + 3: 6 * k + 6] += body.inertia_tensor()
        for pm in model.point_masses:
            node, off = self.anchor(pm.at)
            if np.any(off):
                pc.add(f"point mass '{pm.name}': at an offset of rigid body '{pm.at.body}'; add it to the body instead")
                continue
            M[6 * node: 6 * node + 3, 6 * node: 6 * node + 3] += pm.mass * np.eye(3)
            M[6 * node + 3: 6 * node + 6, 6 * node + 3: 6 * node + 6] += pm.inertia * np.eye(3)
        pc.raise_if_any()
        self.mass = M
        self.node_J = np.array([M[6 * i + 3: 6 * i + 6, 6 * i + 3: 6 * i + 6] for i in range(self.n_nodes)])
        gvec = np.zeros(n)
        for k in range(3):
            gvec[k::6] = model.gravity[k]
        self.f_gravity = M @ gvec

        fixed: list[int] = []
        self.joints3d: list[_Joint3D] = []
        row = 0
        for j in model.joints:
            nb, db = self.anchor(j.b)
            Rb0 = self.node_R0[nb]
            axis_g = np.asarray(j.axis, dtype=float) / np.linalg.norm(j.axis)
            if j.kind == "clamp":
                axis_g = np.array([0.0, 0.0, 1.0])
            if j.a is None:
                na, da = -1, np.zeros(3)
                Ra0 = np.eye(3)
            else:
                na, da = self.anchor(j.a)
                Ra0 = self.node_R0[na]
            axis_a = Ra0.T @ axis_g
            u1, u2 = _normals(axis_a)
            axis_b = Rb0.T @ axis_g
            v1 = Rb0.T @ (Ra0 @ u1)
            ground_pt = self.node_X0[nb] + Rb0 @ db
            if j.a is None and not np.any(db):
                for k in range(3):
                    if 6 * nb + k in fixed:
                        pc.add(f"joint '{j.name}': {self.describe_dof(6 * nb + k)} is already fixed")
                    fixed.append(6 * nb + k)
                prow = -1
            else:
                prow = row
                row += 3
            arow = row
            row += 2
            signal = None
            torque = None
            angle_row = -1
            if j.kind == "clamp":
                angle_row = row
                row += 1
            elif isinstance(j.drive, PrescribedAngle):
                signal = j.drive.signal
                angle_row = row
                row += 1
            elif isinstance(j.drive, AppliedTorque):
                torque = j.drive.signal
            self.joints3d.append(_Joint3D(j.name, nb, db, na, da, ground_pt, axis_a, u1, u2, axis_b, v1, prow, arow,
                                          angle_row, signal, torque))
        pc.raise_if_any()
        self.n_con = row
        self.fixed_dofs = np.asarray(sorted(fixed), dtype=np.int64)
        self.free = np.asarray([i for i in range(n) if i not in set(fixed)], dtype=np.int64)
        self.mass_free = M[np.ix_(self.free, self.free)].copy()
        nf = len(self.free)
        fmap = np.full(n, nf, dtype=np.int64)
        fmap[self.free] = np.arange(nf)
        fe = fmap[self.edofs]
        self._kidx = (fe[:, :, None] * (nf + 1) + fe[:, None, :]).ravel()
        Lc = max([b.length for b in model.beams] + [1.0])
        self.dof_scale = np.tile([Lc, Lc, Lc, 1.0, 1.0, 1.0], self.n_nodes)
        self._loads = []
        for ld in model.loads:
            node, off = self.anchor(ld.at)
            mom = np.zeros(3) if not isinstance(ld.moment, tuple) else np.asarray(ld.moment, dtype=float)
            self._loads.append((node, off, np.asarray(ld.force, dtype=float), mom, ld.scale))
        self._K_cache: FloatArray | None = None

    # ---- anchors -------------------------------------------------------------------------------
    def anchor(self, a: Anchor) -> tuple[int, FloatArray]:
        if a.body in self.beam_nodes:
            nodes = self.beam_nodes[a.body]
            return int(nodes[0] if a.end == "start" else nodes[-1]), np.zeros(3)
        k = self.body_node[a.body]
        return k, (np.asarray(a.offset, dtype=float) if a.offset else np.zeros(3))

    def anchor_positions(self, q_hist: object, a: Anchor) -> FloatArray:
        """Positions (n_t, 3) m of anchor ``a`` over a history (list or stacked `State3D`)."""
        node, d = self.anchor(a)
        xs, Rs = self._stacked(q_hist)
        return np.asarray(xs[:, node] + Rs[:, node] @ d, dtype=float)

    def _stacked(self, q_hist: object) -> tuple[FloatArray, FloatArray]:
        if isinstance(q_hist, State3D):
            return q_hist.x[None], q_hist.R[None]
        pair: tuple[FloatArray, FloatArray] = q_hist  # type: ignore[assignment]
        return pair[0], pair[1]

    # ---- MechanicalProblem -----------------------------------------------------------------------
    def initial_state(self) -> tuple[State3D, FloatArray]:
        return State3D(x=self.node_X0.copy(), R=self.node_R0.copy()), np.zeros(self.n_tan)

    def integrate(self, q: State3D, dq: FloatArray) -> State3D:
        d = dq.reshape(-1, 6)
        return State3D(x=q.x + d[:, :3], R=q.R @ exp_so3(d[:, 3:]))

    def impose(self, q: State3D, v: FloatArray, vdot: FloatArray, t: float) -> None:
        if len(self.fixed_dofs):
            nodes, comps = np.divmod(self.fixed_dofs, 6)
            q.x[nodes, comps] = self.node_X0[nodes, comps]
            v[self.fixed_dofs] = 0.0
            vdot[self.fixed_dofs] = 0.0

    def external_force(self, q: State3D, t: float) -> FloatArray:
        f = self.f_gravity.copy()
        for j in self.joints3d:
            if j.torque is None:
                continue
            tau = j.torque(t)[0]
            Ra = q.R[j.node_a] if j.node_a >= 0 else np.eye(3)
            axis_global = Ra @ j.axis_a
            f[6 * j.node_b + 3: 6 * j.node_b + 6] += tau * (q.R[j.node_b].T @ axis_global)
            if j.node_a >= 0:
                f[6 * j.node_a + 3: 6 * j.node_a + 6] -= tau * j.axis_a
        for node, off, force, mom, scale in self._loads:
            k = scale(t)[0] if scale is not None else 1.0
            f[6 * node: 6 * node + 3] += k * force
            R = q.R[node]
            f[6 * node + 3: 6 * node + 6] += k * (R.T @ mom + np.cross(off, R.T @ force))
        # gyroscopic moments -Omega x J Omega are added in evaluate
        return f

    def _element_states(self, q: State3D) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        a, b = self.conn[:, 0], self.conn[:, 1]
        return q.x[a], q.x[b], q.R[a], q.R[b]

    def internal_force(self, q: State3D, *, tangent: bool) -> tuple[FloatArray, FloatArray | None]:
        n = self.n_tan
        if not len(self.conn):
            return np.zeros(n), (np.zeros((len(self.free),) * 2) if tangent else None)
        xa, xb, Ra, Rb = self._element_states(q)
        fe = beam3d.internal_forces(xa, xb, Ra, Rb, self.L0, self.CN, self.CM)
        F = np.bincount(self.edofs.ravel(), weights=fe.ravel(), minlength=n)
        K: FloatArray | None = None
        if tangent:
            nf = len(self.free)
            Ke = beam3d.tangent(xa, xb, Ra, Rb, self.L0, self.CN, self.CM, self.L0)
            K = np.asarray(np.bincount(self._kidx, weights=Ke.ravel(), minlength=(nf + 1) ** 2), dtype=float
                           ).reshape(nf + 1, nf + 1)[:nf, :nf]
        return np.asarray(F, dtype=float), K

    def _gyroscopic(self, v: FloatArray, tangent: bool) -> tuple[FloatArray, FloatArray | None]:
        Om = v.reshape(-1, 6)[:, 3:]
        JO = np.einsum("nij,nj->ni", self.node_J, Om)
        g = np.zeros(self.n_tan)
        g.reshape(-1, 6)[:, 3:] = np.cross(Om, JO)
        if not tangent:
            return g, None
        C = np.zeros((self.n_tan, self.n_tan))
        blocks = hat(Om) @ self.node_J - hat(JO)
        for i in range(self.n_nodes):
            C[6 * i + 3: 6 * i + 6, 6 * i + 3: 6 * i + 6] = blocks[i]
        return g, C[np.ix_(self.free, self.free)]

    # constraints -------------------------------------------------------------------------------
    def _point(self, q: State3D, node: int, d: FloatArray) -> FloatArray:
        return np.asarray(q.x[node] + q.R[node] @ d, dtype=float)

    def joint_angle_state(self, q: State3D, j: _Joint3D) -> float:
        Ra = q.R[j.node_a] if j.node_a >= 0 else np.eye(3)
        w = q.R[j.node_b] @ j.v1_b
        return math.atan2(float((Ra @ j.u2_a) @ w), float((Ra @ j.u1_a) @ w))

    def constraint_values(self, q: State3D, t: float) -> FloatArray:
        g = np.zeros(self.n_con)
        for j in self.joints3d:
            Ra = q.R[j.node_a] if j.node_a >= 0 else np.eye(3)
            Rb = q.R[j.node_b]
            if j.position_rows >= 0:
                pa = self._point(q, j.node_a, j.d_a) if j.node_a >= 0 else j.ground_point
                g[j.position_rows: j.position_rows + 3] = self._point(q, j.node_b, j.d_b) - pa
            hb = Rb @ j.axis_b
            g[j.axis_rows] = (Ra @ j.u1_a) @ hb
            g[j.axis_rows + 1] = (Ra @ j.u2_a) @ hb
            if j.angle_row >= 0:
                phi_p = j.signal(t)[0] if j.signal is not None else 0.0
                w = Rb @ j.v1_b
                c1, c2 = (Ra @ j.u1_a) @ w, (Ra @ j.u2_a) @ w
                g[j.angle_row] = c2 * math.cos(phi_p) - c1 * math.sin(phi_p)
        return g

    def constraint_jacobian_full(self, q: State3D, t: float = 0.0) -> FloatArray:
        G = np.zeros((self.n_con, self.n_tan))
        for j in self.joints3d:
            na, nb = j.node_a, j.node_b
            Ra = q.R[na] if na >= 0 else np.eye(3)
            Rb = q.R[nb]
            if j.position_rows >= 0:
                r = j.position_rows
                G[r: r + 3, 6 * nb: 6 * nb + 3] += np.eye(3)
                G[r: r + 3, 6 * nb + 3: 6 * nb + 6] += -Rb @ hat(j.d_b)
                if na >= 0:
                    G[r: r + 3, 6 * na: 6 * na + 3] -= np.eye(3)
                    G[r: r + 3, 6 * na + 3: 6 * na + 6] -= -Ra @ hat(j.d_a)

            def dot_rows(ua: FloatArray, wb: FloatArray) -> tuple[FloatArray, FloatArray]:
                # d/dpsi_b (Ra ua).(Rb wb) = -(Ra ua)^T Rb hat(wb) = wb x (Rb^T Ra ua);
                # d/dpsi_a = -(Rb wb)^T Ra hat(ua) = ua x (Ra^T Rb wb)
                return _cross(wb, Rb.T @ (Ra @ ua)), _cross(ua, Ra.T @ (Rb @ wb))

            for k, ua in enumerate((j.u1_a, j.u2_a)):
                db_, da_ = dot_rows(ua, j.axis_b)
                G[j.axis_rows + k, 6 * nb + 3: 6 * nb + 6] += db_
                if na >= 0:
                    G[j.axis_rows + k, 6 * na + 3: 6 * na + 6] += da_
            if j.angle_row >= 0:
                phi_p = j.signal(t)[0] if j.signal is not None else 0.0
                db1, da1 = dot_rows(j.u1_a, j.v1_b)
                db2, da2 = dot_rows(j.u2_a, j.v1_b)
                cp, sp = math.cos(phi_p), math.sin(phi_p)
                G[j.angle_row, 6 * nb + 3: 6 * nb + 6] += cp * db2 - sp * db1
                if na >= 0:
                    G[j.angle_row, 6 * na + 3: 6 * na + 6] += cp * da2 - sp * da1
        return G

    def constraint_jacobian(self, q: State3D) -> FloatArray:
        return self.constraint_jacobian_full(q, self._t_last)[:, self.free]

    _t_last = 0.0

    def constraint_acceleration_rhs(self, q: State3D, v: FloatArray, t: float) -> FloatArray:
        """-(d^2/ds^2) g(q exp(s v), t + s) at s = 0, by a central second difference (s = 1e-4 s)."""
        s = 1e-4
        gp = self.constraint_values(self.integrate(q, s * v), t + s)
        g0 = self.constraint_values(q, t)
        gm = self.constraint_values(self.integrate(q, -s * v), t - s)
        return -(gp - 2.0 * g0 + gm) / (s * s)

    def evaluate(self, q: State3D, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float, *, tangent: bool
                 ) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
        self._t_last = t
        K: FloatArray | None
        if tangent and self.reuse_tangent and self._K_cache is not None and not self._fresh:
            K = self._K_cache
            F, _ = self.internal_force(q, tangent=False)
        else:
            F, K = self.internal_force(q, tangent=tangent)
            self._K_cache = K
        gyro, C = self._gyroscopic(v, tangent)
        r = self.mass @ vdot + F + gyro - self.external_force(q, t)
        alpha = self.model.rayleigh_alpha
        if alpha > 0:
            r += alpha * (self.mass @ v)
            if C is not None:
                C = C + alpha * self.mass_free
        g = np.zeros(0)
        if self.n_con:
            r += self.constraint_jacobian_full(q, t).T @ lam
            g = self.constraint_values(q, t)
        self._fresh = False
        self._evals_this_step += 1
        return r[self.free], g, K, C

    _fresh = True
    _evals_this_step = 0
    _steps_since_tangent = 0
    tangent_every = 1

    def new_step(self) -> None:
        """Called by the integrator at the start of each step.

        The (finite-difference) tangent is reused for up to ``tangent_every`` steps and refreshed
        at once when the previous step needed more than 3 Newton iterations: a modified Newton
        method, whose converged result does not depend on the tangent.
        """
        self._steps_since_tangent += 1
        if self._evals_this_step > 3 or self._steps_since_tangent >= self.tangent_every:
            self._fresh = True
        if self._fresh:
            self._steps_since_tangent = 0
        self._evals_this_step = 0

    def describe_dof(self, i: int) -> str:
        node, comp = divmod(int(i), 6)
        els = [self.element_labels[e] for e in np.nonzero((self.conn == node).any(axis=1))[0]]
        where = f" (elements: {', '.join(els)})" if els else ""
        names = ("x force", "y force", "z force", "moment about local x", "moment about local y", "moment about local z")
        return f"{self.node_labels[node]}, {names[comp]}{where}"

    def describe_constraint(self, k: int) -> str:
        for j in self.joints3d:
            rows = [r for r in (j.position_rows, j.axis_rows, j.angle_row) if r >= 0]
            if any(r <= k < r + (3 if r == j.position_rows else 2 if r == j.axis_rows else 1) for r in rows):
                return f"joint '{j.name}'"
        return f"constraint row {k}"

    # ---- post-processing -------------------------------------------------------------------------
    def stack(self, qs: list[State3D]) -> tuple[FloatArray, FloatArray]:
        return np.asarray([q.x for q in qs]), np.asarray([q.R for q in qs])

    def joint_motion(self, q_hist: tuple[FloatArray, FloatArray], v_hist: FloatArray, joint: str
                     ) -> tuple[FloatArray, FloatArray]:
        j = next(jj for jj in self.joints3d if jj.name == joint)
        xs, Rs = q_hist
        ang = np.empty(len(xs))
        vel = np.empty(len(xs))
        for k in range(len(xs)):
            q = State3D(x=xs[k], R=Rs[k])
            ang[k] = self.joint_angle_state(q, j)
            Ra = Rs[k][j.node_a] if j.node_a >= 0 else np.eye(3)
            axis = Ra @ j.axis_a
            wb = Rs[k][j.node_b] @ v_hist[k, 6 * j.node_b + 3: 6 * j.node_b + 6]
            wa = Ra @ v_hist[k, 6 * j.node_a + 3: 6 * j.node_a + 6] if j.node_a >= 0 else np.zeros(3)
            vel[k] = (wb - wa) @ axis
        return np.unwrap(ang), vel

    def drive_torque(self, traj: object, joint: str) -> FloatArray:
        j = next(jj for jj in self.joints3d if jj.name == joint)
        lam = np.asarray(traj.lam)  # type: ignore[attr-defined]
        return np.asarray(-lam[:, j.angle_row], dtype=float)

    def element_section_forces(self, q_hist: tuple[FloatArray, FloatArray]) -> FloatArray:
        """[N, Vy, Vz, T, My, Mz] at every element midpoint, (n_t, n_el, 6)."""
        xs, Rs = q_hist
        out = np.empty((len(xs), len(self.L0), 6))
        a, b = self.conn[:, 0], self.conn[:, 1]
        for k in range(len(xs)):
            Gam, Kc, _, _ = beam3d.strains(xs[k][a], xs[k][b], Rs[k][a], Rs[k][b], self.L0)
            out[k, :, :3] = self.CN * Gam
            out[k, :, 3:] = self.CM * Kc
        return out

    def kinetic_energy(self, v: FloatArray) -> float:
        return 0.5 * float(v @ self.mass @ v)

    def strain_energy(self, q: State3D) -> float:
        if not len(self.conn):
            return 0.0
        Gam, Kc, _, _ = beam3d.strains(*self._element_states(q), self.L0)
        return 0.5 * float(np.sum(self.L0[:, None] * (self.CN * Gam**2 + self.CM * Kc**2)))

    def gravity_potential(self, q: State3D) -> float:
        g = np.asarray(self.model.gravity, dtype=float)
        mt = self.mass[0::6, 0::6].sum(axis=1)  # translational mass per node (rows of the x block)
        return -float(np.sum(mt * ((q.x - self.node_X0) @ g)))

    def static_residual(self, q: State3D, lam: FloatArray, t: float, factor: float
                        ) -> tuple[FloatArray, FloatArray, FloatArray]:
        F, K = self.internal_force(q, tangent=True)
        assert K is not None
        r = F - factor * self.external_force(q, t)
        g = np.zeros(0)
        if self.n_con:
            r += self.constraint_jacobian_full(q, t).T @ lam
            g = self.constraint_values(q, t)
        return r[self.free], g, K


def rotation_log(R: FloatArray) -> FloatArray:
    """Rotation vector of a frame (re-exported helper)."""
    return log_so3(R)

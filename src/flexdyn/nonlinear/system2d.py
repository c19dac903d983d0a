"""Discretisation of a planar `FlexibleSystem`: nodes, elements, mass, constraints, residual.

Every node carries absolute coordinates ``(x, y, theta)`` (m, m, rad): beam nodes (``n + 1`` per
beam) and one node per rigid body at its centre of mass. The mass matrix is constant in these
coordinates (consistent beam mass, rigid bodies ``diag(m, m, J)``, point masses), so only the
elastic forces are nonlinear.

Constraints:
- a joint to ground at a node (a beam end or a rigid body's centre of mass) is eliminated:
  its ``x, y`` are fixed, its ``theta`` fixed (clamp), prescribed (`PrescribedAngle`) or free;
- any other joint uses Lagrange multipliers: the two anchor points coincide,
  ``x_b + R(theta_b) d_b - x_a - R(theta_a) d_a = 0``, and a clamp or a prescribed revolute adds
  ``theta_b - theta_a - (theta_b0 - theta_a0) - phi(t) = 0``.
Prescribed DOFs take the exact angle, velocity and acceleration of their signal at each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.nonlinear import beam2d, kernels2d
from flexdyn.model.flexible import ON_GUIDE_TOL, Anchor, AppliedTorque, FlexibleSystem, PrescribedAngle
from flexdyn.model.signals import Signal

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# above this many free DOFs the tangent is returned sparse (scipy CSR) and the mass applied
# sparse: the integrator then factorises with SuperLU (its DENSE_LIMIT is the same size)
SPARSE_TANGENT_LIMIT = 200


@dataclass(frozen=True, slots=True)
class _Con:
    """One Lagrange constraint: ``kind`` 'position' (2 rows) or 'rotation' (1 row)."""

    kind: str
    joint: str
    node_b: int
    offset_b: tuple[float, float]
    node_a: int  # -1: ground
    offset_a: tuple[float, float]
    ground_point: tuple[float, float]
    theta_ref: float
    signal: Signal | None
    row: int


def _rot(th: FloatArray | float) -> tuple[FloatArray | float, FloatArray | float]:
    return np.cos(th), np.sin(th)


class System2D:
    """The discretised planar system: implements the integrator's `MechanicalProblem`.

    Attributes (sizes in terms of the model)
    ----------------------------------------
    n_nodes; n_tan = 3 n_nodes; node_X0 (n_nodes, 2) m; node_theta0 (n_nodes,) rad;
    edofs (n_el, 6) element DOF indices; L0, EA, GA, EI, rhoA, rhoI (n_el,);
    beam_elements[name] = slice of that beam's elements; beam_nodes[name] = its node indices;
    free (n_free,) unknown DOFs; n_con Lagrange rows; mass (n_tan, n_tan) kg, kg m^2.
    """

    def __init__(self, model: FlexibleSystem) -> None:
        if model.dim != 2:
            raise ModelError(f"system '{model.name}': System2D needs dim = 2, got {model.dim}")
        self.model = model
        pc = ProblemCollector()
        X: list[tuple[float, float]] = []
        TH: list[float] = []
        labels: list[str] = []
        conn: list[tuple[int, int]] = []
        el_props: list[tuple[float, ...]] = []
        self.beam_elements: dict[str, slice] = {}
        self.beam_nodes: dict[str, IntArray] = {}
        self.element_labels: list[str] = []
        for beam in model.beams:
            p = beam.props
            x0 = np.asarray(beam.start, dtype=float)
            x1 = np.asarray(beam.end, dtype=float)
            ang = math.atan2(x1[1] - x0[1], x1[0] - x0[0])
            n = beam.n_elements
            first = len(X)
            for i in range(n + 1):
                pt = x0 + (x1 - x0) * i / n
                X.append((float(pt[0]), float(pt[1])))
                TH.append(ang)
                labels.append(f"beam '{beam.name}' node {i} (s = {beam.length * i / n:.4g} m)")
            e0 = len(conn)
            for i in range(n):
                conn.append((first + i, first + i + 1))
                el_props.append((beam.length / n, p.EA, p.GAy, p.EIz, p.rhoA, p.rhoIz))
                self.element_labels.append(f"beam '{beam.name}' element {i}")
            self.beam_elements[beam.name] = slice(e0, len(conn))
            self.beam_nodes[beam.name] = np.arange(first, first + n + 1)
        self.body_node: dict[str, int] = {}
        for body in model.bodies:
            self.body_node[body.name] = len(X)
            X.append((float(body.position[0]), float(body.position[1])))
            TH.append(float(body.angle))
            labels.append(f"rigid body '{body.name}'")
        self.n_nodes = len(X)
        self.n_tan = 3 * self.n_nodes
        self.node_X0 = np.asarray(X, dtype=float).reshape(-1, 2)
        self.node_theta0 = np.asarray(TH, dtype=float)
        self.node_labels = labels
        c = np.asarray(conn, dtype=np.int64).reshape(-1, 2)
        self.conn = c
        self.edofs = np.concatenate((3 * c[:, :1] + np.arange(3), 3 * c[:, 1:] + np.arange(3)), axis=1)
        pr = np.asarray(el_props, dtype=float).reshape(-1, 6)
        self.L0, self.EA, self.GA, self.EI, self.rhoA, self.rhoI = (pr[:, k].copy() for k in range(6))

        # ---- mass -------------------------------------------------------------------------
        n = self.n_tan
        M = np.zeros((n, n))
        if len(c):
            Me = beam2d.consistent_mass(self.L0, self.rhoA, self.rhoI)
            idx = (self.edofs[:, :, None] * n + self.edofs[:, None, :]).ravel()
            M += np.bincount(idx, weights=Me.ravel(), minlength=n * n).reshape(n, n)
        for body in model.bodies:
            k = self.body_node[body.name]
            J = body.inertia_tensor()
            M[3 * k, 3 * k] += body.mass
            M[3 * k + 1, 3 * k + 1] += body.mass
            M[3 * k + 2, 3 * k + 2] += float(J[2, 2])
        for pm in model.point_masses:
            node, off = self.anchor(pm.at)
            if any(off):
                pc.add(f"point mass '{pm.name}': at an offset {off} m from a node of body '{pm.at.body}'; "
                       "add it to a rigid body's mass and inertia, or weld a small rigid body there")
                continue
            M[3 * node, 3 * node] += pm.mass
            M[3 * node + 1, 3 * node + 1] += pm.mass
            M[3 * node + 2, 3 * node + 2] += pm.inertia
        self.mass = M
        gvec = np.zeros(n)
        gvec[0::3] = model.gravity[0]
        gvec[1::3] = model.gravity[1]
        self.f_gravity = M @ gvec

        # ---- joints -----------------------------------------------------------------------
        fixed: dict[int, str] = {}
        self.prescribed: list[tuple[int, float, Signal, str]] = []
        self.torques: list[tuple[int, int, Signal, str]] = []
        self.cons: list[_Con] = []
        row = 0

        def fix(dof: int, joint: str) -> None:
            if dof in fixed or any(p[0] == dof for p in self.prescribed):
                pc.add(f"joint '{joint}': {self.describe_dof(dof)} is already fixed by joint '{fixed.get(dof, '?')}'")
            fixed[dof] = joint

        self.joint_nodes: dict[str, tuple[int, int, float]] = {}
        for j in model.joints:
            nb, db = self.anchor(j.b)
            if j.a is None:
                na, da = -1, (0.0, 0.0)
                theta_a0 = 0.0
            else:
                na, da = self.anchor(j.a)
                theta_a0 = float(self.node_theta0[na])
            theta_ref = float(self.node_theta0[nb]) - theta_a0
            self.joint_nodes[j.name] = (na, nb, theta_ref)
            ground_pt = tuple(self._point0(nb, db))
            if j.a is None and not any(db):
                fix(3 * nb, j.name)
                fix(3 * nb + 1, j.name)
            else:
                self.cons.append(_Con("position", j.name, nb, db, na, da, (ground_pt[0], ground_pt[1]), 0.0, None, row))
                row += 2
            rot_signal: Signal | None = None
            rot_needed = j.kind == "clamp"
            if isinstance(j.drive, PrescribedAngle):
                rot_signal = j.drive.signal
                rot_needed = True
            elif isinstance(j.drive, AppliedTorque):
                self.torques.append((3 * nb + 2, 3 * na + 2 if na >= 0 else -1, j.drive.signal, j.name))
            if rot_needed:
                if na < 0:
                    dof = 3 * nb + 2
                    if rot_signal is None:
                        fix(dof, j.name)
                    else:
                        if dof in fixed:
                            pc.add(f"joint '{j.name}': {self.describe_dof(dof)} is already fixed by joint '{fixed[dof]}'")
                        self.prescribed.append((dof, float(self.node_theta0[nb]), rot_signal, j.name))
                else:
                    self.cons.append(_Con("rotation", j.name, nb, db, na, da, (0.0, 0.0), theta_ref, rot_signal, row))
                    row += 1
        self.distance_rows: dict[str, int] = {}
        for dc in model.distances:
            nb, db, na, da, gp, L0 = self._line_ends(dc.b, dc.a, dc.ground_point, f"distance constraint '{dc.name}'", pc)
            self.cons.append(_Con("distance", dc.name, nb, db, na, da, gp, L0, dc.length, row))
            self.distance_rows[dc.name] = row
            row += 1
        # compliant cylinders: (model, node_b, offset_b, node_a, offset_a, ground point, initial length)
        self.springs: list[tuple[Any, int, tuple[float, float], int, tuple[float, float], tuple[float, float], float]] = []
        for cy in model.cylinders:
            self.springs.append((cy, *self._line_ends(cy.b, cy.a, cy.ground_point, f"cylinder '{cy.name}'", pc)))
        self.sliders: list[tuple[str, int, tuple[float, float], int, np.ndarray, np.ndarray, float, int]] = []
        # driven sliders: (slider index, row, guide direction in a's frame, start offset along it, signal)
        self.slider_drives: list[tuple[int, int, np.ndarray, float, Signal]] = []
        length_scale = max([b.length for b in model.beams] + [1.0])
        for sc in model.sliders:
            nb, db = self.anchor(sc.b)
            axis0 = np.asarray(sc.direction, dtype=float) / math.hypot(*sc.direction)
            n0 = np.array([-axis0[1], axis0[0]])
            guide_pt = np.asarray(sc.point, dtype=float)
            pb0 = self._point0(nb, db)
            off_guide = abs(float(n0 @ (pb0 - guide_pt)))
            if off_guide > ON_GUIDE_TOL * length_scale:
                pc.add(f"slider '{sc.name}': point b = {np.round(pb0, 9).tolist()} m lies {off_guide:.6g} m off its guide "
                       f"(through point = {list(sc.point)} m along direction = {np.round(axis0, 9).tolist()}); b must "
                       f"lie on the guide in the reference pose (tolerance {ON_GUIDE_TOL:g} of {length_scale:g} m)")
                continue
            if sc.a is None:
                na = -1
                d_guide, n_local, e_local, th_a0 = guide_pt, n0, axis0, 0.0
            else:
                na, _ = self.anchor(sc.a)
                th_a0 = float(self.node_theta0[na])
                ca, sa = math.cos(th_a0), math.sin(th_a0)
                Rt = np.array([[ca, sa], [-sa, ca]])
                d_guide, n_local, e_local = Rt @ (guide_pt - self.node_X0[na]), Rt @ n0, Rt @ axis0
            self.sliders.append((sc.name, nb, db, na, d_guide, n_local, float(self.node_theta0[nb]) - th_a0, row))
            row += 2
            if sc.position is not None:
                s0 = float(axis0 @ (self._point0(nb, db) - guide_pt))
                self.slider_drives.append((len(self.sliders) - 1, row, e_local, s0, sc.position))
                row += 1
        pc.raise_if_any()
        self.fixed = fixed
        self.n_con = row
        pres = {p[0] for p in self.prescribed}
        self.free = np.asarray([i for i in range(n) if i not in fixed and i not in pres], dtype=np.int64)
        self.pres_dofs = np.asarray([p[0] for p in self.prescribed], dtype=np.int64)
        self.fixed_dofs = np.asarray(sorted(fixed), dtype=np.int64)
        nf = len(self.free)
        # map every DOF to its free index; constrained DOFs to a dump row/column nf
        fmap = np.full(n, nf, dtype=np.int64)
        fmap[self.free] = np.arange(nf)
        self.free_map = fmap
        fe = fmap[self.edofs]
        self._kidx = (fe[:, :, None] * (nf + 1) + fe[:, None, :]).ravel()
        self._edofs_flat = self.edofs.ravel()
        self.mass_free = M[np.ix_(self.free, self.free)].copy()
        self._q_fixed = self.initial_state()[0][self.fixed_dofs]
        self._free_mask = np.zeros(n, dtype=bool)
        self._free_mask[self.free] = True
        self.dof_scale = np.tile([length_scale, length_scale, 1.0], self.n_nodes)
        self._loads = []
        for ld in model.loads:
            node, off = self.anchor(ld.at)
            mom = float(ld.moment) if not isinstance(ld.moment, tuple) else float(ld.moment[-1])
            self._loads.append((node, off, np.asarray(ld.force, dtype=float), mom, ld.scale))

        self._build_constraint_table()
        self._no_matrix = np.zeros((1, 1))
        self._no_values = np.zeros((1, 6, 6))
        # sparse tangent: element entries that land on free DOFs, and their (row, col)
        rows = np.repeat(fe, 6, axis=1).ravel()
        cols = np.tile(fe, (1, 6)).ravel()
        keep = (rows < nf) & (cols < nf)
        self._sparse_keep, self._sparse_rows, self._sparse_cols = keep, rows[keep], cols[keep]
        self.mass_free_sparse = sp.csr_matrix(self.mass_free)
        self._mass_op = sp.csr_matrix(M) if n > SPARSE_TANGENT_LIMIT else M

    def _build_constraint_table(self) -> None:
        """The arrays `kernels2d.constraints` reads (one entry per joint, slider or distance row
        group) and the signals of their time-dependent targets."""
        K = kernels2d
        kind: list[int] = []
        nodes: list[tuple[int, int]] = []
        offs: list[tuple[float, ...]] = []
        vecs: list[tuple[float, float]] = []
        refs: list[float] = []
        rows: list[int] = []
        signals: list[tuple[int, Signal]] = []

        def add(k: int, nb: int, na: int, off: tuple[float, ...], vec: Any, ref: float, row: int,
                signal: Signal | None = None) -> None:
            if signal is not None:
                signals.append((len(kind), signal))
            kind.append(k)
            nodes.append((nb, na))
            offs.append(tuple(float(x) for x in off))
            vecs.append((float(vec[0]), float(vec[1])))
            refs.append(float(ref))
            rows.append(row)

        for c in self.cons:
            if c.kind == "position":
                add(K.PIN, c.node_b, c.node_a, (*c.offset_b, *c.offset_a), c.ground_point, 0.0, c.row)
            elif c.kind == "rotation":
                add(K.ROTATION, c.node_b, c.node_a, (0.0,) * 4, (0.0, 0.0), c.theta_ref, c.row, c.signal)
            else:  # distance: the reference length, or a length signal
                add(K.DISTANCE, c.node_b, c.node_a, (*c.offset_b, *c.offset_a), c.ground_point,
                    c.theta_ref if c.signal is None else 0.0, c.row, c.signal)
        for _, nb, db, na, d_guide, n_local, ref, row in self.sliders:
            add(K.PROJECTION, nb, na, (*db, *d_guide), n_local, 0.0, row)
            add(K.ROTATION, nb, na, (0.0,) * 4, (0.0, 0.0), ref, row + 1)
        for k, row, e_local, s0, sig in self.slider_drives:
            _, nb, db, na, d_guide, _, _, _ = self.sliders[k]
            add(K.PROJECTION, nb, na, (*db, *d_guide), e_local, s0, row, sig)
        self.con_kind = np.asarray(kind, dtype=np.int64)
        self.con_nodes = np.asarray(nodes, dtype=np.int64).reshape(-1, 2)
        self.con_offs = np.asarray(offs, dtype=float).reshape(-1, 4)
        self.con_vecs = np.asarray(vecs, dtype=float).reshape(-1, 2)
        self.con_refs = np.asarray(refs, dtype=float)
        self.con_rows = np.asarray(rows, dtype=np.int64)
        self.con_signals = signals
        n_h = max(K.hessian_capacity(self.con_kind), 1)
        self._h_buffers = (np.zeros(n_h, dtype=np.int64), np.zeros(n_h, dtype=np.int64), np.zeros(n_h))
        # the compliant cylinders as distances (their lengths, gradients and Hessians; rows 0..)
        ns = len(self.springs)
        self.spring_table = (
            np.full(ns, K.DISTANCE, dtype=np.int64),
            np.asarray([(x[1], x[3]) for x in self.springs], dtype=np.int64).reshape(-1, 2),
            np.asarray([(*x[2], *x[4]) for x in self.springs], dtype=float).reshape(-1, 4),
            np.asarray([x[5] for x in self.springs], dtype=float).reshape(-1, 2),
            np.zeros(ns), np.arange(ns, dtype=np.int64),
        )
        cap = max(38 * ns, 1)
        self._spring_h_buffers = (np.zeros(cap, dtype=np.int64), np.zeros(cap, dtype=np.int64), np.zeros(cap))

    def constraint_targets(self, t: float) -> FloatArray:
        """The time-dependent part of every constraint table entry at ``t`` (rad, m)."""
        target = np.zeros(len(self.con_kind))
        for k, sig in self.con_signals:
            target[k] = sig(t)[0]
        return target

    def _constraints(self, q: FloatArray, lam: FloatArray, t: float, hessian: bool
                     ) -> tuple[FloatArray, FloatArray, int]:
        """Constraint values, full Jacobian (n_con, n_tan) and the number of Hessian triplets
        left in ``self._h_buffers`` (with ``hessian``)."""
        g = np.zeros(self.n_con)
        G = np.zeros((self.n_con, self.n_tan))
        hr, hc, hv = self._h_buffers
        nh = kernels2d.constraints(q, lam, self.con_kind, self.con_nodes, self.con_offs, self.con_vecs, self.con_refs,
                                   self.con_rows, self.constraint_targets(t), g, G, hr, hc, hv, hessian)
        return g, G, int(nh)

    def batch_stepper(self) -> Any:
        """Compiled batches of time steps (`flexdyn.nonlinear.stepper2d`), or ``None`` when
        ``use_compiled_steps`` is off (every step in Python)."""
        if not self.use_compiled_steps:
            return None
        from flexdyn.nonlinear.stepper2d import CompiledSteps2D  # its module imports the integrator

        return CompiledSteps2D(self)

    # ---- anchors ---------------------------------------------------------------------------
    def anchor(self, a: Anchor) -> tuple[int, tuple[float, float]]:
        """Node index and body-frame offset (m) of an anchor."""
        off = tuple(float(v) for v in a.offset) if a.offset else (0.0, 0.0)
        if a.body in self.beam_nodes:
            nodes = self.beam_nodes[a.body]
            # a beam node's frame is the beam's frame in the reference pose: offsets are beam-local
            return int(nodes[0] if a.end == "start" else nodes[-1]), (off[0], off[1])
        return self.body_node[a.body], (off[0], off[1])

    def _line_ends(self, b: Anchor, a: Anchor | None, ground_point: tuple[float, ...], what: str, pc: ProblemCollector
                   ) -> tuple[int, tuple[float, float], int, tuple[float, float], tuple[float, float], float]:
        """Node and offset of both ends of a line element (``a = None``: the ground point, node
        -1), the a-end's reference position and the reference length (m)."""
        nb, db = self.anchor(b)
        if a is None:
            na, da = -1, (0.0, 0.0)
            gp = (float(ground_point[0]), float(ground_point[1]))
        else:
            na, da = self.anchor(a)
            p0 = self._point0(na, da)
            gp = (float(p0[0]), float(p0[1]))
        length = float(np.linalg.norm(self._point0(nb, db) - np.asarray(gp)))
        if length <= 0:
            pc.add(f"{what}: its two points coincide")
        return nb, db, na, da, gp, length

    def _point0(self, node: int, d: tuple[float, float]) -> FloatArray:
        c, s = math.cos(self.node_theta0[node]), math.sin(self.node_theta0[node])
        return self.node_X0[node] + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])

    def anchor_positions(self, q: FloatArray, a: Anchor) -> FloatArray:
        """Positions (n_t, 2) m of anchor ``a`` for a history ``q`` (n_t, n_tan) (or (2,) for one state)."""
        node, d = self.anchor(a)
        q2 = np.atleast_2d(q)
        th = q2[:, 3 * node + 2]
        c, s = np.cos(th), np.sin(th)
        out = q2[:, 3 * node: 3 * node + 2] + np.column_stack((c * d[0] - s * d[1], s * d[0] + c * d[1]))
        return out if q.ndim == 2 else out[0]

    # ---- MechanicalProblem -----------------------------------------------------------------
    initial_velocity: FloatArray | None = None  # (n_tan,) set before integrating to start moving
    use_compiled_steps: bool = True  # False: every step in Python (`integrator._step`), for checks
    rigid_acceleration0: FloatArray | None = None  # (n_tan,) rigid-motion accelerations at the start (method.py)

    def initial_state(self) -> tuple[FloatArray, FloatArray]:
        q = np.empty(self.n_tan)
        q[0::3] = self.node_X0[:, 0]
        q[1::3] = self.node_X0[:, 1]
        q[2::3] = self.node_theta0
        v = np.zeros(self.n_tan) if self.initial_velocity is None else np.asarray(self.initial_velocity, dtype=float).copy()
        return q, v

    def integrate(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        return q + dq

    def impose(self, q: FloatArray, v: FloatArray, vdot: FloatArray, t: float) -> None:
        if len(self.fixed_dofs):
            q[self.fixed_dofs] = self._q_fixed
            v[self.fixed_dofs] = 0.0
            vdot[self.fixed_dofs] = 0.0
        for dof, th0, sig, _ in self.prescribed:
            f, df, ddf = sig(t)
            q[dof] = th0 + f
            v[dof] = df
            vdot[dof] = ddf

    def external_force(self, q: FloatArray, t: float) -> FloatArray:
        """Generalised external force (n_tan,): gravity, applied joint torques, point loads."""
        f = self.f_gravity.copy()
        for db, da, sig, _ in self.torques:
            tau = sig(t)[0]
            f[db] += tau
            if da >= 0:
                f[da] -= tau
        for node, off, force, mom, scale in self._loads:
            k = scale(t)[0] if scale is not None else 1.0
            f[3 * node: 3 * node + 2] += k * force
            th = q[3 * node + 2]
            c, s = math.cos(th), math.sin(th)
            rx, ry = c * off[0] - s * off[1], s * off[0] + c * off[1]
            f[3 * node + 2] += k * (mom + rx * force[1] - ry * force[0])
        return f

    def internal_force(self, q: FloatArray, v: FloatArray | None = None, *, tangent: bool = False
                       ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """Assembled elastic (+ material damping) force (n_tan,), and the free-DOF tangents."""
        n = self.n_tan
        if not len(self.conn):
            return np.zeros(n), (np.zeros((len(self.free),) * 2) if tangent else None), None
        beta = self.model.rayleigh_beta
        qe = q[self.edofs]
        ve = v[self.edofs] if (v is not None and beta > 0) else None
        fe, Ke, Ce = beam2d.internal_forces(qe, self.L0, self.EA, self.GA, self.EI, tangent=tangent, rate=ve, beta=beta)
        F: FloatArray = np.bincount(self._edofs_flat, weights=fe.ravel(), minlength=n)  # type: ignore[assignment]
        K: FloatArray | None = None
        C: FloatArray | None = None
        if tangent:
            nf = len(self.free)
            assert Ke is not None
            K = np.bincount(self._kidx, weights=Ke.ravel(), minlength=(nf + 1) ** 2).reshape(nf + 1, nf + 1)[:nf, :nf]  # type: ignore[assignment]
            if Ce is not None:
                C = np.bincount(self._kidx, weights=Ce.ravel(), minlength=(nf + 1) ** 2).reshape(nf + 1, nf + 1)[:nf, :nf]  # type: ignore[assignment]
        return F, K, C

    def constraint_values(self, q: FloatArray, t: float) -> FloatArray:
        """Constraint values (n_con,) at time ``t`` (s)."""
        return self._constraints(q, np.zeros(self.n_con), t, False)[0]

    def _pt(self, q: FloatArray, node: int, d: tuple[float, float]) -> FloatArray:
        th = q[3 * node + 2]
        cth, sth = math.cos(th), math.sin(th)
        return q[3 * node: 3 * node + 2] + np.array([cth * d[0] - sth * d[1], sth * d[0] + cth * d[1]])

    def spring_forces(self, q: FloatArray, v: FloatArray | None, t: float, *, tangent: bool = False
                      ) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray]:
        """Forces of the compliant cylinders: generalised force (n_tan,), stiffness and damping
        tangents on the free DOFs, and each cylinder's axial force N (tension positive), N.

        ``N = k(l_p) (l - l_p) + c (l' - l_p')``; the stiffness tangent is
        ``k g g^T + N d2l/dq2`` (the second term is the geometric stiffness of the loaded
        cylinder: ``N/l`` across the line, and the turning of rigid-body offsets). The length
        ``l``, its gradient ``g`` and ``N d2l/dq2`` come from the distance kernel
        (`kernels2d.constraints` with the forces as multipliers), as in the compiled steps.
        """
        n, ns, nf = self.n_tan, len(self.springs), len(self.free)
        table = self.spring_table
        lengths, grads = np.zeros(ns), np.zeros((ns, n))
        hr, hc, hv = self._spring_h_buffers
        kernels2d.constraints(q, np.zeros(ns), *table, np.zeros(ns), lengths, grads, hr, hc, hv, False)
        beta = self.model.rayleigh_beta  # stiffness-proportional damping acts on the oil columns too
        forces, ks, cs = np.zeros(ns), np.zeros(ns), np.zeros(ns)
        for i, (cy, *_, L0) in enumerate(self.springs):
            lp, lpd = (cy.length(t)[:2] if cy.length is not None else (L0, 0.0))
            ks[i] = cy.stiffness_at(lp)
            cs[i] = cy.damping + beta * ks[i]
            forces[i] = ks[i] * (lengths[i] - lp)
            if cs[i] > 0 and v is not None:
                forces[i] += cs[i] * (float(grads[i] @ v) - lpd)
        F = grads.T @ forces
        if not tangent:
            return F, None, None, forces
        gf = grads[:, self.free]
        K = np.zeros((nf + 1, nf + 1))
        nh = kernels2d.constraints(q, forces, *table, np.zeros(ns), np.zeros(ns), np.zeros((ns, n)), hr, hc, hv, True)
        kernels2d.scatter_triplets(K, self.free_map, hr, hc, hv, int(nh))
        Kf = K[:nf, :nf] + (gf.T * ks) @ gf
        C = (gf.T * cs) @ gf if (beta > 0 or any(cy.damping > 0 for cy, *_ in self.springs)) else None
        return F, Kf, C, forces

    def spring_force_history(self, q_hist: FloatArray, v_hist: FloatArray, times: FloatArray) -> FloatArray:
        """Axial force (N, tension positive) of every compliant cylinder at every state of a
        history (n_t, n_springs): `spring_forces`' ``N = k(l_p) (l - l_p) + c (l' - l_p')``
        evaluated for all states at once."""
        q2, v2 = np.atleast_2d(q_hist), np.atleast_2d(v_hist)
        t = np.asarray(times, dtype=float)
        out = np.zeros((len(q2), len(self.springs)))
        beta = self.model.rayleigh_beta
        for i, (cy, nb, db, na, da, gp, L0) in enumerate(self.springs):
            pb, vb = _point_motion(q2, v2, nb, db)
            if na >= 0:
                pa, va = _point_motion(q2, v2, na, da)
            else:
                pa, va = np.asarray(gp, dtype=float)[None, :], np.zeros((1, 2))
            d = pb - pa
            length = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
            if cy.length is not None:
                jet = cy.length.evaluate(t)
                lp, lpd = np.asarray(jet[0], dtype=float), np.asarray(jet[1], dtype=float)
            else:
                lp, lpd = np.full(len(t), L0), np.zeros(len(t))
            k = spring_stiffness(cy, lp)
            c = cy.damping + beta * k
            rate = np.sum(d * (vb - va), axis=1) / length
            out[:, i] = np.where(c > 0, k * (length - lp) + c * (rate - lpd), k * (length - lp))
        return out

    def constraint_jacobian_full(self, q: FloatArray) -> FloatArray:
        """Constraint Jacobian (n_con, n_tan)."""
        return self._constraints(q, np.zeros(self.n_con), 0.0, False)[1]

    def constraint_jacobian(self, q: FloatArray) -> FloatArray:
        return self.constraint_jacobian_full(q)[:, self.free]

    def _constraint_hessian(self, q: FloatArray, lam: FloatArray) -> FloatArray:
        """d(G^T lam)/dq on the free DOFs."""
        nf = len(self.free)
        _, _, nh = self._constraints(q, lam, 0.0, True)
        H = np.zeros((nf + 1, nf + 1))
        kernels2d.scatter_triplets(H, self.free_map, *self._h_buffers, nh)
        return H[:nf, :nf]

    def constraint_acceleration_rhs(self, q: FloatArray, v: FloatArray, t: float) -> FloatArray:
        """Right side ``G vdot = rhs`` of the constraints differentiated twice in time."""
        rhs = np.zeros(self.n_con)
        for c in self.cons:
            if c.kind == "position":
                acc = np.zeros(2)
                for node, d, sign in ((c.node_b, c.offset_b, 1.0), (c.node_a, c.offset_a, -1.0)):
                    if node < 0:
                        continue
                    th, om = q[3 * node + 2], v[3 * node + 2]
                    cth, sth = math.cos(th), math.sin(th)
                    acc += sign * -om * om * np.array([cth * d[0] - sth * d[1], sth * d[0] + cth * d[1]])
                rhs[c.row: c.row + 2] = -acc
            elif c.kind == "distance":
                pts, vels, accs = [], [], []
                for node, d in ((c.node_b, c.offset_b), (c.node_a, c.offset_a)):
                    if node < 0:
                        pts.append(np.asarray(c.ground_point))
                        vels.append(np.zeros(2))
                        accs.append(np.zeros(2))
                        continue
                    th, om = q[3 * node + 2], v[3 * node + 2]
                    cth, sth = math.cos(th), math.sin(th)
                    Rd = np.array([cth * d[0] - sth * d[1], sth * d[0] + cth * d[1]])
                    pts.append(q[3 * node: 3 * node + 2] + Rd)
                    vels.append(v[3 * node: 3 * node + 2] + om * np.array([-Rd[1], Rd[0]]))
                    accs.append(-om * om * Rd)
                dvec = pts[0] - pts[1]
                dist = float(np.hypot(dvec[0], dvec[1]))
                u = dvec / dist
                dv = vels[0] - vels[1]
                curvature = (float(dv @ dv) - float(u @ dv) ** 2) / dist
                ldd = c.signal(t)[2] if c.signal is not None else 0.0
                rhs[c.row] = ldd - float(u @ (accs[0] - accs[1])) - curvature
            else:
                rhs[c.row] = c.signal(t)[2] if c.signal is not None else 0.0
        if self.sliders:
            # quadratic velocity terms of the slider rows by a central second difference along
            # the motion (s = 1e-4 s; truncation ~ s^2 times the fourth derivative)
            hs = 1e-4
            gp = self.constraint_values(q + hs * v, t + hs)
            g0 = self.constraint_values(q, t)
            gm = self.constraint_values(q - hs * v, t - hs)
            d2 = (gp - 2.0 * g0 + gm) / (hs * hs)
            for *_, row in self.sliders:
                rhs[row: row + 2] = -d2[row: row + 2]
            for _, row, _, _, sig in self.slider_drives:
                # the second difference of g includes -s''(t); the rhs is s'' minus the
                # quadratic velocity terms, i.e. -(d2 g at vdot = 0) again
                rhs[row] = -d2[row]
        # prescribed DOFs are not unknowns: move their accelerations to the right side
        if len(self.pres_dofs):
            G = self.constraint_jacobian_full(q)
            vd = np.zeros(self.n_tan)
            for dof, _, sig, _ in self.prescribed:
                vd[dof] = sig(t)[2]
            rhs -= G @ vd
        return rhs

    def evaluate(self, q: FloatArray, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float, *, tangent: bool
                 ) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
        """Residual on the free DOFs, constraint values, tangent stiffness and damping (free DOFs)."""
        r, g, _, K, C = self.evaluate_with_jacobian(q, v, vdot, lam, t, tangent=tangent)
        return r, g, K, C

    def evaluate_with_jacobian(self, q: FloatArray, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float, *,
                               tangent: bool) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
        """`evaluate` and the constraint Jacobian on the free DOFs (n_con, n_free), computed once.

        Beam forces, their tangent and the pin constraints come from the compiled
        `kernels2d` (without material damping; with it, the vectorised `beam2d` path)."""
        n, nf = self.n_tan, len(self.free)
        damped = self.model.rayleigh_beta > 0
        # large models: the tangent in sparse form (a dense (n_free + 1)^2 matrix would make the
        # cost per step grow as n^2); small ones: dense, filled in place
        sparse = nf > SPARSE_TANGENT_LIMIT and not damped
        Kb: FloatArray | None = np.zeros((nf + 1, nf + 1)) if tangent and not sparse else None
        Ksp: sp.csr_matrix | None = None
        C: FloatArray | None = None
        if damped:
            F, K0, C = self.internal_force(q, v, tangent=tangent)
            if Kb is not None and K0 is not None:
                Kb[:nf, :nf] = K0
        else:
            F = np.zeros(n)
            if len(self.conn):
                kernels2d.beam_forces(q, self.conn, self.L0, self.EA, self.GA, self.EI, F, v, 0.0)
                if tangent:
                    vals = np.empty((len(self.L0), 6, 6)) if sparse else self._no_values
                    kernels2d.beam_tangent(q, self.conn, self.L0, self.EA, self.GA, self.EI, self.free_map,
                                           Kb if Kb is not None else self._no_matrix, vals, not sparse, self._no_values,
                                           0.0)
                    if sparse:
                        keep = self._sparse_keep
                        Ksp = sp.csr_matrix((vals.ravel()[keep], (self._sparse_rows, self._sparse_cols)), shape=(nf, nf))
            elif sparse and tangent:
                Ksp = sp.csr_matrix((nf, nf))
        if self.springs:
            Fs, Ks, Cs, _ = self.spring_forces(q, v, t, tangent=tangent)
            F = F + Fs
            if Ks is not None:
                if Kb is not None:
                    Kb[:nf, :nf] += Ks
                elif Ksp is not None:
                    Ksp = Ksp + sp.csr_matrix(Ks)
            C = Cs if C is None else (C if Cs is None else C + Cs)
        r = self._mass_op @ vdot + F - self.external_force(q, t)
        alpha = self.model.rayleigh_alpha
        if alpha > 0:
            r += alpha * (self._mass_op @ v)
            if tangent:
                Cm = alpha * self.mass_free
                C = Cm if C is None else C + Cm
        g = np.zeros(0)
        if self.n_con:
            g, G, nh = self._constraints(q, lam, t, tangent)
            r += G.T @ lam
            G_free = G[:, self.free]
            if tangent and nh:
                if Kb is not None:
                    kernels2d.scatter_triplets(Kb, self.free_map, *self._h_buffers, nh)
                elif Ksp is not None:
                    hr, hc, hv = self._h_buffers
                    Hs = sp.csr_matrix((hv[:nh], (self.free_map[hr[:nh]], self.free_map[hc[:nh]])), shape=(nf + 1, nf + 1))
                    Ksp = Ksp + Hs[:nf, :nf]
        else:
            G_free = np.zeros((0, nf))
        K: FloatArray | sp.csr_matrix | None = Kb[:nf, :nf] if Kb is not None else Ksp
        return r[self.free], g, G_free, K, C

    def reactions(self, q: FloatArray, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float) -> FloatArray:
        """Full generalised reaction (n_tan,) = what the eliminated DOFs' supports must supply."""
        F, _, _ = self.internal_force(q, v)
        if self.springs:
            F = F + self.spring_forces(q, v, t)[0]
        r = self.mass @ vdot + F - self.external_force(q, t)
        if self.model.rayleigh_alpha > 0:
            r += self.model.rayleigh_alpha * (self.mass @ v)
        if self.n_con:
            r += self.constraint_jacobian_full(q).T @ lam
        return r

    def describe_dof(self, i: int) -> str:
        node, comp = divmod(int(i), 3)
        els = [self.element_labels[e] for e in np.nonzero((self.conn == node).any(axis=1))[0]]
        where = f" (elements: {', '.join(els)})" if els else ""
        return f"{self.node_labels[node]}, {'xy'[comp] + ' force' if comp < 2 else 'moment'}{where}"

    def describe_constraint(self, k: int) -> str:
        for name, *_, row in self.sliders:
            if row <= k < row + 2:
                return f"slider '{name}'"
        for i, row, *_ in self.slider_drives:
            if k == row:
                return f"slider '{self.sliders[i][0]}' (drive)"
        for c in self.cons:
            rows = 2 if c.kind == "position" else 1
            if c.kind == "distance" and c.row == k:
                return f"cylinder/distance constraint '{c.joint}'"
            if c.row <= k < c.row + rows:
                return f"joint '{c.joint}' ({c.kind} constraint)"
        return f"constraint row {k}"

    # ---- energies -----------------------------------------------------------------------------
    def kinetic_energy(self, v: FloatArray) -> float:
        """Kinetic energy, J."""
        return 0.5 * float(v @ self.mass @ v)

    def strain_energy(self, q: FloatArray) -> float:
        """Elastic strain energy, J."""
        if not len(self.conn):
            return 0.0
        eps, gam, kap = beam2d.strains(q[self.edofs], self.L0)
        return 0.5 * float(np.sum(self.L0 * (self.EA * eps**2 + self.GA * gam**2 + self.EI * kap**2)))

    def gravity_potential(self, q: FloatArray) -> float:
        """Potential energy of gravity, J (zero in the reference configuration)."""
        q0, _ = self.initial_state()
        return -float(self.f_gravity @ (q - q0))

    # ---- post-processing helpers (used by flexdyn.nonlinear.simulate) ---------------------------
    def stack(self, qs: list[FloatArray]) -> FloatArray:
        """History of configurations as an array (n_t, n_tan)."""
        return np.asarray(qs, dtype=float)

    def joint_motion(self, q_hist: FloatArray, v_hist: FloatArray, joint: str) -> tuple[FloatArray, FloatArray]:
        """Relative angle (rad) and angular velocity (rad/s) of joint ``joint``, (n_t,) each."""
        na, nb, ref = self.joint_nodes[joint]
        ang = q_hist[:, 3 * nb + 2] - ref
        vel = v_hist[:, 3 * nb + 2].copy()
        if na >= 0:
            ang = ang - q_hist[:, 3 * na + 2]
            vel = vel - v_hist[:, 3 * na + 2]
        return ang, vel

    def drive_torque(self, traj: object, joint: str) -> FloatArray:
        """Torque (N m) the drive of a prescribed joint delivers to body ``b``, (n_t,)."""
        time = traj.time  # type: ignore[attr-defined]
        for dof, _, _, name in self.prescribed:
            if name == joint:
                return np.array([
                    self.reactions(q, v, vd, lam, t)[dof]
                    for q, v, vd, lam, t in zip(traj.q, traj.v, traj.vdot, traj.lam, time)  # type: ignore[attr-defined]
                ])
        for c in self.cons:
            if c.joint == joint and c.kind == "rotation":
                return -np.asarray(traj.lam)[:, c.row]  # type: ignore[attr-defined]
        raise KeyError(f"joint '{joint}' has no drive")

    def element_section_forces(self, q_hist: FloatArray) -> FloatArray:
        """Section forces [N, V, M] at every element midpoint, (n_t, n_el, 3)."""
        n_t = q_hist.shape[0]
        qe = q_hist[:, self.edofs].reshape(-1, 6)
        L0 = np.tile(self.L0, n_t)
        sf = beam2d.section_forces(qe, L0, np.tile(self.EA, n_t), np.tile(self.GA, n_t), np.tile(self.EI, n_t))
        return sf.reshape(n_t, len(self.L0), 3)

    def static_residual(self, q: FloatArray, lam: FloatArray, t: float, factor: float
                        ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Static residual F_int + G^T lam - factor f_ext on the free DOFs, constraints, tangent."""
        r, g, K, _ = self.static_linearisation(q, lam, t, factor)
        return r, g, K

    def static_linearisation(self, q: FloatArray, lam: FloatArray, t: float, factor: float, *,
                             compiled: bool = True) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """`static_residual` and the constraint Jacobian on the free DOFs (``None`` without
        constraints). The beam forces and their tangent come from the compiled `kernels2d` (the
        formulas of `beam2d.internal_forces`; no rates at rest, so no material damping; with
        ``compiled`` false from `beam2d` itself), the constraint values, Jacobian and Hessian from
        one kernel call."""
        n, nf = self.n_tan, len(self.free)
        if compiled:
            F = np.zeros(n)
            Kb = np.zeros((nf + 1, nf + 1))  # the last row and column collect the eliminated DOFs
            if len(self.conn):
                kernels2d.beam_forces(q, self.conn, self.L0, self.EA, self.GA, self.EI, F, q, 0.0)  # q: no rates read
                kernels2d.beam_tangent(q, self.conn, self.L0, self.EA, self.GA, self.EI, self.free_map, Kb,
                                       self._no_values, True, self._no_values, 0.0)
            K = Kb[:nf, :nf]
        else:
            F, K_numpy, _ = self.internal_force(q, None, tangent=True)
            assert K_numpy is not None
            K = K_numpy
        if self.springs:
            Fs, Ks, _, _ = self.spring_forces(q, None, t, tangent=True)
            assert Ks is not None
            F, K = F + Fs, K + Ks
        r = F - factor * self.external_force(q, t)
        g = np.zeros(0)
        G_free: FloatArray | None = None
        if self.n_con:
            g, G, nh = self._constraints(q, lam, t, True)
            r += G.T @ lam
            H = np.zeros((nf + 1, nf + 1))
            kernels2d.scatter_triplets(H, self.free_map, *self._h_buffers, nh)
            K = K + H[:nf, :nf]
            G_free = G[:, self.free]
        return r[self.free], g, K, G_free


def _point_motion(q: FloatArray, v: FloatArray, node: int, d: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    """Position and velocity (n_t, 2) of the point at body-frame offset ``d`` of ``node``."""
    th, om = q[:, 3 * node + 2], v[:, 3 * node + 2]
    c, s = np.cos(th), np.sin(th)
    rx, ry = c * d[0] - s * d[1], s * d[0] + c * d[1]
    p = np.column_stack((q[:, 3 * node] + rx, q[:, 3 * node + 1] + ry))
    vel = np.column_stack((v[:, 3 * node] - om * ry, v[:, 3 * node + 1] + om * rx))
    return p, vel


def spring_stiffness(cy: Any, lengths: FloatArray) -> FloatArray:
    """A compliant cylinder's k at every piston length: one vectorised call when the stiffness
    law takes arrays (the oil column's does), else one call per length."""
    if not callable(cy.stiffness):
        return np.full(len(lengths), float(cy.stiffness))
    if np.all(lengths == lengths[0]):
        return np.full(len(lengths), cy.stiffness_at(float(lengths[0])))
    try:
        k = np.asarray(cy.stiffness(lengths), dtype=float)
        if k.shape == lengths.shape:
            return k
    except (TypeError, ValueError):
        pass
    return np.array([cy.stiffness_at(float(x)) for x in lengths])

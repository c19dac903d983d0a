"""Discretisation of a spatial `FlexibleSystem` (``dim = 3``): nodes, mass, elements, joints.

Nodes: ``n + 1`` per beam (their rotations' columns are the beam's section axes) and one per
rigid body (at its centre of mass, body axes = global axes in the reference pose). A node has 6
velocity coordinates ``[xdot (global), W (body frame)]``; the mass matrix is constant in them
(`flexdyn.nonlinear.spatial.beam3d`, `flexdyn.nonlinear.spatial.bodies3d`). Every joint, also
to ground, is a set of Lagrange-multiplier rows (`flexdyn.nonlinear.spatial.joints3d`).

Equations of motion (``n_tan = 6 n_nodes`` rows, ``n_con`` constraint rows)::

    M vdot + f_gyro(W) + f_int(q, v) - f_ext(q, t) + G(q)^T lam = 0,   g(q, t) = 0

``f_int`` = elastic + Rayleigh damping, ``f_gyro`` = ``W x (J W)`` at each node, ``f_ext`` =
gravity ``M g``, point loads and applied joint torques.

Section axes of a beam: local x from start to end; local y from ``Beam.y_axis`` projected normal
to the beam, by default ``e_z x e_x`` (global y for a beam along x; global y also for a vertical
beam), so that a beam in the x-y plane bends in that plane about its local z axis (``EIz``), as
in the 2D engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.fem.frame3d import local_axes
from flexdyn.model.flexible import (
    Anchor, AppliedTorque, CompliantCylinder, DistanceConstraint, FlexibleSystem, PrescribedAngle,
)
from flexdyn.nonlinear.integrator import DENSE_LIMIT
from flexdyn.nonlinear.spatial import beam3d, bodies3d, cylinders3d, kernels3d, sliders3d
from flexdyn.nonlinear.spatial.iteration3d import IterationPattern, TangentBlocks
from flexdyn.nonlinear.spatial.joints3d import JointConstraint, JointSet, normal_pair
from flexdyn.nonlinear.spatial.rotations import cross_rows, hat, right_jacobian

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["Configuration", "System3D", "beam_frame"]

# the iteration matrix of every model without cylinders on its fixed band pattern
# (`flexdyn.nonlinear.spatial.iteration3d`; faster than the dense LU from the smallest arm on,
# docs/decisions.md); False keeps the dense (up to `DENSE_LIMIT` unknowns) and CSR paths, which
# the cylinders' tangents take and the tests use as the reference
BAND_PATTERN = True


@dataclass(frozen=True, slots=True)
class Configuration:
    """Positions ``x`` (n_nodes, 3) m and rotations ``R`` (n_nodes, 3, 3) of every node."""

    x: FloatArray
    R: FloatArray


def beam_frame(start: FloatArray, end: FloatArray, y_axis: tuple[float, ...] | None) -> FloatArray:
    """Rotation whose columns are the section axes of a straight beam (see the module docstring)."""
    ex = (end - start) / np.linalg.norm(end - start)
    if y_axis is None:
        ref = np.cross([0.0, 0.0, 1.0], ex)
        if np.linalg.norm(ref) < 1e-9:
            ref = np.array([0.0, 1.0, 0.0])
    else:
        ref = np.asarray(y_axis, dtype=float)
    _, Rrows = local_axes(start, end, ref)
    return np.asarray(Rrows[0].T)


class System3D:
    """The discretised spatial system (implements the integrator's problem interface).

    Attributes (sizes in terms of the model)
    ----------------------------------------
    n_nodes; n_tan = 6 n_nodes; x0 (n_nodes, 3) m; R0 (n_nodes, 3, 3); conn (n_el, 2) nodes of
    each element; L0 (n_el,) m; CG (n_el, 3) = [EA, GAy, GAz] N; CK (n_el, 3) = [GJ, EIy, EIz]
    N m^2; beam_elements[name] slice; beam_nodes[name] node indices; mass (n_tan, n_tan);
    node_inertia (n_nodes, 3, 3) body-frame rotational inertia, kg m^2; joints (list of
    `JointConstraint`); n_con Lagrange rows; free = all DOFs; dof_scale (n_tan,) m or rad.
    """

    def __init__(self, model: FlexibleSystem) -> None:
        if model.dim != 3:
            raise ModelError(f"system '{model.name}': the spatial engine needs dim = 3, got {model.dim}")
        self.model = model
        pc = ProblemCollector()
        xs: list[FloatArray] = []
        Rs: list[FloatArray] = []
        self.node_labels: list[str] = []
        conn: list[tuple[int, int]] = []
        L0: list[float] = []
        CG: list[tuple[float, float, float]] = []
        CK: list[tuple[float, float, float]] = []
        rho: list[tuple[float, float, float, float]] = []
        self.beam_elements: dict[str, slice] = {}
        self.beam_nodes: dict[str, IntArray] = {}
        self.element_labels: list[str] = []
        self.body_node: dict[str, int] = {}
        for beam in model.beams:
            p = beam.props
            for key in ("GAz", "EIy", "GJ"):
                if getattr(p, key) <= 0:
                    pc.add(f"beam '{beam.name}': {key} = {getattr(p, key)!r} must be positive in a 3D model")
            if p.rhoJ <= 0 and p.rhoIy + p.rhoIz <= 0:
                pc.add(f"beam '{beam.name}': rotary inertia rhoJ, rhoIy, rhoIz are all zero (kg m); the rotational "
                       "mass would be singular")
            a = np.asarray(beam.start, dtype=float)
            b = np.asarray(beam.end, dtype=float)
            try:
                R = beam_frame(a, b, beam.y_axis)
            except ValueError as exc:
                pc.add(f"beam '{beam.name}': y_axis {beam.y_axis!r}: {exc}")
                continue
            first = len(xs)
            n = beam.n_elements
            for i in range(n + 1):
                xs.append(a + (b - a) * i / n)
                Rs.append(R)
                self.node_labels.append(f"beam '{beam.name}' node {i}")
            e0 = len(conn)
            le = beam.length / n
            rj = p.rhoJ if p.rhoJ > 0 else p.rhoIy + p.rhoIz
            for i in range(n):
                conn.append((first + i, first + i + 1))
                L0.append(le)
                CG.append((p.EA, p.GAy, p.GAz))
                CK.append((p.GJ, p.EIy, p.EIz))
                rho.append((p.rhoA, rj, p.rhoIy, p.rhoIz))
                self.element_labels.append(f"beam '{beam.name}' element {i}")
            self.beam_elements[beam.name] = slice(e0, len(conn))
            self.beam_nodes[beam.name] = np.arange(first, first + n + 1, dtype=np.int64)
        for body in model.bodies:
            self.body_node[body.name] = len(xs)
            xs.append(np.asarray(body.position, dtype=float))
            Rs.append(np.eye(3))
            self.node_labels.append(f"rigid body '{body.name}'")
        pc.raise_if_any()
        self.n_nodes = len(xs)
        self.n_tan = 6 * self.n_nodes
        self.x0 = np.asarray(xs, dtype=float).reshape(-1, 3)
        self.R0 = np.asarray(Rs, dtype=float).reshape(-1, 3, 3)
        self.conn = np.asarray(conn, dtype=np.int64).reshape(-1, 2)
        self.L0 = np.asarray(L0, dtype=float)
        self.CG = np.asarray(CG, dtype=float).reshape(-1, 3)
        self.CK = np.asarray(CK, dtype=float).reshape(-1, 3)
        rho_arr = np.asarray(rho, dtype=float).reshape(-1, 4)
        self.edofs = np.concatenate((6 * self.conn[:, :1] + np.arange(6), 6 * self.conn[:, 1:] + np.arange(6)), axis=1)
        lengths = [b.length for b in model.beams] + [1.0]
        self.length_scale = float(max(lengths))
        self.dof_scale = np.tile(np.array([self.length_scale] * 3 + [1.0] * 3), self.n_nodes)
        self.free = np.arange(self.n_tan, dtype=np.int64)

        # ---- mass ------------------------------------------------------------------------
        M, J = bodies3d.beam_mass(self.n_nodes, self.conn, self.L0, rho_arr)
        for body in model.bodies:
            bodies3d.add_node_inertia(M, J, self.body_node[body.name], body.mass, body.inertia_tensor())
        for pm in model.point_masses:
            node, d = self._anchor(pm.at, pc, f"point mass '{pm.name}'")
            if node is None:
                continue
            if np.any(d != 0.0):
                pc.add(f"point mass '{pm.name}': an offset {d.tolist()} m on a rigid body is not supported; "
                       "add the mass to the body instead")
                continue
            bodies3d.add_node_inertia(M, J, node, pm.mass, pm.inertia * np.eye(3))
        self.mass = M
        self.mass_free = M
        self._mass_csr = sp.csr_matrix(M)
        self.node_inertia = J
        g = np.asarray(model.gravity, dtype=float)
        gvec = np.zeros(self.n_tan)
        for k in range(3):
            gvec[k::6] = g[k]
        self.f_gravity = M @ gvec
        self._gvec = gvec

        # ---- joints ----------------------------------------------------------------------
        self.joints: list[JointConstraint] = []
        self.torques: list[tuple[JointConstraint, AppliedTorque]] = []
        row = 0
        for j in model.joints:
            jc = self._make_joint(j, pc)
            if jc is None:
                continue
            jc.row = row
            row += jc.n_rows
            self.joints.append(jc)
            if isinstance(j.drive, AppliedTorque):
                self.torques.append((jc, j.drive))
        self.n_con = row
        self._joint_by_name = {jc.name: jc for jc in self.joints}
        self.joint_set = JointSet(self.joints, self.n_nodes)
        self._loads: list[tuple[int, FloatArray, FloatArray, FloatArray, object]] = []
        for ld in model.loads:
            node, d = self._anchor(ld.at, pc, f"load '{ld.name}'")
            if node is None:
                continue
            mom = np.zeros(3) if isinstance(ld.moment, (int, float)) else np.asarray(ld.moment, dtype=float)
            if isinstance(ld.moment, (int, float)) and ld.moment != 0.0:
                pc.add(f"load '{ld.name}': a 3D moment must be a vector (N m), got {ld.moment!r}")
            self._loads.append((node, d, np.asarray(ld.force, dtype=float), mom, ld.scale))
        self.springs: list[cylinders3d.Spring] = []
        self.distances: list[cylinders3d.Spring] = []  # rows n_joint_rows.. of the constraints
        lines: list[CompliantCylinder | DistanceConstraint] = [*model.cylinders, *model.distances]
        for cy in lines:
            nb, db = self._anchor(cy.b, pc, f"cylinder '{cy.name}' (b)")
            na, da = self._anchor(cy.a, pc, f"cylinder '{cy.name}' (a)") if cy.a is not None else (-1, np.zeros(3))
            if nb is None or na is None:
                continue
            gp = np.asarray(cy.ground_point, dtype=float) if cy.a is None else np.zeros(3)
            pb = self.x0[nb] + self.R0[nb] @ db
            pa = gp if na < 0 else self.x0[na] + self.R0[na] @ da
            start_length = float(np.linalg.norm(pb - pa))
            if start_length <= 0:
                pc.add(f"cylinder '{cy.name}': its two points coincide")
            line = (cy, nb, db, na, da, gp, start_length)
            (self.distances if isinstance(cy, DistanceConstraint) else self.springs).append(line)
        self.n_joint_rows = self.n_con
        self.n_con += len(self.distances)
        self.distance_rows = {line[0].name: self.n_joint_rows + i for i, line in enumerate(self.distances)}
        # sliders: rows after the distances (`flexdyn.nonlinear.spatial.sliders3d`)
        self.sliders: list[sliders3d.Slider3D] = []
        for sc in model.sliders:
            slider = sliders3d.make_slider(sc, self._anchor, self.x0, self.R0, self.length_scale, pc)
            if slider is not None:
                slider.row, self.n_con = self.n_con, self.n_con + slider.n_rows
                self.sliders.append(slider)
        pc.raise_if_any()
        self._edofs_flat = self.edofs.ravel()
        rot = 6 * np.arange(self.n_nodes)[:, None] + np.arange(3, 6)[None, :]
        self._rot_block_index = (rot[:, :, None] * self.n_tan + rot[:, None, :]).ravel()
        # above the integrator's dense limit the tangents are assembled sparse (COO patterns of
        # the element blocks and of the nodes' rotation blocks)
        self.sparse = self.n_tan > DENSE_LIMIT
        self._k_rows = np.repeat(self.edofs, 12, axis=1).ravel()
        self._k_cols = np.tile(self.edofs, (1, 12)).ravel()
        self._rot_rows = np.repeat(rot, 3, axis=1).ravel()
        self._rot_cols = np.tile(rot, (1, 3)).ravel()
        tr = 6 * np.arange(self.n_nodes)[:, None] + np.arange(3)[None, :]
        self._tr_index = tr.ravel()
        # without cylinders: the iteration matrix on a fixed band pattern (`BAND_PATTERN`)
        self.pattern: IterationPattern | None = None
        if BAND_PATTERN and not self.springs:
            self.pattern = IterationPattern(self.n_nodes, self.conn, self._row_nodes(), self.mass)

    def _row_nodes(self) -> list[tuple[int, ...]]:
        """The nodes each constraint row joins (ground left out), row by row."""
        out: list[tuple[int, ...]] = [()] * self.n_con
        rows: list[JointConstraint | sliders3d.Slider3D] = [*self.joints, *self.sliders]
        for jc in rows:
            nodes = tuple(n for n in (jc.node_a, jc.node_b) if n is not None)
            for k in range(jc.row, jc.row + jc.n_rows):
                out[k] = nodes
        for i, (_, nb, _, na, *_rest) in enumerate(self.distances):
            out[self.n_joint_rows + i] = tuple(n for n in (na, nb) if n >= 0)
        return out

    # ---- description helpers ------------------------------------------------------------
    def _anchor(self, a: Anchor, pc: ProblemCollector, owner: str) -> tuple[int | None, FloatArray]:
        if a.body in self.beam_nodes:
            nodes = self.beam_nodes[a.body]
            return int(nodes[0] if a.end == "start" else nodes[-1]), np.zeros(3)
        if a.body in self.body_node:
            d = np.asarray(a.offset, dtype=float) if a.offset else np.zeros(3)
            return self.body_node[a.body], d
        pc.add(f"{owner}: unknown body '{a.body}'")
        return None, np.zeros(3)

    def _make_joint(self, j: object, pc: ProblemCollector) -> JointConstraint | None:
        from flexdyn.model.flexible import Joint

        assert isinstance(j, Joint)
        nb, db = self._anchor(j.b, pc, f"joint '{j.name}' (b)")
        if nb is None:
            return None
        p = self.x0[nb] + self.R0[nb] @ db
        if j.a is None:
            na: int | None = None
            Ra0 = np.eye(3)
            da = p.copy()
        else:
            na, da_anchor = self._anchor(j.a, pc, f"joint '{j.name}' (a)")
            if na is None:
                return None
            Ra0 = self.R0[na]
            # the joint sits at b's anchor; if a's anchor is elsewhere, a rigid offset on a's
            # node carries the joint point (da_anchor is then not used)
            da = Ra0.T @ (p - self.x0[na])
        Rb0 = self.R0[nb]
        n = np.asarray(j.axis, dtype=float)
        n = n / np.linalg.norm(n)
        u, w = normal_pair(n)
        signal = j.drive.signal if isinstance(j.drive, PrescribedAngle) else None
        return JointConstraint(
            name=j.name, kind=j.kind, node_a=na, node_b=nb, d_a=da, d_b=db, C=Ra0.T @ Rb0,
            n_a=Ra0.T @ n, n_b=Rb0.T @ n, u_a=Ra0.T @ u, u_b=Rb0.T @ u, w_a=Ra0.T @ w,
            signal=signal if j.kind == "revolute" else None,
        )

    def describe_dof(self, i: int) -> str:
        node, comp = divmod(int(i), 6)
        names = ("x", "y", "z", "rotation about body x", "rotation about body y", "rotation about body z")
        label = self.node_labels[node]
        elems = [self.element_labels[e] for e in np.flatnonzero((self.conn == node).any(axis=1))]
        extra = f" (in {', '.join(elems)})" if elems else ""
        return f"{label} {names[comp]}{extra}"

    def describe_constraint(self, k: int) -> str:
        for jc in self.joints:
            if jc.row <= k < jc.row + jc.n_rows:
                return f"joint '{jc.name}' ({jc.row_names()[k - jc.row]})"
        if self.n_joint_rows <= k < self.n_joint_rows + len(self.distances):
            return f"distance constraint '{self.distances[k - self.n_joint_rows][0].name}'"
        for sl in self.sliders:
            if sl.row <= k < sl.row + sl.n_rows:
                return f"slider '{sl.name}' ({sl.row_names()[k - sl.row]})"
        return f"constraint row {k}"

    # ---- configuration ------------------------------------------------------------------
    def initial_state(self) -> tuple[Configuration, FloatArray]:
        return Configuration(self.x0.copy(), self.R0.copy()), np.zeros(self.n_tan)

    def integrate(self, q: Configuration, dq: FloatArray) -> Configuration:
        """``q o exp(dq)``: positions add, rotations compose ``R exp(dtheta)``."""
        x, R = np.empty_like(q.x), np.empty_like(q.R)
        kernels3d.compose(q.x, q.R, np.ascontiguousarray(dq, dtype=float), x, R)
        return Configuration(x, R)

    def times_tangent_operator(self, A: FloatArray, dq: FloatArray) -> FloatArray:
        """``A @ T(dq)``: the columns of ``A`` (..., n_tan) mapped through the tangent operator of
        ``q o exp(dq)``, ``T = blockdiag(I, Jr(dtheta_i))`` (a change of ``dq`` by ``d`` moves the
        configuration by ``T d`` in the right trivialisation)."""
        Jr = right_jacobian(dq.reshape(-1, 6)[:, 3:])  # (n_nodes, 3, 3)
        if sp.issparse(A):
            n = self.n_tan
            T = sp.coo_matrix((np.concatenate((np.ones(3 * self.n_nodes), Jr.ravel())),
                               (np.concatenate((self._tr_index, self._rot_rows)),
                                np.concatenate((self._tr_index, self._rot_cols)))), shape=(n, n)).tocsr()
            return A @ T
        out = A.copy()
        cols = out.reshape(A.shape[0], self.n_nodes, 6)
        rot = np.ascontiguousarray(np.swapaxes(cols[:, :, 3:], 0, 1))  # (n_nodes, rows, 3)
        cols[:, :, 3:] = np.swapaxes(rot @ Jr, 0, 1)
        return out

    def rigid_motion_velocity(self, q: Configuration, omega: FloatArray, centre: FloatArray) -> FloatArray:
        """Velocities of a rigid rotation at ``omega`` (rad/s, global) about ``centre`` (m)."""
        w = np.asarray(omega, dtype=float)
        v = np.zeros((self.n_nodes, 6))
        v[:, :3] = np.cross(w, q.x - np.asarray(centre, dtype=float))
        v[:, 3:] = np.einsum("nji,j->ni", q.R, w)
        return v.ravel()

    def impose(self, q: Configuration, v: FloatArray, vdot: FloatArray, t: float) -> None:
        """Nothing is eliminated: every joint is a constraint row."""

    # ---- forces ---------------------------------------------------------------------------
    def _element_states(self, q: Configuration) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        c = self.conn
        return q.x[c[:, 0]], q.x[c[:, 1]], q.R[c[:, 0]], q.R[c[:, 1]]

    def strain_rates(self, q: Configuration, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Time derivatives of ``(Gamma, kappa)`` (n_el, 3) along the velocity ``v``.

        Central difference along ``q o exp(+-h v)``, with ``h`` chosen so that the largest
        scaled displacement ``h |v| / scale`` is 1e-5 (truncation ~1e-10, round-off ~1e-11
        relative), whatever the size of ``v``.
        """
        vmax = float(np.max(np.abs(v) / self.dof_scale)) if v.size else 0.0
        if vmax == 0.0:
            z = np.zeros((len(self.L0), 3))
            return z, z.copy()
        h = 1e-5 / vmax
        qp = self.integrate(q, h * v)
        qm = self.integrate(q, -h * v)
        Gp, Kp = beam3d.element_strains(*self._element_states(qp), self.L0)
        Gm, Km = beam3d.element_strains(*self._element_states(qm), self.L0)
        return (Gp - Gm) / (2 * h), (Kp - Km) / (2 * h)

    def _resultants(
        self, kin: beam3d.ElementKinematics, q: Configuration, v: FloatArray | None
    ) -> tuple[FloatArray, FloatArray]:
        n = self.CG * kin.Gamma
        m = self.CK * kin.kappa
        beta = self.model.rayleigh_beta
        if beta > 0 and v is not None:
            Gd, Kd = self.strain_rates(q, v)
            n = n + beta * self.CG * Gd
            m = m + beta * self.CK * Kd
        return n, m

    def element_section_forces_at(self, q: Configuration, v: FloatArray | None = None) -> FloatArray:
        """``[N, Vy, Vz, T, My, Mz]`` (n_el, 6) at the element midpoints (elastic + damping), N and N m."""
        kin = beam3d.element_kinematics(*self._element_states(q), self.L0)
        n, m = self._resultants(kin, q, v)
        return np.concatenate((n, m), axis=1)

    def internal_force(self, q: Configuration, v: FloatArray | None) -> FloatArray:
        """Elastic and damping nodal forces of the beams, (n_tan,) (compiled kernel without damping)."""
        if len(self.L0) == 0:
            return np.zeros(self.n_tan)
        if self.model.rayleigh_beta <= 0 or v is None:
            return kernels3d.beam_forces(q.x, q.R, self.conn, self.L0, self.CG, self.CK, self.n_tan)
        kin = beam3d.element_kinematics(*self._element_states(q), self.L0)
        n, m = self._resultants(kin, q, v)
        fe = beam3d.forces_from_resultants(kin, n, m)
        return np.asarray(np.bincount(self._edofs_flat, weights=fe.ravel(), minlength=self.n_tan), dtype=float)

    def stiffness(self, q: Configuration) -> FloatArray:
        """Elastic tangent stiffness (n_tan, n_tan), Lie-group right trivialisation (analytic,
        `flexdyn.nonlinear.spatial.kernels3d`)."""
        if len(self.L0) == 0:
            return np.zeros((self.n_tan, self.n_tan))
        return kernels3d.beam_tangent(q.x, q.R, self.conn, self.L0, self.CG, self.CK, self.n_tan)

    def external_force(self, q: Configuration, t: float) -> FloatArray:
        """Gravity, point loads and applied joint torques, (n_tan,)."""
        f = self.f_gravity.copy()
        for node, d, force, moment, scale in self._loads:
            s = 1.0 if scale is None else scale(t)[0]  # type: ignore[operator]
            R = q.R[node]
            Fb = R.T @ force
            f[6 * node : 6 * node + 3] += s * force
            f[6 * node + 3 : 6 * node + 6] += s * (R.T @ moment + np.cross(d, Fb))
        for jc, drive in self.torques:
            tau = drive.signal(t)[0]
            f[6 * jc.node_b + 3 : 6 * jc.node_b + 6] += tau * jc.n_b
            if jc.node_a is not None:
                f[6 * jc.node_a + 3 : 6 * jc.node_a + 6] -= tau * jc.n_a
        return f

    def gyroscopic(self, v: FloatArray, *, tangent: bool) -> tuple[FloatArray, FloatArray | None]:
        """Gyroscopic forces ``W x (J W)`` (n_tan,) and, with ``tangent``, their derivative (n_tan, n_tan)."""
        W = v.reshape(-1, 6)[:, 3:]
        JW = np.einsum("nij,nj->ni", self.node_inertia, W)
        f = np.zeros((self.n_nodes, 6))
        f[:, 3:] = cross_rows(W, JW)
        if not tangent:
            return f.ravel(), None
        blocks = hat(W) @ self.node_inertia - hat(JW)
        if self.sparse:
            return f.ravel(), sp.coo_matrix((blocks.ravel(), (self._rot_rows, self._rot_cols)),
                                            shape=(self.n_tan, self.n_tan)).tocsr()
        C = np.zeros(self.n_tan * self.n_tan)
        C[self._rot_block_index] = blocks.ravel()
        return f.ravel(), C.reshape(self.n_tan, self.n_tan)

    # ---- constraints ------------------------------------------------------------------------
    def constraints(self, q: Configuration, t: float) -> tuple[FloatArray, FloatArray]:
        """Values ``g`` (n_con,) and Jacobian ``G`` (n_con, n_tan): the joints, then the distances."""
        g, G = self.joint_set.evaluate(q.x, q.R, t)
        if self.distances:
            gd, Gd = cylinders3d.distance_rows(self.distances, q.x, q.R, t, self.n_tan)
            g, G = np.concatenate((g, gd)), np.vstack((G, Gd))
        if self.sliders:
            gs, Gs = sliders3d.slider_rows(self.sliders, q.x, q.R, t, self.n_tan)
            g, G = np.concatenate((g, gs)), np.vstack((G, Gs))
        return g, G

    def constraints_by_joint(self, q: Configuration, t: float) -> tuple[FloatArray, FloatArray]:
        """Same as `constraints`, one joint at a time (a cross-check of the vectorised path)."""
        g = np.zeros(self.n_con)
        G = np.zeros((self.n_con, self.n_tan))
        if self.distances:
            dist = slice(self.n_joint_rows, self.n_joint_rows + len(self.distances))
            g[dist], G[dist] = cylinders3d.distance_rows(self.distances, q.x, q.R, t, self.n_tan)
        rows: list[JointConstraint | sliders3d.Slider3D] = [*self.joints, *self.sliders]
        for jc in rows:
            vals, Ja, Jb = jc.evaluate(q.x, q.R, t)
            r = slice(jc.row, jc.row + jc.n_rows)
            g[r] = vals
            G[r, 6 * jc.node_b : 6 * jc.node_b + 6] += Jb
            if jc.node_a is not None:
                G[r, 6 * jc.node_a : 6 * jc.node_a + 6] += Ja
        return g, G

    def constraint_jacobian(self, q: Configuration, t: float = 0.0) -> FloatArray:
        return self.constraints(q, t)[1]

    def constraint_acceleration_rhs(self, q: Configuration, v: FloatArray, t: float) -> FloatArray:
        """``-(d^2 g/dt^2 at vdot = 0)``: the right side of ``G vdot = ...`` (second central difference)."""
        h = 1e-4
        gp = self.constraints(self.integrate(q, h * v), t + h)[0]
        g0 = self.constraints(q, t)[0]
        gm = self.constraints(self.integrate(q, -h * v), t - h)[0]
        return -(gp - 2 * g0 + gm) / (h * h)

    def evaluate(
        self, q: Configuration, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float, *, tangent: bool
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
        """Residual ``r`` (n_tan,), constraints ``g``, Jacobian ``G``, and with ``tangent`` the
        stiffness ``K = dr/dq`` and damping ``C = dr/dv`` (n_tan, n_tan)."""
        if tangent and self.pattern is not None:
            return self._evaluate_blocks(q, v, vdot, lam, t)
        fg, Cg = self.gyroscopic(v, tangent=tangent)
        # the sparse mass (a banded block pattern) in products: the dense one costs O(n^2) a call
        r = self._mass_csr @ vdot + fg + self.internal_force(q, v) - self.external_force(q, t)
        alpha = self.model.rayleigh_alpha
        if alpha > 0:
            r += alpha * (self._mass_csr @ v)
        g, G = self.constraints(q, t)
        if self.n_con:
            r += G.T @ lam
        Ks = Cs = None
        if self.springs:
            Fs, Ks, Cs, _ = self.spring_forces(q, v, t, tangent=tangent)
            r += Fs
        if not tangent:
            return r, g, G, None, None
        assert Cg is not None
        beta = self.model.rayleigh_beta
        if self.sparse:  # CSR throughout (`flexdyn.nonlinear.integrator` factorises it sparse)
            K = self._stiffness_sparse(q)
            C = Cg
            if alpha > 0:
                C = C + alpha * self._mass_csr
            if beta > 0:
                C = C + beta * K
            if Ks is not None and Cs is not None:
                K, C = K + sp.csr_matrix(Ks), C + sp.csr_matrix(Cs)
            return r, g, G, K, C
        K = self.stiffness(q)
        C = Cg  # fresh arrays: updated in place (each dense n^2 operation costs ~0.3 ms at 400 DOFs)
        if alpha > 0:
            C += alpha * self.mass
        if beta > 0:
            C += beta * K
        if Ks is not None and Cs is not None:
            K += Ks
            C += Cs
        return r, g, G, K, C

    def _evaluate_blocks(self, q: Configuration, v: FloatArray, vdot: FloatArray, lam: FloatArray, t: float
                         ) -> tuple[FloatArray, FloatArray, FloatArray, Any, None]:
        """`evaluate` with the tangent as `TangentBlocks` (the fixed-pattern path, no cylinders):
        the element tangents come with the elastic forces from one kernel pass."""
        W = v.reshape(-1, 6)[:, 3:]
        JW = np.einsum("nij,nj->ni", self.node_inertia, W)
        f = np.zeros((self.n_nodes, 6))
        f[:, 3:] = cross_rows(W, JW)
        gyro = hat(W) @ self.node_inertia - hat(JW)
        blocks = np.empty((len(self.L0), 12, 12))
        F = np.zeros(self.n_tan)
        kernels3d.beam_forces_and_blocks(q.x, q.R, self.conn, self.L0, self.CG, self.CK, F, blocks)
        if self.model.rayleigh_beta > 0:
            F = self.internal_force(q, v)  # elastic + damping (NumPy path)
        r = self._mass_csr @ vdot + f.ravel() + F - self.external_force(q, t)
        if self.model.rayleigh_alpha > 0:
            r += self.model.rayleigh_alpha * (self._mass_csr @ v)
        g, G = self.constraints(q, t)
        if self.n_con:
            r += G.T @ lam
        return r, g, G, TangentBlocks(blocks, gyro), None

    def factor_iteration_matrix(self, K: TangentBlocks, G: FloatArray, dq: FloatArray, bp: float, gp: float) -> Any:
        """The factorised iteration matrix of the fixed-pattern path (`iteration3d`)."""
        assert self.pattern is not None
        Jr = right_jacobian(dq.reshape(-1, 6)[:, 3:])
        return self.pattern.factor(K.elements, self.conn, K.gyro, G, Jr, bp, gp, self.model.rayleigh_alpha,
                                   self.model.rayleigh_beta)

    def _stiffness_sparse(self, q: Configuration) -> Any:
        """`stiffness` in CSR form, from the element blocks (duplicates summed)."""
        n = self.n_tan
        blocks = np.empty((len(self.L0), 12, 12))
        kernels3d.beam_forces_and_blocks(q.x, q.R, self.conn, self.L0, self.CG, self.CK, np.zeros(n), blocks)
        return sp.coo_matrix((blocks.ravel(), (self._k_rows, self._k_cols)), shape=(n, n)).tocsr()

    def spring_forces(self, q: Configuration, v: FloatArray | None, t: float, *, tangent: bool = False
                      ) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray]:
        """Compliant cylinders: force (n_tan,), stiffness and damping tangents, axial forces (N)
        (`flexdyn.nonlinear.spatial.cylinders3d`)."""
        if not self.springs:
            z = np.zeros((self.n_tan, self.n_tan)) if tangent else None
            return np.zeros(self.n_tan), z, z, np.zeros(0)
        return cylinders3d.spring_forces(self.springs, q.x, q.R, v, t, self.n_tan, self.model.rayleigh_beta,
                                         tangent=tangent)

    def spring_stiffness(self, q: Configuration, t: float) -> FloatArray:
        """Tangent stiffness of the compliant cylinders (n_tan, n_tan) (zero without cylinders)."""
        K = self.spring_forces(q, None, t, tangent=True)[1]
        assert K is not None
        return K

    # ---- energies ----------------------------------------------------------------------------
    def kinetic_energy(self, v: FloatArray) -> float:
        return float(0.5 * v @ self.mass @ v)

    def strain_energy(self, q: Configuration) -> float:
        if len(self.L0) == 0:
            return 0.0
        return float(np.sum(beam3d.strain_energy(*self._element_states(q), self.L0, self.CG, self.CK)))

    def gravity_potential(self, q: Configuration) -> float:
        """``-g . (sum of m x)`` with the consistent translational mass, J."""
        xflat = np.zeros(self.n_tan)
        xflat.reshape(-1, 6)[:, :3] = q.x
        return float(-(self._gvec @ self.mass @ xflat))

    # ---- outputs -----------------------------------------------------------------------------
    def anchor_positions(self, qs: list[Configuration], a: Anchor) -> FloatArray:
        """Positions (n_t, 3) m of an anchor over a list of configurations."""
        pc = ProblemCollector()
        node, d = self._anchor(a, pc, "output")
        pc.raise_if_any()
        assert node is not None
        return np.array([q.x[node] + q.R[node] @ d for q in qs])

    def joint(self, name: str) -> JointConstraint:
        try:
            return self._joint_by_name[name]
        except KeyError:
            raise KeyError(f"system '{self.model.name}' has no joint '{name}'") from None

    def _joint_frames(self, qs: list[Configuration], jc: JointConstraint) -> tuple[FloatArray, FloatArray]:
        """Rotations of a joint's two nodes over a trajectory, (n_t, 3, 3) each (ground: I)."""
        Rb = np.stack([q.R[jc.node_b] for q in qs])
        if jc.node_a is None:
            Ra = np.broadcast_to(np.eye(3), Rb.shape)
        else:
            Ra = np.stack([q.R[jc.node_a] for q in qs])
        return Ra, Rb

    def joint_motion(self, qs: list[Configuration], vs: FloatArray, name: str) -> tuple[FloatArray, FloatArray]:
        """Relative angle (rad, unwrapped) and angular velocity (rad/s) of a revolute joint."""
        jc = self.joint(name)
        Ra, Rb = self._joint_frames(qs, jc)
        ub = np.einsum("tij,j->ti", Rb, jc.u_b)
        ang = np.unwrap(np.arctan2(np.einsum("tij,j,ti->t", Ra, jc.w_a, ub), np.einsum("tij,j,ti->t", Ra, jc.u_a, ub)))
        n = np.einsum("tij,j->ti", Ra, jc.n_a)
        wb = np.einsum("tij,tj->ti", Rb, vs[:, 6 * jc.node_b + 3 : 6 * jc.node_b + 6])
        if jc.node_a is None:
            wa = np.zeros_like(wb)
        else:
            wa = np.einsum("tij,tj->ti", Ra, vs[:, 6 * jc.node_a + 3 : 6 * jc.node_a + 6])
        return ang, np.einsum("ti,ti->t", n, wb - wa)

    def drive_torque(self, qs: list[Configuration], lams: FloatArray, times: FloatArray, name: str) -> FloatArray:
        """Torque (N m) the drive of a prescribed revolute applies to ``b`` about the joint axis:
        ``-lam_k (dg_k/dtheta_b . n_b)`` of its prescribed-angle row ``k``."""
        jc = self.joint(name)
        if jc.signal is None:
            raise KeyError(f"joint '{name}' has no prescribed angle")
        Ra, Rb = self._joint_frames(qs, jc)
        phi = np.array([jc.signal(float(t))[0] for t in times])
        left = np.cos(phi)[:, None] * jc.w_a - np.sin(phi)[:, None] * jc.u_a  # (n_t, 3), frame a
        Q = np.einsum("tji,tjk->tik", Ra, Rb)
        QtL = np.einsum("tji,tj->ti", Q, left)
        # dg/dtheta_b = -(Q^T l) x u_b; its component along n_b = -(Q^T l).(u_b x n_b)
        dg = -(QtL @ np.cross(jc.u_b, jc.n_b))
        return np.asarray(-lams[:, jc.row + jc.n_rows - 1] * dg)

    def energies(self, qs: list[Configuration], vs: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Kinetic, strain and gravity energies (J) over a trajectory, (n_t,) each."""
        # the sparse mass: the dense triple product costs O(n_t n_tan^2) (5 s at 128 elements)
        kinetic = 0.5 * np.einsum("ti,ti->t", vs, np.asarray(self._mass_csr @ vs.T).T)
        x = np.stack([q.x for q in qs])
        xflat = np.zeros((len(qs), self.n_nodes, 6))
        xflat[:, :, :3] = x
        gravity = -(xflat.reshape(len(qs), -1) @ self.f_gravity)
        if len(self.L0) == 0:
            return kinetic, np.zeros(len(qs)), gravity
        R = np.stack([q.R for q in qs])
        strain = np.empty(len(qs))
        # compiled (the NumPy element over n_t n_el batches was ~40 % of the post-processing)
        kernels3d.strain_energies(x, R, self.conn, self.L0, self.CG, self.CK, strain)
        return kinetic, strain, gravity

    def section_force_history(self, qs: list[Configuration], vs: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Section forces over a trajectory, all time steps in one vectorised pass.

        Returns ``(mid, ends)``: ``mid`` (n_t, n_el, 6) the element-midpoint resultants
        ``[N, Vy, Vz, T, My, Mz]`` (the element's exact constant strains), ``ends`` (n_t, n_el,
        2, 6) the resultants at the two element ends from the element's nodal forces (end 1:
        ``-[R1^T f_x1, m_1]``, end 2: ``[R2^T f_x2, m_2]``, each in its node's section frame),
        which carry the linear moment variation along the element (shear x length).
        """
        n_t, n_el = len(qs), len(self.L0)
        if n_el == 0:
            return np.zeros((n_t, 0, 6)), np.zeros((n_t, 0, 2, 6))
        x = np.stack([q.x for q in qs])
        R = np.stack([q.R for q in qs])
        c = self.conn
        x1, x2 = x[:, c[:, 0]].reshape(-1, 3), x[:, c[:, 1]].reshape(-1, 3)
        R1, R2 = R[:, c[:, 0]].reshape(-1, 3, 3), R[:, c[:, 1]].reshape(-1, 3, 3)
        L0 = np.tile(self.L0, n_t)
        kin = beam3d.element_kinematics(x1, x2, R1, R2, L0)
        CG, CK = np.tile(self.CG, (n_t, 1)), np.tile(self.CK, (n_t, 1))
        n_res, m_res = CG * kin.Gamma, CK * kin.kappa
        beta = self.model.rayleigh_beta
        if beta > 0:
            rates = [self.strain_rates(q, vs[i]) for i, q in enumerate(qs)]
            n_res = n_res + beta * CG * np.concatenate([r[0] for r in rates])
            m_res = m_res + beta * CK * np.concatenate([r[1] for r in rates])
        f = beam3d.forces_from_resultants(kin, n_res, m_res)
        ends = np.empty((n_t * n_el, 2, 6))
        ends[:, 0, :3] = -np.einsum("nji,nj->ni", R1, f[:, 0:3])
        ends[:, 0, 3:] = -f[:, 3:6]
        ends[:, 1, :3] = np.einsum("nji,nj->ni", R2, f[:, 6:9])
        ends[:, 1, 3:] = f[:, 9:12]
        mid = np.concatenate((n_res, m_res), axis=1)
        return mid.reshape(n_t, n_el, 6), ends.reshape(n_t, n_el, 2, 6)

    def beam_stations(self, beam: str, mid: FloatArray, ends: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Arc lengths (m) of a beam's nodes and element midpoints, and the section forces there
        (n_t, n_s, 6): element ends averaged at interior nodes, midpoint resultants between."""
        sl = self.beam_elements[beam]
        le = self.L0[sl]
        n = len(le)
        nodes = np.concatenate(([0.0], np.cumsum(le)))
        s = np.empty(2 * n + 1)
        s[0::2] = nodes
        s[1::2] = nodes[:-1] + 0.5 * le
        e = ends[:, sl]
        vals = np.empty((mid.shape[0], 2 * n + 1, 6))
        vals[:, 1::2] = mid[:, sl]
        vals[:, 0] = e[:, 0, 0]
        vals[:, -1] = e[:, -1, 1]
        if n > 1:
            vals[:, 2:-1:2] = 0.5 * (e[:, :-1, 1] + e[:, 1:, 0])
        return s, vals


def interpolate_stations(stations: FloatArray, values: FloatArray, s: FloatArray) -> FloatArray:
    """Piecewise-linear interpolation of station values (..., n_st, k) to arc lengths ``s`` (m)."""
    i = np.clip(np.searchsorted(stations, s, side="right") - 1, 0, len(stations) - 2)
    w = (s - stations[i]) / (stations[i + 1] - stations[i])
    return np.asarray(values[..., i, :] * (1 - w)[:, None] + values[..., i + 1, :] * w[:, None])

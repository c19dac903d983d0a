"""The instantaneous structure of a planar mechanism (KED, DESIGN.md 3.5, issue 4).

At each rigid configuration ``q_r(t)`` the mechanism is frozen into a linear elastic structure
whose coordinates ``z`` are the small elastic displacements about the rigid pose (global axes):

* a **flexible beam member** becomes planar frame elements (`flexdyn.fem.frame2d`) along its
  segments, ``n_elements`` per segment, 3 DOFs ``(u, v, theta)`` per node; segments meeting at a
  point of the member share that node rigidly (all three DOFs);
* every **other body** is a rigid body with 3 DOFs ``(u, v, theta)`` at its centre of mass, with
  its mass and inertia; its points move rigidly with it, ``u_P = u + theta x r_P``;
* **pins** join the translations of the point on the two bodies (the rotations stay free); a pin
  to the ground holds the point; a **slider** holds the point across its guide and the body's
  rotation;
* a **flexible cylinder** is an axial spring ``k(l) e e^T`` between its two ends, ``k`` from
  `flexdyn.model.mechanism.Cylinder.stiffness` at its current length ``l`` (two-chamber or the
  seed's one-chamber model); a **rigid cylinder** is a rigid distance constraint
  ``e^T (u_rod - u_base) = 0``;
* **payloads**, cylinder end masses and a flexible member's extra masses are point masses at
  their points (on a rigid body: ``G^T diag(m, m, J) G`` with the rigid offset; on a member: at
  the node).

The constraints ``C z = 0`` are eliminated, ``z = T y``, with ``T`` an orthonormal basis of the
null space of ``C`` (`flexdyn.ked.constraints`: QR or SVD of ``C^T``, stacked over the instants; the
basis need not be the same from one instant to the next, because the integrators carry the state
in the full coordinates). A driven pin holds the relative rotation of its bodies. The full
coordinates keep their meaning from one instant to the next, which is what the KED integrators
need (`flexdyn.ked.system.SegmentMatrices.T`).

Loads (the rigid motion's d'Alembert loads plus gravity and external forces): on a rigid body
``m (g - a_cm)`` and ``-J alpha``; on a point mass ``m (g - a_P)`` with
``a_P = a_cm + alpha x r - omega^2 r`` and ``-J alpha``; on a member's elements the consistent
``M_e (g - a_nodes)``, where ``a_nodes`` holds each node's rigid acceleration and ``alpha`` on its
rotation DOF (the Hermite interpolation reproduces the rigid acceleration field exactly). External
point forces enter as ``G^T F``.

What this linear model leaves out (as the seed does): the geometric stiffness of the preloaded
members and cylinders (pendulum stiffness of hanging bodies, P-delta), the Coriolis and
centrifugal coupling of the elastic motion, and the feedback of the elastic motion on the rigid
one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from flexdyn.fem.frame2d import element_matrices, shear_parameter
from flexdyn.ked.attachments import Attachments, attachment_geometry, axial_rows, positions_along
from flexdyn.ked.constraints import block_index, constraint_rows, null_space_stack, scatter_add, unheld_dofs
from flexdyn.ked.flexible import FLEXIBLE_CHOICES, resolve_flexible
from flexdyn.ked.triples import rotate_triples
from flexdyn.model.mechanism import BeamMember, Cylinder, LoadCase, Mechanism
from flexdyn.model.sections import Section

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Frame = Literal["global", "co-rotated"]

__all__ = [
    "FLEXIBLE_CHOICES",
    "Attachments",
    "InstantaneousStructure",
    "StackedStates",
    "StructureState",
    "build_structure",
    "resolve_flexible",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class StructureState:
    """The frozen structure at one rigid configuration.

    Attributes
    ----------
    M, K
        Full mass (kg, kg m, kg m^2) and stiffness matrices, (n_dof, n_dof), dense.
    T
        Constraint basis (n_dof, n_free), dense, orthonormal columns: admissible ``z = T y``.
    P
        Total load (gravity, external forces, inertial loads of the rigid motion), (n_dof,) N.
    P_gravity
        Gravity loads alone, (n_dof,) N (for the static sag).
    P_external
        External point forces alone, (n_dof,) N.
    cylinder_stiffness
        Axial stiffness of each flexible cylinder, N/m, (n_flexible_cylinders,).
    C
        Damping matrix of the flexible cylinders' dashpots ``sum c b b^T`` (N s/m), (n_dof,
        n_dof), or None without dashpots (`flexdyn.model.damping`).
    free_dofs
        The DOFs no joint touches (`flexdyn.ked.constraints.unheld_dofs`), if known: ``T``'s
        first columns are their unit vectors, in this order (``T[free_dofs, :len(free_dofs)] = I``,
        zero elsewhere in those columns and rows), so products with ``T`` may gather instead.
    """

    M: FloatArray
    K: FloatArray
    T: FloatArray
    P: FloatArray
    P_gravity: FloatArray
    cylinder_stiffness: FloatArray
    P_external: FloatArray
    label: str = ""
    C: FloatArray | None = None
    free_dofs: IntArray | None = None


@dataclass(slots=True, kw_only=True)
class StackedStates:
    """`StructureState` fields stacked over instants (leading axis n_s), as
    `InstantaneousStructure.stacked_states` assembles them: the preparation of KED's instants
    works on the stacks and makes the per-instant states (views into them) last (`as_list`).
    ``M`` (n, n) instead of (n_s, n, n): the same mass matrix at every instant (co-rotated
    coordinates, `InstantaneousStructure.body_mass`), one array that every state shares."""

    M: FloatArray
    K: FloatArray
    T: FloatArray
    P: FloatArray
    P_gravity: FloatArray
    P_external: FloatArray
    cylinder_stiffness: FloatArray
    labels: list[str]
    C: FloatArray | None = None
    free_dofs: IntArray | None = None

    def as_list(self) -> list[StructureState]:
        """One `StructureState` per instant (views into the stacks)."""
        C = self.C
        return [
            StructureState(
                M=self.M if self.M.ndim == 2 else self.M[i], K=self.K[i], T=self.T[i], P=self.P[i], P_gravity=self.P_gravity[i], P_external=self.P_external[i],
                cylinder_stiffness=self.cylinder_stiffness[i], label=self.labels[i], C=None if C is None else C[i],
                free_dofs=self.free_dofs,
            )
            for i in range(len(self.labels))
        ]


@dataclass(slots=True, kw_only=True)
class InstantaneousStructure:
    """Topology of the frozen structure of one mechanism, load case and flexibility choice.

    Build it with `build_structure`; `state` evaluates it at a rigid configuration.
    """

    mechanism: Mechanism
    case: LoadCase
    flexible_members: tuple[str, ...]
    flexible_cylinders: tuple[str, ...]
    rigid_cylinders: tuple[str, ...]
    n_dof: int
    n_bodies: int
    # rigid bodies
    rigid_body: IntArray
    rigid_dof: IntArray
    rigid_mass: FloatArray
    rigid_inertia: FloatArray
    # member nodes and elements
    node_body: IntArray
    node_local: FloatArray
    node_dof: IntArray
    el_nodes: IntArray
    el_E: FloatArray
    el_A: FloatArray
    el_I: FloatArray
    el_rho: FloatArray
    el_phi: FloatArray  # Timoshenko shear-flexibility ratio 12 E I / (G A_s L^2) of each element
    el_member: tuple[str, ...]
    el_section: tuple[Section, ...]
    # attachments
    att: Attachments
    att_index: dict[tuple[int, str], int]
    # point masses
    lump_att: IntArray
    lump_mass: FloatArray
    lump_inertia: FloatArray
    # external forces
    force_att: IntArray
    force_vec: FloatArray
    force_scale: tuple[object, ...]
    # joints
    pin_a: IntArray
    pin_b: IntArray
    pin_names: tuple[str, ...]
    slider_att: IntArray
    slider_normal: FloatArray
    motor_a: IntArray
    motor_b: IntArray
    # cylinders
    cyl_flex: tuple[Cylinder, ...]
    cyl_flex_base: IntArray
    cyl_flex_rod: IntArray
    cyl_rigid: tuple[Cylinder, ...]
    cyl_rigid_base: IntArray
    cyl_rigid_rod: IntArray
    gravity: FloatArray
    # named points -> attachment of their first carrier (or -1 on the ground)
    point_att: dict[str, int] = field(default_factory=dict)
    _el_dofs: IntArray = field(default_factory=lambda: np.zeros((0, 6), np.int64))
    _member_blocks: list[tuple[int, int, int, FloatArray, FloatArray]] = field(default_factory=list)
    _member_nodes: dict[int, IntArray] = field(default_factory=dict)
    _constant: dict[str, Any] = field(default_factory=dict)  # what does not change along the motion, made once

    # -- the one assembly, batched over time --------------------------------------------------
    def states(
        self,
        Q: FloatArray,
        Qd: FloatArray,
        Qdd: FloatArray,
        times: FloatArray,
        *,
        force_scales: FloatArray | None = None,
        cylinder_stiffness: FloatArray | None = None,
        cylinder_damping: FloatArray | None = None,
    ) -> list[StructureState]:
        """Assemble M, K, T and the loads at many rigid states ``(Q, Qd, Qdd)`` at once, vectorised
        over time: the one assembly of the frozen structure (`state` is a batch of one); the
        arguments are those of `stacked_states`, whose stacks these states are views of."""
        return self.stacked_states(Q, Qd, Qdd, times, force_scales=force_scales, cylinder_stiffness=cylinder_stiffness,
                                   cylinder_damping=cylinder_damping).as_list()

    def stacked_states(
        self,
        Q: FloatArray,
        Qd: FloatArray,
        Qdd: FloatArray,
        times: FloatArray,
        *,
        force_scales: FloatArray | None = None,
        cylinder_stiffness: FloatArray | None = None,
        cylinder_damping: FloatArray | None = None,
        frame: Frame = "global",
    ) -> StackedStates:
        """`states`, stacked over the instants (`StackedStates`).

        ``Q, Qd, Qdd``: (n_s, 3 n_bodies); ``times`` (n_s,) s; ``force_scales`` (n_s, n_forces)
        scales the external forces (their signals at each time); ``cylinder_stiffness``
        (n_s, n_flexible_cylinders) N/m, if given, replaces the evaluation of each flexible
        cylinder's stiffness at its current length (`cylinder_stiffness_along`);
        ``cylinder_damping`` (n_flexible_cylinders,) N s/m, if given, the dashpots of ``C``.

        ``frame="co-rotated"``: every DOF triple's ``(u, v)`` in its body's axes
        (`flexdyn.ked.corotation`), assembled so from the start: the members' body-frame ``K0``
        and the one `body_mass` as they are, the cylinders' and joints' rows and the loads
        turned (vectors, not matrices), ``T`` the null space of the turned joint rows."""
        n = self.n_dof
        ns = len(Q)
        g = self.gravity
        P = np.zeros((ns, n))
        Pg = np.zeros((ns, n))
        Pe = np.zeros((ns, n))
        a = self.att
        pos, G = self.attachment_geometry(Q)
        body_axes = frame == "co-rotated"
        M: FloatArray = self.body_mass() if body_axes else self._mass(Q, G)
        # rigid bodies
        d, b = self.rigid_dof, self.rigid_body
        if len(b):
            P[:, d] += self.rigid_mass * (g[0] - Qdd[:, 3 * b])
            P[:, d + 1] += self.rigid_mass * (g[1] - Qdd[:, 3 * b + 1])
            P[:, d + 2] += -self.rigid_inertia * Qdd[:, 3 * b + 2]
            Pg[:, d] += self.rigid_mass * g[0]
            Pg[:, d + 1] += self.rigid_mass * g[1]
        # members: the consistent loads M_m (g - a) = R M0 R^T (g - a), turned as vectors
        for b_m, lo, hi, _, M0 in self._member_blocks:
            nn = (hi - lo) // 3
            thm = Q[:, 3 * b_m + 2]
            nodes = self._member_nodes[b_m]
            loc = self.node_local[nodes]
            cm, sm = np.cos(thm)[:, None], np.sin(thm)[:, None]
            nx = cm * loc[:, 0] - sm * loc[:, 1]
            ny = sm * loc[:, 0] + cm * loc[:, 1]
            w, al = Qd[:, 3 * b_m + 2][:, None], Qdd[:, 3 * b_m + 2][:, None]
            ax = Qdd[:, 3 * b_m][:, None] - al * ny - w**2 * nx
            ay = Qdd[:, 3 * b_m + 1][:, None] + al * nx - w**2 * ny
            acc = np.stack([ax, ay, np.broadcast_to(al, ax.shape)], axis=2).reshape(ns, -1)
            g_vec = np.tile([g[0], g[1], 0.0], nn)
            th_nodes = np.broadcast_to(thm[:, None], (ns, nn))
            P[:, lo:hi] += rotate_triples(rotate_triples(g_vec[None, :] - acc, th_nodes, inverse=True) @ M0, th_nodes)
            Pg[:, lo:hi] += rotate_triples(rotate_triples(np.broadcast_to(g_vec, (ns, hi - lo)), th_nodes, inverse=True) @ M0, th_nodes)
        # point masses
        if len(self.lump_att):
            la = self.lump_att
            host, Gl = a.host[la], G[:, la]
            m, J = self.lump_mass, self.lump_inertia
            body = a.body[la]
            bb = np.maximum(body, 0)
            thl, wl, all_ = Q[:, 3 * bb + 2], Qd[:, 3 * bb + 2], Qdd[:, 3 * bb + 2]
            cl, sl = np.cos(thl), np.sin(thl)
            px = cl * a.local[la, 0] - sl * a.local[la, 1]
            py = sl * a.local[la, 0] + cl * a.local[la, 1]
            axl = Qdd[:, 3 * bb] - all_ * py - wl**2 * px
            ayl = Qdd[:, 3 * bb + 1] + all_ * px - wl**2 * py
            f = np.stack([m * (g[0] - axl), m * (g[1] - ayl), -J * all_], axis=2)
            fg = np.broadcast_to(np.stack([m * g[0], m * g[1], np.zeros_like(m)], axis=1), f.shape)
            okh = (host >= 0) & (body >= 0)[:, None]
            scatter_add(P, host[okh], np.einsum("skji,skj->ski", Gl, f)[:, okh])
            scatter_add(Pg, host[okh], np.einsum("skji,skj->ski", Gl, fg)[:, okh])
        if len(self.force_att):
            fa = self.force_att
            host, Gf = a.host[fa], G[:, fa]
            scale = np.ones((ns, len(fa))) if force_scales is None else np.asarray(force_scales, dtype=float).reshape(ns, len(fa))
            f = np.zeros((ns, len(fa), 3))
            f[:, :, :2] = self.force_vec[None] * scale[:, :, None]
            okh = host >= 0
            scatter_add(Pe, host[okh], np.einsum("skji,skj->ski", Gf, f)[:, okh])
            P += Pe
        K, k_cyl, C_all = self._stiffness(Q, pos, G, cylinder_stiffness, cylinder_damping, frame)
        # constraints and their null spaces
        C = constraint_rows(self, pos, G, a.host, n)
        if body_axes:
            ang = self.triple_angles(Q)
            C = rotate_triples(C, ang[:, None, :], inverse=True)  # the rows of C R: C z = C R z_c
            P, Pg, Pe = (rotate_triples(v, ang, inverse=True) for v in (P, Pg, Pe))
        else:
            M, K = _symmetric(M), _symmetric(K)  # co-rotated, both are symmetric as assembled
        Ts = null_space_stack(C, n, times, self.mechanism.name)
        free = unheld_dofs(C)  # T's first columns
        return StackedStates(M=M, K=K, T=Ts, P=P, P_gravity=Pg, P_external=Pe, cylinder_stiffness=k_cyl,
                             labels=[f"t = {float(t):.6g} s" for t in times], C=C_all, free_dofs=free)

    def _mass(self, Q: FloatArray, G: FloatArray) -> FloatArray:
        """The mass matrices (n_s, n, n), global axes, at configurations ``Q`` (attachment maps
        ``G``), not yet symmetrised: rigid bodies, the members' turned ``M0``, point masses."""
        n, ns = self.n_dof, len(Q)
        M = np.zeros((ns, n, n))
        d = self.rigid_dof
        if len(d):
            M[:, d, d] += self.rigid_mass
            M[:, d + 1, d + 1] += self.rigid_mass
            M[:, d + 2, d + 2] += self.rigid_inertia
        for b_m, lo, hi, _, M0 in self._member_blocks:
            M[:, lo:hi, lo:hi] += _turned_blocks(M0, Q[:, 3 * b_m + 2])
        if len(self.lump_att):
            la = self.lump_att
            D = np.zeros((len(la), 3, 3))
            D[:, 0, 0] = D[:, 1, 1] = self.lump_mass
            D[:, 2, 2] = self.lump_inertia
            Gl = G[:, la]
            blocks = np.einsum("skji,kjl,sklm->skim", Gl, D, Gl)
            flat, valid = block_index(self.att.host[la], n)
            scatter_add(M.reshape(ns, n * n), flat[valid], blocks.reshape(ns, -1)[:, valid.ravel()])
        return M

    def body_mass(self) -> FloatArray:
        """The mass matrix (n, n) in co-rotated coordinates: the same at every configuration
        (each triple's body carries its masses, members and point masses alike, and turns
        with them), so it is the global one at zero angles, where body and global axes agree.
        Made once, read-only (every co-rotated state shares it)."""
        if "body_mass" not in self._constant:
            Q0 = np.zeros((1, 3 * self.n_bodies))
            M = _symmetric(self._mass(Q0, self.attachment_geometry(Q0)[1]))[0]
            M.setflags(write=False)
            self._constant["body_mass"] = M
        return np.asarray(self._constant["body_mass"])

    def _body_stiffness(self) -> FloatArray:
        """The members' body-frame ``K0`` (n, n), co-rotated coordinates: constant."""
        if "body_stiffness" not in self._constant:
            K = np.zeros((self.n_dof, self.n_dof))
            for _, lo, hi, K0, _ in self._member_blocks:
                K[lo:hi, lo:hi] += K0
            K.setflags(write=False)
            self._constant["body_stiffness"] = K
        return np.asarray(self._constant["body_stiffness"])

    def triple_bodies(self) -> IntArray:
        """Body index owning each DOF triple ``(u, v, theta)``, shape (n_dof // 3,)."""
        owner = np.zeros(self.n_dof // 3, dtype=np.int64)
        owner[self.node_dof // 3] = self.node_body
        owner[self.rigid_dof // 3] = self.rigid_body
        return owner

    def triple_angles(self, Q: FloatArray) -> FloatArray:
        """Angle of each DOF triple's body at configurations ``Q`` (n_s, 3 n_bodies): (n_s, n_triples) rad."""
        return np.asarray(Q[:, 3 * self.triple_bodies() + 2])

    def _stiffness(self, Q: FloatArray, pos: FloatArray, G: FloatArray, cylinder_stiffness: FloatArray | None,
                   cylinder_damping: FloatArray | None, frame: Frame = "global") -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """The elastic stiffness (n_s, n, n) at configurations ``Q`` (attachment geometry ``pos``,
        ``G``) in ``frame``: the members' turned body-frame ``K0`` (co-rotated: ``K0`` as it
        is), then the flexible cylinders' ``k b b^T`` (co-rotated: ``b`` turned); not
        symmetrised in global axes, symmetric as assembled co-rotated (``K0`` symmetric, each
        ``b_i b_j`` one product). The cylinders' stiffness (n_s, n_c) and the dashpots' ``C``
        (or None). The arguments are those of `stacked_states`."""
        n, ns = self.n_dof, len(Q)
        body_axes = frame == "co-rotated"
        if body_axes:
            K = np.empty((ns, n, n))
            K[...] = self._body_stiffness()
        else:
            K = np.zeros((ns, n, n))
            for b_m, lo, hi, K0, _ in self._member_blocks:
                K[:, lo:hi, lo:hi] += _turned_blocks(K0, Q[:, 3 * b_m + 2])
        k_cyl = np.zeros((ns, len(self.cyl_flex)))
        Kf = K.reshape(ns, n * n)
        C_all: FloatArray | None = None
        if len(self.cyl_flex):
            B, hosts, length = axial_rows(pos, G, self.att.host, self.cyl_flex_base, self.cyl_flex_rod)
            if body_axes:  # each end's host triple turned by its body's angle (a ground end's row is zero)
                ang = self.triple_angles(Q)[:, hosts[:, ::3] // 3]
                B = rotate_triples(B, ang, inverse=True)
            if cylinder_stiffness is not None:
                k_cyl = np.asarray(cylinder_stiffness, dtype=float).reshape(ns, len(self.cyl_flex))
            else:
                for i, cyl in enumerate(self.cyl_flex):
                    k_cyl[:, i] = cyl.stiffness(length[:, i])
            BB = np.einsum("ski,skj->skij", B, B)
            blocks = k_cyl[:, :, None, None] * BB
            flat, valid = block_index(hosts, n)
            scatter_add(Kf, flat[valid], blocks.reshape(ns, -1)[:, valid.ravel()])
            if cylinder_damping is not None:
                C = np.zeros((ns, n * n))
                c_cyl = np.asarray(cylinder_damping, dtype=float).reshape(1, len(self.cyl_flex), 1, 1)
                scatter_add(C, flat[valid], (c_cyl * BB).reshape(ns, -1)[:, valid.ravel()])
                C_all = C.reshape(ns, n, n)
        return K, k_cyl, C_all

    def stiffness_along(self, Q: FloatArray, *, cylinder_stiffness: FloatArray | None = None, frame: Frame = "global") -> FloatArray:
        """The ``K`` of `stacked_states` alone (in ``frame``, no dashpots), bit for bit: the
        seed's structure of instants whose ``M``, ``T`` and loads are known already."""
        pos, G = self.attachment_geometry(Q)
        K = self._stiffness(Q, pos, G, cylinder_stiffness, None, frame)[0]
        return K if frame == "co-rotated" else _symmetric(K)

    def state(
        self,
        q: FloatArray,
        qd: FloatArray,
        qdd: FloatArray,
        t: float,
        *,
        force_scale: FloatArray | None = None,
        cylinder_stiffness: FloatArray | None = None,
    ) -> StructureState:
        """`states` at the one rigid state ``(q, qd, qdd)`` at time ``t`` (s): a batch of one;
        ``force_scale`` (n_forces,), ``cylinder_stiffness`` (n_flexible_cylinders,) N/m."""
        return self.states(
            q[None],
            qd[None],
            qdd[None],
            np.array([float(t)]),
            force_scales=None if force_scale is None else np.asarray(force_scale, dtype=float)[None],
            cylinder_stiffness=None if cylinder_stiffness is None else np.asarray(cylinder_stiffness, dtype=float)[None],
        )[0]

    # -- geometry (`flexdyn.ked.attachments`, `flexdyn.ked.constraints`) ------------------------
    def attachment_geometry(self, Q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Global positions (n_s, k, 2) m and ``G`` maps (n_s, k, 3, 3) of every attachment at
        configurations ``Q`` (n_s, 3 n_bodies) (`flexdyn.ked.attachments.attachment_geometry`)."""
        return attachment_geometry(self.att, Q)

    def constraint_matrices(self, Q: FloatArray) -> FloatArray:
        """The constraint matrices ``C`` (n_s, n_rows, n_dof) at configurations ``Q``: rows of
        each pin (2), slider (2), driven pin (1) and rigid cylinder (1), in that order."""
        pos, G = self.attachment_geometry(Q)
        return constraint_rows(self, pos, G, self.att.host, self.n_dof)

    def cylinder_stiffness_along(self, q: FloatArray) -> FloatArray:
        """Stiffness of each flexible cylinder at configurations ``q`` (n_t, 3 n_bodies): (n_t, n_c) N/m."""
        out = np.zeros((len(q), len(self.cyl_flex)))
        if len(self.cyl_flex):
            base = positions_along(q, self.att.body[self.cyl_flex_base], self.att.local[self.cyl_flex_base])
            rod = positions_along(q, self.att.body[self.cyl_flex_rod], self.att.local[self.cyl_flex_rod])
            lengths = np.linalg.norm(rod - base, axis=2)
            for i, cyl in enumerate(self.cyl_flex):
                out[:, i] = cyl.stiffness(lengths[:, i])
        return out

    def positions_along(self, q: FloatArray, body: IntArray, local: FloatArray) -> FloatArray:
        """Rigid global positions of body-fixed points over configurations ``q`` (n_t, 3 n_b):
        (n_t, k, 2) m (`flexdyn.ked.attachments.positions_along`)."""
        return positions_along(q, body, local)


def _symmetric(A: FloatArray) -> FloatArray:
    """``(A + A^T) / 2`` of a stack (n_s, n, n)."""
    return np.asarray(0.5 * (A + np.transpose(A, (0, 2, 1))))


def _turned_blocks(A0: FloatArray, theta: FloatArray) -> FloatArray:
    """``R A0 R^T`` (n_s, m, m) of a member's body-frame matrix ``A0`` (m, m), ``R`` block-diagonal
    of each node's rotation by the member's angles ``theta`` (n_s,)."""
    ns, nn = len(theta), len(A0) // 3
    R = np.zeros((ns, 3, 3))
    R[:, 0, 0] = R[:, 1, 1] = np.cos(theta)
    R[:, 0, 1] = -np.sin(theta)
    R[:, 1, 0] = np.sin(theta)
    R[:, 2, 2] = 1.0
    return np.asarray(np.einsum("sab,ibjc,sdc->siajd", R, A0.reshape(nn, 3, nn, 3), R, optimize=True).reshape(ns, 3 * nn, 3 * nn))


def build_structure(mechanism: Mechanism, case: LoadCase, flexible: str | Sequence[str] = "all") -> InstantaneousStructure:
    """The constant topology of the instantaneous structure (see the module docstring).

    Parameters
    ----------
    mechanism, case
        The model and the load case (which payloads and forces act, gravity).
    flexible
        ``"all"``, ``"cylinders"``, ``"links"`` or names of beam members and cylinders.
    """
    flex_members, flex_cyls = resolve_flexible(mechanism, flexible)
    index = {b.name: i for i, b in enumerate(mechanism.bodies)}
    n_dof = 0
    rigid_body, rigid_dof, rigid_mass, rigid_inertia = [], [], [], []
    node_body: list[int] = []
    node_local: list[tuple[float, float]] = []
    node_dof: list[int] = []
    # per body: named point -> node index (members) ; rigid: dof offset
    body_dof: dict[int, int] = {}
    member_nodes: dict[int, dict[str, int]] = {}
    member_node_list: dict[int, list[int]] = {}
    el_nodes: list[tuple[int, int]] = []
    el_E, el_A, el_I, el_rho, el_phi = [], [], [], [], []
    el_member: list[str] = []
    el_section: list[Section] = []
    for i, body in enumerate(mechanism.bodies):
        if isinstance(body, BeamMember) and body.name in flex_members:
            named: dict[str, int] = {}
            own: list[int] = []

            def node_at(local: tuple[float, float], body_i: int = i, own_list: list[int] = own) -> int:
                nonlocal n_dof
                node_body.append(body_i)
                node_local.append(local)
                node_dof.append(n_dof)
                n_dof += 3
                own_list.append(len(node_body) - 1)
                return len(node_body) - 1

            for a, bname in body.segments:
                for p in (a, bname):
                    if p not in named:
                        named[p] = node_at(body.local_points[p])
                sa = np.asarray(body.local_points[a])
                sb = np.asarray(body.local_points[bname])
                prev = named[a]
                for j in range(1, body.n_elements + 1):
                    if j < body.n_elements:
                        pt = sa + (sb - sa) * j / body.n_elements
                        nxt = node_at((float(pt[0]), float(pt[1])))
                    else:
                        nxt = named[bname]
                    el_nodes.append((prev, nxt))
                    el_E.append(body.material.E)
                    el_A.append(body.section.A)
                    el_I.append(body.section.Iz)
                    el_rho.append(body.material.rho)
                    length = float(np.linalg.norm(sb - sa)) / body.n_elements
                    el_phi.append(float(shear_parameter(body.material.E, body.section.Iz, body.material.G, body.section.Asy, length)[0]))
                    el_member.append(body.name)
                    el_section.append(body.section)
                    prev = nxt
            member_nodes[i] = named
            member_node_list[i] = own
        else:
            body_dof[i] = n_dof
            rigid_body.append(i)
            rigid_dof.append(n_dof)
            rigid_mass.append(body.mass)
            rigid_inertia.append(body.inertia)
            n_dof += 3

    hosts: list[tuple[int, int, int]] = []
    att_body: list[int] = []
    offsets: list[tuple[float, float]] = []
    locals_: list[tuple[float, float]] = []
    att_index: dict[tuple[int, str], int] = {}
    nl = np.asarray(node_local, dtype=float).reshape(-1, 2)
    nb = np.asarray(node_body, dtype=np.int64)

    def attach(body_name: str | None, point: str) -> int:
        bi = -1 if body_name is None else index[body_name]
        key = (bi, point)
        if key in att_index:
            return att_index[key]
        if bi < 0:
            xy = mechanism.points[point]
            hosts.append((-1, -1, -1))
            att_body.append(-1)
            offsets.append((float(xy[0]), float(xy[1])))
            locals_.append((float(xy[0]), float(xy[1])))
        else:
            body = mechanism.bodies[bi]
            s = body.local_points[point]
            if bi in member_nodes:
                if point in member_nodes[bi]:
                    node = member_nodes[bi][point]
                else:  # a point off the nodes: rigidly offset from the nearest node of the member
                    own = np.asarray(member_node_list[bi])
                    node = int(own[np.argmin(np.linalg.norm(nl[own] - np.asarray(s), axis=1))])
                d = node_dof[node]
                hosts.append((d, d + 1, d + 2))
                offsets.append((float(s[0] - nl[node, 0]), float(s[1] - nl[node, 1])))
            else:
                d = body_dof[bi]
                hosts.append((d, d + 1, d + 2))
                offsets.append((float(s[0]), float(s[1])))
            att_body.append(bi)
            locals_.append((float(s[0]), float(s[1])))
        att_index[key] = len(hosts) - 1
        return att_index[key]

    # point masses
    lump_att, lump_mass, lump_inertia = [], [], []
    selected = mechanism.acting_loads(case)
    for payload in mechanism.payloads:
        if payload.name in selected:
            lump_att.append(attach(payload.body, payload.point))
            lump_mass.append(payload.mass)
            lump_inertia.append(payload.inertia)
    for c in mechanism.cylinders:
        for carrier, point, m in ((c.base_body, c.base, c.barrel_mass), (c.rod_body, c.rod_end, c.rod_mass)):
            if carrier is not None and m > 0:
                lump_att.append(attach(carrier, point))
                lump_mass.append(m)
                lump_inertia.append(0.0)
    for i in member_nodes:
        body = mechanism.bodies[i]
        assert isinstance(body, BeamMember)
        for extra in body.extra_masses:
            lump_att.append(attach(body.name, extra.point))
            lump_mass.append(extra.mass)
            lump_inertia.append(extra.inertia)
    force_att, force_vec, force_scale = [], [], []
    for f in mechanism.forces:
        if f.name in selected:
            force_att.append(attach(f.body, f.point))
            force_vec.append(f.vector)
            force_scale.append(f.scale)
    pin_a, pin_b, pin_names = [], [], []
    for pin in mechanism.pins:
        pin_a.append(attach(pin.body, pin.point))
        pin_b.append(-1 if pin.other is None else attach(pin.other, pin.point))
        pin_names.append(pin.name)
    slider_att, slider_normal = [], []
    for sl in mechanism.sliders:
        slider_att.append(attach(sl.body, sl.point))
        slider_normal.append((-sl.direction[1], sl.direction[0]))
    # a driven pin (a motor) holds the relative rotation of its two bodies
    motor_a, motor_b = [], []
    for pin in mechanism.pins:
        if pin.name in case.drivers:
            motor_a.append(attach(pin.body, pin.point))
            motor_b.append(-1 if pin.other is None else attach(pin.other, pin.point))
    cf, cfb, cfr, cr, crb, crr = [], [], [], [], [], []
    for c in mechanism.cylinders:
        base, rod = attach(c.base_body, c.base), attach(c.rod_body, c.rod_end)
        if c.name in flex_cyls:
            cf.append(c)
            cfb.append(base)
            cfr.append(rod)
        else:
            cr.append(c)
            crb.append(base)
            crr.append(rod)
    point_att: dict[str, int] = {}
    for point in mechanism.points:
        carriers = mechanism.carriers(point)
        point_att[point] = attach(carriers[0], point) if carriers else -1

    el = np.asarray(el_nodes, dtype=np.int64).reshape(-1, 2)
    nd = np.asarray(node_dof, dtype=np.int64)
    el_dofs = np.concatenate([nd[el[:, 0], None] + np.arange(3), nd[el[:, 1], None] + np.arange(3)], axis=1) if len(el) else np.zeros((0, 6), np.int64)

    def ints(x: list[int]) -> IntArray:
        return np.asarray(x, dtype=np.int64)

    structure = InstantaneousStructure(
        mechanism=mechanism,
        case=case,
        flexible_members=flex_members,
        flexible_cylinders=flex_cyls,
        rigid_cylinders=tuple(c.name for c in cr),
        n_dof=n_dof,
        n_bodies=len(mechanism.bodies),
        rigid_body=ints(rigid_body),
        rigid_dof=ints(rigid_dof),
        rigid_mass=np.asarray(rigid_mass, dtype=float),
        rigid_inertia=np.asarray(rigid_inertia, dtype=float),
        node_body=nb,
        node_local=nl,
        node_dof=nd,
        el_nodes=el,
        el_E=np.asarray(el_E, dtype=float),
        el_A=np.asarray(el_A, dtype=float),
        el_I=np.asarray(el_I, dtype=float),
        el_rho=np.asarray(el_rho, dtype=float),
        el_phi=np.asarray(el_phi, dtype=float),
        el_member=tuple(el_member),
        el_section=tuple(el_section),
        att=Attachments(
            host=np.asarray(hosts, dtype=np.int64).reshape(-1, 3),
            body=ints(att_body),
            offset=np.asarray(offsets, dtype=float).reshape(-1, 2),
            local=np.asarray(locals_, dtype=float).reshape(-1, 2),
        ),
        att_index=att_index,
        lump_att=ints(lump_att),
        lump_mass=np.asarray(lump_mass, dtype=float),
        lump_inertia=np.asarray(lump_inertia, dtype=float),
        force_att=ints(force_att),
        force_vec=np.asarray(force_vec, dtype=float).reshape(-1, 2),
        force_scale=tuple(force_scale),
        pin_a=ints(pin_a),
        pin_b=ints(pin_b),
        pin_names=tuple(pin_names),
        slider_att=ints(slider_att),
        slider_normal=np.asarray(slider_normal, dtype=float).reshape(-1, 2),
        motor_a=ints(motor_a),
        motor_b=ints(motor_b),
        cyl_flex=tuple(cf),
        cyl_flex_base=ints(cfb),
        cyl_flex_rod=ints(cfr),
        cyl_rigid=tuple(cr),
        cyl_rigid_base=ints(crb),
        cyl_rigid_rod=ints(crr),
        gravity=np.asarray(case.gravity, dtype=float),
        point_att=point_att,
    )
    structure._el_dofs = el_dofs
    # member matrices in the body frame (assembly-pose orientation), assembled once
    for i, own in member_node_list.items():
        own_arr = np.asarray(own, dtype=np.int64)
        lo, hi = int(nd[own_arr].min()), int(nd[own_arr].max()) + 3
        assert hi - lo == 3 * len(own_arr), "member nodes must be numbered contiguously"
        sel = nb[el[:, 0]] == i
        Ke, Me = element_matrices(nl[el[sel, 0]], nl[el[sel, 1]], structure.el_E[sel], structure.el_A[sel], structure.el_I[sel],
                                  structure.el_rho[sel], phi=structure.el_phi[sel])
        K0 = np.zeros((hi - lo, hi - lo))
        M0 = np.zeros_like(K0)
        d = el_dofs[sel] - lo
        r_ = np.repeat(d[:, :, None], 6, axis=2).ravel()
        c_ = np.repeat(d[:, None, :], 6, axis=1).ravel()
        np.add.at(K0, (r_, c_), Ke.ravel())
        np.add.at(M0, (r_, c_), Me.ravel())
        structure._member_blocks.append((i, lo, hi, 0.5 * (K0 + K0.T), 0.5 * (M0 + M0.T)))
        structure._member_nodes[i] = own_arr
    return structure


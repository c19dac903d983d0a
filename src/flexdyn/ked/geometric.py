"""Geometric stiffness of the instantaneous structure from the rigid kineto-static forces (issue 11).

The seed's KED structure is stiffened by nothing but its elasticity. A member that carries an
axial force ``N`` is, to the same linear order, stiffer in bending by the initial-stress
stiffness of ``N`` (tension) or softer (compression); a body that hangs from a pin is held by
its pendulum stiffness; a member turning at ``Omega`` is stretched by its centrifugal load. Left
out, they make KED over-predict the deflection of fast mechanisms by a quarter (issue 11: +27 %
on a four-bar with a slender coupler, +5.5 % on Simeon's slider-crank, at deflections of L/150).

All terms are the second variation of the work of the forces of the *rigid* kineto-static
solution (gravity, external forces, the d'Alembert loads of the rigid motion, and the joint and
cylinder reactions that balance them), taken at each instant, in global axes:

* **members**: consistent Hermite geometric stiffness ``N/(30 L)[36 3L ...]``
  (`flexdyn.fem.frame2d.geometric_stiffness`) of each element's axial force ``N``, from the
  quasi-static response ``K^-1 P`` of the structure (the member forces of the kineto-static
  solution; exact for statically determinate structures). It holds the pendulum stiffness of a
  hanging member and the centrifugal tension of a turning one;
* **cylinders**: a preloaded two-force member, ``F/L (I - e e^T)`` on the relative translation of
  its ends (``F`` tension positive, the rigid model's force);
* **forces at rigid offsets**: a force ``F`` applied at an offset ``r`` from its host (pin
  reactions, cylinder end forces, point masses' loads, external forces on rigid bodies)
  adds ``F . r`` on the host's rotation (``p = c + R(theta) r`` moves by ``-theta^2 r / 2`` at
  second order): the pendulum stiffness of a hanging rigid body;
* **centrifugal softening** (co-rotated coordinates only): ``-Omega_b^2 M_t`` on the DOFs of each
  body turning at ``Omega_b``, ``M_t`` its translational mass (a rigid body's own ``J`` is left
  out: its rotation about its centre of mass changes no centrifugal energy).

Slider reactions at offsets from their body's host are not included (their body's centre of
mass is usually the slider point).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import SolverError
from flexdyn.fem.frame2d import geometric_stiffness, transformation
from flexdyn.ked.corotation import triple_bodies
from flexdyn.ked.section_forces import element_section_forces
from flexdyn.ked.structure import Frame, InstantaneousStructure, StructureState
from flexdyn.ked.triples import rotate_triples
from flexdyn.rigid.simulate import RigidMotion

FloatArray = NDArray[np.float64]

__all__ = ["element_axial_forces", "geometric_stiffness_along", "centrifugal_softening_along", "quasi_static", "quasi_static_stacked"]


def quasi_static(states: list[StructureState]) -> FloatArray:
    """``T (T^T K T)^-1 T^T P`` of every state, batched: (n_s, n_dof) m, rad."""
    return quasi_static_stacked(np.stack([s.K for s in states]), np.stack([s.T for s in states]), np.stack([s.P for s in states]))


def quasi_static_stacked(K: FloatArray, T: FloatArray, P: FloatArray, free_dofs: NDArray[np.int64] | None = None) -> FloatArray:
    """`quasi_static` of stacked ``K`` (n_s, n, n), ``T`` (n_s, n, r), ``P`` (n_s, n): Cholesky of
    each ``T^T K T`` (the elastic stiffness on the admissible space is positive definite).
    ``free_dofs``: the DOFs whose unit vectors are T's first columns (`StructureState.free_dofs`):
    their part of ``T^T K T`` is gathered from ``K``, the rest is products with T's other
    columns on the held DOFs alone."""
    n = K.shape[1]
    free = np.zeros(0, dtype=np.int64) if free_dofs is None else np.asarray(free_dofs, dtype=np.int64)
    held = np.setdiff1d(np.arange(n), free)
    z = np.empty(P.shape)
    if not _quasi_static(np.ascontiguousarray(K, dtype=np.float64), np.ascontiguousarray(T, dtype=np.float64),
                         np.ascontiguousarray(P, dtype=np.float64), free, held, z):
        raise SolverError("the instantaneous structure's stiffness T^T K T is not positive definite: "
                          "a free (mechanism) mode")
    return z


@numba.njit(cache=True, nogil=True)
def _quasi_static(K: FloatArray, T: FloatArray, P: FloatArray, free: NDArray[np.int64], held: NDArray[np.int64],
                  z: FloatArray) -> bool:  # pragma: no cover (compiled)
    """``z[k] = T_k (T_k^T K_k T_k)^-1 T_k^T P_k`` with ``T_k = [E_free, E_held U_k]`` (``E`` the
    unit columns of those DOFs): ``T^T K T = [[K_ff, K_fh U], [U^T K_hf, U^T K_hh U]]`` (its lower
    triangle), its Cholesky ``L L^T`` in place, forward and back substitution. Loops only (no
    BLAS or LAPACK binding: a few seconds less of first compilation; the products are small).
    False where a matrix is not positive definite (``z`` then incomplete)."""
    ns, n, r = T.shape
    nf, nh = len(free), len(held)
    rh = r - nf
    A = np.empty((r, r))
    KU = np.empty((nh, rh))
    b = np.empty(r)
    for k in range(ns):
        Kk, Tk, Pk = K[k], T[k], P[k]
        for i in range(nf):  # K_ff, lower triangle
            for j in range(i + 1):
                A[i, j] = Kk[free[i], free[j]]
        for i in range(nh):  # K_hh U
            for c in range(rh):
                acc = 0.0
                for j in range(nh):
                    acc += Kk[held[i], held[j]] * Tk[held[j], nf + c]
                KU[i, c] = acc
        for c in range(rh):
            for j in range(nf):  # (K_fh U)^T = U^T K_hf
                acc = 0.0
                for i in range(nh):
                    acc += Tk[held[i], nf + c] * Kk[held[i], free[j]]
                A[nf + c, j] = acc
            for d in range(c + 1):  # U^T K_hh U
                acc = 0.0
                for i in range(nh):
                    acc += Tk[held[i], nf + c] * KU[i, d]
                A[nf + c, nf + d] = acc
        for j in range(r):  # Cholesky, lower, in place
            d = A[j, j]
            for l in range(j):
                d -= A[j, l] * A[j, l]
            if not d > 0.0:
                return False
            d = np.sqrt(d)
            A[j, j] = d
            for i in range(j + 1, r):
                acc = A[i, j]
                for l in range(j):
                    acc -= A[i, l] * A[j, l]
                A[i, j] = acc / d
        for i in range(nf):
            b[i] = Pk[free[i]]
        for c in range(rh):
            acc = 0.0
            for i in range(nh):
                acc += Tk[held[i], nf + c] * Pk[held[i]]
            b[nf + c] = acc
        for i in range(r):  # L y = b, in place
            acc = b[i]
            for j in range(i):
                acc -= A[i, j] * b[j]
            b[i] = acc / A[i, i]
        for i in range(r - 1, -1, -1):  # L^T x = y, in place
            acc = b[i]
            for j in range(i + 1, r):
                acc -= A[j, i] * b[j]
            b[i] = acc / A[i, i]
        for i in range(nf):
            z[k, free[i]] = b[i]
        for i in range(nh):
            acc = 0.0
            for c in range(rh):
                acc += Tk[held[i], nf + c] * b[nf + c]
            z[k, held[i]] = acc
    return True


def element_axial_forces(structure: InstantaneousStructure, q: FloatArray, z: FloatArray) -> FloatArray:
    """Axial force of every member element, tension positive, (n_s, n_el) N (mean of both ends)."""
    f = element_section_forces(structure, q, z)
    return np.asarray(0.5 * (f[:, :, 0] + f[:, :, 3]))


def _add(K: FloatArray, dofs: NDArray[np.int64], blocks: FloatArray) -> None:
    """``K[s][dofs_k, dofs_k] += blocks[s, k]`` for DOF lists (k, m) (entries < 0 skipped); blocks (n_s, k, m, m)."""
    n = K.shape[1]
    ii = np.repeat(dofs[:, :, None], dofs.shape[1], axis=2)
    jj = np.repeat(dofs[:, None, :], dofs.shape[1], axis=1)
    ok = (ii >= 0) & (jj >= 0)
    flat = (ii * n + jj)[ok]
    Kf = K.reshape(len(K), n * n)
    uniq, inv = np.unique(flat, return_inverse=True)
    summed = np.zeros((len(K), len(uniq)))
    np.add.at(summed.T, inv, blocks[:, ok].T)
    Kf[:, uniq] += summed


def _offset_terms(structure: InstantaneousStructure, K: FloatArray, G: FloatArray, att: NDArray[np.int64], F: FloatArray) -> None:
    """``K[s][theta_host, theta_host] += F . r`` for forces F (n_s, k, 2) at attachments ``att``
    (k,), ``r`` the global host -> point offset read off the maps ``G`` (n_s, n_att, 3, 3)."""
    host_theta = structure.att.host[att, 2]
    ok = host_theta >= 0
    if not np.any(ok):
        return
    r = np.stack([G[:, att[ok], 1, 2], -G[:, att[ok], 0, 2]], axis=2)  # G[0, 2] = -r_y, G[1, 2] = r_x
    values = np.sum(F[:, ok] * r, axis=2)  # (n_s, k)
    n = K.shape[1]
    flat = host_theta[ok] * n + host_theta[ok]
    Kf = K.reshape(len(K), n * n)
    for j, f in enumerate(flat):  # attachments may share a host: add one by one
        Kf[:, f] += values[:, j]


def _unit_element_blocks(structure: InstantaneousStructure) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
    """The members' geometric stiffness per unit axial force in body axes, made once: a member
    turns rigidly, so each element's direction in its member's axes and its length are constant,
    and ``K_G(N) = N K_G(1)``. Returned on the upper triangle (``i <= j``) of the flat (n, n)
    positions the elements touch: those positions, their mirrors ``j * n + i`` and the
    weights (n_el, n_positions), so that ``K_flat[:, positions] += N @ weights``."""
    s = structure
    if "geometric_unit" not in s._constant:
        n = s.n_dof
        d = s.node_local[s.el_nodes[:, 1]] - s.node_local[s.el_nodes[:, 0]]
        L = np.linalg.norm(d, axis=1)
        Tr = transformation(d[:, 0] / L, d[:, 1] / L)
        U = np.transpose(Tr, (0, 2, 1)) @ geometric_stiffness(np.ones(len(L)), L) @ Tr
        U = 0.5 * (U + np.transpose(U, (0, 2, 1)))
        ii = np.repeat(s._el_dofs[:, :, None], 6, axis=2)
        jj = np.repeat(s._el_dofs[:, None, :], 6, axis=1)
        up = ii <= jj
        element = np.broadcast_to(np.arange(len(L))[:, None, None], ii.shape)[up]
        positions, where = np.unique((ii * n + jj)[up], return_inverse=True)
        weights = np.zeros((len(L), len(positions)))
        np.add.at(weights, (element, where), U[up])
        s._constant["geometric_unit"] = (positions, (positions % n) * n + positions // n, weights)
    value: tuple[NDArray[np.int64], NDArray[np.int64], FloatArray] = s._constant["geometric_unit"]
    return value


def geometric_stiffness_along(
    structure: InstantaneousStructure,
    rigid: RigidMotion,
    rows: NDArray[np.int64],
    z_static: FloatArray,
    force_scales: FloatArray | None = None,
    frame: Frame = "global",
) -> FloatArray:
    """Geometric stiffness (n_s, n_dof, n_dof) in ``frame`` at the rigid grid samples ``rows``.

    ``z_static`` (n_s, n_dof): the quasi-static response ``K^-1 P`` at those samples (global
    axes), for the members' axial forces; ``force_scales`` (n_s, n_forces) the external forces'
    signals there. Co-rotated (each triple's ``(u, v)`` in its body's axes): the members' blocks
    are ``N`` times constant ones (`_unit_element_blocks`), the cylinders' rows turned, the
    offsets' terms (on rotations alone) as they are; symmetric as assembled.
    """
    s = structure
    q, qd, qdd = rigid.q[rows], rigid.qd[rows], rigid.qdd[rows]
    ns, n = len(rows), s.n_dof
    body_axes = frame == "co-rotated"
    K = np.zeros((ns, n, n))
    # members: consistent geometric stiffness of each element's axial force
    if len(s.el_nodes):
        N = element_axial_forces(s, q, z_static)
        if body_axes:
            positions, mirrors, weights = _unit_element_blocks(s)
            values = N @ weights
            Kf = K.reshape(ns, n * n)
            Kf[:, positions] += values
            off = positions != mirrors
            Kf[:, mirrors[off]] += values[:, off]
        else:
            xy = s.positions_along(q, s.node_body, s.node_local)
            d = xy[:, s.el_nodes[:, 1]] - xy[:, s.el_nodes[:, 0]]
            L = np.linalg.norm(d, axis=2)
            kg = geometric_stiffness(N.ravel(), L.ravel())
            Tr = transformation((d[..., 0] / L).ravel(), (d[..., 1] / L).ravel())
            blocks = (np.transpose(Tr, (0, 2, 1)) @ kg @ Tr).reshape(ns, len(s.el_nodes), 6, 6)
            _add(K, s._el_dofs, blocks)
    pos, G = s.attachment_geometry(q)
    angles = s.triple_angles(q) if body_axes else None
    # cylinders: string stiffness F/L (I - e e^T) on the relative translation, and the end forces
    # at their offsets (F tension positive: F e pulls the base towards the rod end)
    for cyl, base, rod in [
        *zip(s.cyl_flex, s.cyl_flex_base, s.cyl_flex_rod),
        *zip(s.cyl_rigid, s.cyl_rigid_base, s.cyl_rigid_rod),
    ]:
        F = rigid.cylinder_force(cyl.name)[rows]
        axis = pos[:, rod] - pos[:, base]
        length = np.linalg.norm(axis, axis=1)
        e = axis / length[:, None]
        normal = np.stack([-e[:, 1], e[:, 0]], axis=1)
        b = np.concatenate(
            [-np.einsum("si,sij->sj", normal, G[:, base, :2, :]), np.einsum("si,sij->sj", normal, G[:, rod, :2, :])], axis=1
        )
        hosts = np.concatenate([s.att.host[base], s.att.host[rod]])
        if angles is not None:  # each end's host triple in its body's axes (a ground end's row is zero)
            b = rotate_triples(b, angles[:, hosts[::3] // 3], inverse=True)
        _add(K, hosts[None, :], ((F / length)[:, None, None] * np.einsum("si,sj->sij", b, b))[:, None])
        ends = np.array([base, rod])
        _offset_terms(s, K, G, ends, np.stack([F[:, None] * e, -F[:, None] * e], axis=1))
    # pin reactions at their offsets: the force on the first body, its opposite on the second
    for i, name in enumerate(s.pin_names):
        F = rigid.pin_force(name)[rows]
        _offset_terms(s, K, G, np.array([s.pin_a[i]]), F[:, None, :])
        if s.pin_b[i] >= 0:
            _offset_terms(s, K, G, np.array([s.pin_b[i]]), -F[:, None, :])
    # point masses: their load m (g - a_P) at the offset
    if len(s.lump_att):
        body = s.att.body[s.lump_att]
        on = body >= 0
        bb = np.maximum(body, 0)
        loc = s.att.local[s.lump_att]
        th, w, al = q[:, 3 * bb + 2], qd[:, 3 * bb + 2], qdd[:, 3 * bb + 2]
        rx = np.cos(th) * loc[:, 0] - np.sin(th) * loc[:, 1]
        ry = np.sin(th) * loc[:, 0] + np.cos(th) * loc[:, 1]
        a_P = np.stack([qdd[:, 3 * bb] - al * ry - w**2 * rx, qdd[:, 3 * bb + 1] + al * rx - w**2 * ry], axis=2)
        f = s.lump_mass[None, :, None] * (s.gravity[None, None, :] - a_P) * on[None, :, None]
        _offset_terms(s, K, G, s.lump_att, f)
    if len(s.force_att):
        scale = np.ones((ns, len(s.force_att))) if force_scales is None else np.asarray(force_scales).reshape(ns, -1)
        _offset_terms(s, K, G, s.force_att, s.force_vec[None] * scale[:, :, None])
    return K if body_axes else np.asarray(0.5 * (K + np.transpose(K, (0, 2, 1))))


def centrifugal_softening_along(structure: InstantaneousStructure, states: list[StructureState] | FloatArray,
                                qd: FloatArray) -> FloatArray:
    """``-Omega_b^2 M_t`` (n_s, n_dof, n_dof) of each body's translational mass (co-rotated
    coordinates; the mass matrices of ``states``, or those stacked (n_s, n_dof, n_dof), or the
    one (n_dof, n_dof) of every instant; angular velocities from ``qd`` (n_s, 3 n_bodies))."""
    s = structure
    owner = triple_bodies(s)
    omega = qd[:, 3 * owner + 2]  # (n_s, n_triples)
    w = np.ascontiguousarray(np.repeat(omega, 3, axis=1), dtype=np.float64)  # per DOF
    M = np.stack([st.M for st in states]) if isinstance(states, list) else np.ascontiguousarray(states, dtype=np.float64)
    if M.ndim == 2:  # the one mass matrix of every instant (co-rotated, `InstantaneousStructure.body_mass`)
        M = M[None]
    out = np.empty((len(w), s.n_dof, s.n_dof))
    # the mass is block-diagonal per body, so D M D = Omega_b^2 M_b
    _softening(M, w, np.ascontiguousarray(s.rigid_dof + 2, dtype=np.int64), np.ascontiguousarray(s.rigid_inertia, dtype=np.float64), out)
    return out


@numba.njit(cache=True, nogil=True)
def _softening(M: FloatArray, w: FloatArray, rot: NDArray[np.int64], inertia: FloatArray, out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out[k] = -(D_k M_t D_k)``, ``M_t = M[k]`` (or ``M[0]`` for every ``k``) less the rigid bodies' ``J`` on their rotation
    DOFs ``rot``, ``D_k = diag(w[k])``: the products of the broadcast numpy form
    ``-((w_i M_ij) w_j)``, in one pass without the copy of M."""
    n_s, n = out.shape[0], out.shape[1]
    for k in range(n_s):
        Mk = M[k] if M.shape[0] > 1 else M[0]  # one M for every instant
        for i in range(n):
            wi = w[k, i]
            for j in range(n):
                out[k, i, j] = -(wi * Mk[i, j] * w[k, j])
        for b in range(len(rot)):
            d = rot[b]
            out[k, d, d] = -(w[k, d] * (Mk[d, d] - inertia[b]) * w[k, d])

"""Compiled (numba) kernels of the planar engine's residual: beam forces, their tangent
assembled straight into the free-DOF matrix, and every constraint kind (pins, relative
rotations, distances, sliders) with its analytic Hessian.

Why compiled: on the benchmark mechanisms a Newton iteration did ~60 small numpy calls
(1-3 us each) for 16 elements and 2-3 joints; these loops do the same work in a few
microseconds (docs/decisions.md, "numba for the planar residual"). The formulas are those of
`flexdyn.nonlinear.beam2d.internal_forces` (element forces and tangent; the tests check the
kernels against it); the constraints exist only here (the tests check their Jacobian and
Hessian against finite differences of their values).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_jit = numba.njit(cache=True, nogil=True)


@_jit
def beam_forces(q: FloatArray, nodes: IntArray, L0: FloatArray, EA: FloatArray, GA: FloatArray, EI: FloatArray,
                F: FloatArray, v: FloatArray, beta: float) -> None:  # pragma: no cover - compiled
    """Add the elastic forces of every element to ``F`` (n_tan,); with ``beta > 0`` also the
    stiffness-proportional damping forces of the strain rates (velocities ``v``), as
    `beam2d.internal_forces` with ``rate`` and ``beta``."""
    for e in range(nodes.shape[0]):
        ia = 3 * nodes[e, 0]
        ib = 3 * nodes[e, 1]
        invL = 1.0 / L0[e]
        th = 0.5 * (q[ia + 2] + q[ib + 2])
        cL = math.cos(th) * invL
        sL = math.sin(th) * invL
        dx = q[ib] - q[ia]
        dy = q[ib + 1] - q[ia + 1]
        eps = cL * dx + sL * dy - 1.0
        gam = cL * dy - sL * dx
        sN = EA[e] * L0[e] * eps
        sV = GA[e] * L0[e] * gam
        sM = EI[e] * (q[ib + 2] - q[ia + 2])
        if beta > 0.0:  # strain rates B v
            dvx = v[ib] - v[ia]
            dvy = v[ib + 1] - v[ia + 1]
            om = v[ia + 2] + v[ib + 2]
            sN += beta * EA[e] * L0[e] * (cL * dvx + sL * dvy + 0.5 * gam * om)
            sV += beta * GA[e] * L0[e] * (cL * dvy - sL * dvx - 0.5 * (1.0 + eps) * om)
            sM += beta * EI[e] * (v[ib + 2] - v[ia + 2])
        f0 = sV * sL - sN * cL
        f1 = -sN * sL - sV * cL
        mid = 0.5 * (gam * sN - (1.0 + eps) * sV)
        F[ia] += f0
        F[ia + 1] += f1
        F[ia + 2] += mid - sM * invL
        F[ib] -= f0
        F[ib + 1] -= f1
        F[ib + 2] += mid + sM * invL


@_jit
def beam_tangent(q: FloatArray, nodes: IntArray, L0: FloatArray, EA: FloatArray, GA: FloatArray, EI: FloatArray,
                 fmap: IntArray, K: FloatArray, values: FloatArray, dense: bool, damping: FloatArray,
                 beta: float) -> None:  # pragma: no cover - compiled
    """Every element's tangent stiffness: with ``dense``, added to ``K`` ((n_free + 1)^2, the last
    row and column collect the eliminated DOFs; ``fmap`` maps a DOF to its free index, n_free if
    eliminated); else written to ``values`` (n_el, 6, 6) for a sparse assembly, and with
    ``beta > 0`` the damping tangent ``beta K_material`` to ``damping`` (n_el, 6, 6)."""
    B = np.zeros((3, 6))
    Ke = np.zeros((6, 6))
    idx = np.zeros(6, dtype=np.int64)
    for e in range(nodes.shape[0]):
        ia = 3 * nodes[e, 0]
        ib = 3 * nodes[e, 1]
        L = L0[e]
        invL = 1.0 / L
        th = 0.5 * (q[ia + 2] + q[ib + 2])
        c = math.cos(th)
        s = math.sin(th)
        cL = c * invL
        sL = s * invL
        dx = q[ib] - q[ia]
        dy = q[ib + 1] - q[ia + 1]
        eps = cL * dx + sL * dy - 1.0
        gam = cL * dy - sL * dx
        B[0, 0] = -cL
        B[0, 1] = -sL
        B[0, 2] = 0.5 * gam
        B[0, 3] = cL
        B[0, 4] = sL
        B[0, 5] = 0.5 * gam
        B[1, 0] = sL
        B[1, 1] = -cL
        B[1, 2] = -0.5 * (1.0 + eps)
        B[1, 3] = -sL
        B[1, 4] = cL
        B[1, 5] = -0.5 * (1.0 + eps)
        B[2, 0] = 0.0
        B[2, 1] = 0.0
        B[2, 2] = -invL
        B[2, 3] = 0.0
        B[2, 4] = 0.0
        B[2, 5] = invL
        D0 = EA[e] * L
        D1 = GA[e] * L
        D2 = EI[e] * L
        NL = D0 * eps
        VL = D1 * gam
        ux = -(NL * s + VL * c) * invL
        uy = (NL * c - VL * s) * invL
        geo = NL * (1.0 + eps) + VL * gam
        for i in range(6):
            for j in range(6):
                Ke[i, j] = D0 * B[0, i] * B[0, j] + D1 * B[1, i] * B[1, j] + D2 * B[2, i] * B[2, j]
        if beta > 0.0 and not dense:
            for i in range(6):
                for j in range(6):
                    damping[e, i, j] = beta * Ke[i, j]
        # geometric part: w m^T + m w^T - geo m m^T with m = [0, 0, 1/2, 0, 0, 1/2], w = [-u, 0, u, 0]
        for i, wi in ((0, -ux), (1, -uy), (3, ux), (4, uy)):
            Ke[i, 2] += 0.5 * wi
            Ke[i, 5] += 0.5 * wi
            Ke[2, i] += 0.5 * wi
            Ke[5, i] += 0.5 * wi
        for i in (2, 5):
            for j in (2, 5):
                Ke[i, j] -= 0.25 * geo
        if not dense:
            values[e] = Ke
            continue
        for k in range(3):
            idx[k] = fmap[ia + k]
            idx[k + 3] = fmap[ib + k]
        for i in range(6):
            for j in range(6):
                K[idx[i], idx[j]] += Ke[i, j]


# constraint kinds of `constraints` (``System2D`` builds the table)
PIN, ROTATION, DISTANCE, PROJECTION = 0, 1, 2, 3


@_jit
def _add_h(hr: IntArray, hc: IntArray, hv: FloatArray, n: int, i: int, j: int, v: float) -> int:  # pragma: no cover
    hr[n] = i
    hc[n] = j
    hv[n] = v
    return n + 1


@_jit
def constraints(q: FloatArray, lam: FloatArray, kind: IntArray, nodes: IntArray, offs: FloatArray, vecs: FloatArray,
                refs: FloatArray, rows: IntArray, target: FloatArray, g: FloatArray, G: FloatArray, hr: IntArray,
                hc: IntArray, hv: FloatArray, hessian: bool) -> int:  # pragma: no cover - compiled
    """Every Lagrange constraint: values into ``g`` (n_con,), Jacobian rows added to ``G``
    (n_con, n_tan) and, with ``hessian``, ``d(G^T lam)/dq`` as (row, column, value) triplets in
    ``hr, hc, hv`` (full DOF indices; duplicates add); returns the number of triplets.

    Points are p = x + R(theta) d of a node (``nodes[k] = (b, a)``, ``a < 0``: ground) with
    ``offs[k] = (d_b, d_a)``. Kinds, each row minus ``refs[k] + target[k]``:
    PIN (2 rows) p_b - p_a (a ground point ``vecs[k]``); ROTATION theta_b - theta_a;
    DISTANCE |p_b - p_a| (ground point ``vecs[k]``); PROJECTION w . (p_b - p_a) with the unit
    vector w = R(theta_a) ``vecs[k]`` fixed in a (a slider's normal or axis; on ground w = vecs[k]
    and p_a = d_a)."""
    nh = 0
    for k in range(kind.shape[0]):
        row = rows[k]
        nb = nodes[k, 0]
        na = nodes[k, 1]
        ib = 3 * nb
        cb = math.cos(q[ib + 2])
        sb = math.sin(q[ib + 2])
        rbx = cb * offs[k, 0] - sb * offs[k, 1]
        rby = sb * offs[k, 0] + cb * offs[k, 1]
        pbx = q[ib] + rbx
        pby = q[ib + 1] + rby
        ia = 3 * na
        rax = 0.0
        ray = 0.0
        if na >= 0:
            ca = math.cos(q[ia + 2])
            sa = math.sin(q[ia + 2])
            rax = ca * offs[k, 2] - sa * offs[k, 3]
            ray = sa * offs[k, 2] + ca * offs[k, 3]
            pax = q[ia] + rax
            pay = q[ia + 1] + ray
        elif kind[k] == PROJECTION:
            ca = 1.0
            sa = 0.0
            pax = offs[k, 2]
            pay = offs[k, 3]
        else:
            ca = 1.0
            sa = 0.0
            pax = vecs[k, 0]
            pay = vecs[k, 1]
        c = refs[k] + target[k]
        if kind[k] == PIN:
            g[row] = pbx - pax
            g[row + 1] = pby - pay
            G[row, ib] += 1.0
            G[row + 1, ib + 1] += 1.0
            G[row, ib + 2] += -rby
            G[row + 1, ib + 2] += rbx
            if hessian:  # d2(R d)/dtheta2 = -R d
                nh = _add_h(hr, hc, hv, nh, ib + 2, ib + 2, -(lam[row] * rbx + lam[row + 1] * rby))
            if na >= 0:
                G[row, ia] -= 1.0
                G[row + 1, ia + 1] -= 1.0
                G[row, ia + 2] -= -ray
                G[row + 1, ia + 2] -= rax
                if hessian:
                    nh = _add_h(hr, hc, hv, nh, ia + 2, ia + 2, lam[row] * rax + lam[row + 1] * ray)
        elif kind[k] == ROTATION:
            g[row] = q[ib + 2] - (q[ia + 2] if na >= 0 else 0.0) - c
            G[row, ib + 2] += 1.0
            if na >= 0:
                G[row, ia + 2] -= 1.0
        elif kind[k] == DISTANCE:
            dx = pbx - pax
            dy = pby - pay
            length = math.sqrt(dx * dx + dy * dy)
            ux = dx / length
            uy = dy / length
            g[row] = length - c
            # J: d(p_b - p_a)/dq on the (up to 6) DOFs of the two nodes
            dofs = np.empty(6, dtype=np.int64)
            jx = np.zeros(6)
            jy = np.zeros(6)
            nd = 3 if na < 0 else 6
            for side in range(nd // 3):
                i0 = ib if side == 0 else ia
                sg = 1.0 if side == 0 else -1.0
                rx = rbx if side == 0 else rax
                ry = rby if side == 0 else ray
                dofs[3 * side] = i0
                dofs[3 * side + 1] = i0 + 1
                dofs[3 * side + 2] = i0 + 2
                jx[3 * side] = sg
                jy[3 * side + 1] = sg
                jx[3 * side + 2] = -sg * ry
                jy[3 * side + 2] = sg * rx
            for i in range(nd):
                G[row, dofs[i]] += ux * jx[i] + uy * jy[i]
            if hessian:  # lam (J^T (I - u u^T) J / l + the turning offsets' -u . R d)
                w = lam[row] / length
                for i in range(nd):
                    ui = ux * jx[i] + uy * jy[i]
                    for j in range(nd):
                        uj = ux * jx[j] + uy * jy[j]
                        v = w * (jx[i] * jx[j] + jy[i] * jy[j] - ui * uj)
                        if v != 0.0:
                            nh = _add_h(hr, hc, hv, nh, dofs[i], dofs[j], v)
                nh = _add_h(hr, hc, hv, nh, ib + 2, ib + 2, -lam[row] * (ux * rbx + uy * rby))
                if na >= 0:
                    nh = _add_h(hr, hc, hv, nh, ia + 2, ia + 2, lam[row] * (ux * rax + uy * ray))
        else:  # PROJECTION
            wx = ca * vecs[k, 0] - sa * vecs[k, 1]
            wy = sa * vecs[k, 0] + ca * vecs[k, 1]
            dx = pbx - pax
            dy = pby - pay
            g[row] = wx * dx + wy * dy - c
            G[row, ib] += wx
            G[row, ib + 1] += wy
            G[row, ib + 2] += wx * -rby + wy * rbx
            if na >= 0:
                # w' = perp(w) = (-wy, wx); d(R d_a)/dtheta_a = perp(r_a)
                G[row, ia] -= wx
                G[row, ia + 1] -= wy
                G[row, ia + 2] += -wy * dx + wx * dy - (wx * -ray + wy * rax)
            if hessian:
                lr = lam[row]
                nh = _add_h(hr, hc, hv, nh, ib + 2, ib + 2, -lr * (wx * rbx + wy * rby))
                if na >= 0:
                    # theta_b theta_a: w' . perp(r_b); x_b theta_a: w'; x_a theta_a: -w'
                    v = lr * (-wy * -rby + wx * rbx)
                    nh = _add_h(hr, hc, hv, nh, ib + 2, ia + 2, v)
                    nh = _add_h(hr, hc, hv, nh, ia + 2, ib + 2, v)
                    for i, wc in ((ib, -wy), (ib + 1, wx), (ia, wy), (ia + 1, -wx)):
                        nh = _add_h(hr, hc, hv, nh, i, ia + 2, lr * wc)
                        nh = _add_h(hr, hc, hv, nh, ia + 2, i, lr * wc)
                    # theta_a theta_a: -w . (p_b - p_a) - 2 w' . perp(r_a) + w . r_a
                    v = -(wx * dx + wy * dy) - 2.0 * (-wy * -ray + wx * rax) + (wx * rax + wy * ray)
                    nh = _add_h(hr, hc, hv, nh, ia + 2, ia + 2, lr * v)
    return nh


def hessian_capacity(kind: IntArray) -> int:
    """Most triplets `constraints` can write for a table of these kinds."""
    per = {PIN: 2, ROTATION: 0, DISTANCE: 38, PROJECTION: 11}
    return int(sum(per[int(k)] for k in kind))


@_jit
def scatter_triplets(K: FloatArray, fmap: IntArray, hr: IntArray, hc: IntArray, hv: FloatArray, n: int
                     ) -> None:  # pragma: no cover - compiled
    """Add the first ``n`` triplets to ``K`` ((n_free + 1)^2) at the free indices ``fmap``."""
    for k in range(n):
        K[fmap[hr[k]], fmap[hc[k]]] += hv[k]

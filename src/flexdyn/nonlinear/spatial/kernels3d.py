"""Compiled (numba) kernels of the spatial beam element: elastic nodal forces and their analytic
tangent, assembled straight into the system vector and the dense system matrix.

The formulas are those of `flexdyn.nonlinear.spatial.beam3d` (see its docstring for the strains
and forces); the tests check the forces against its NumPy path and the tangent against its
finite-difference tangent. Why compiled: on the percussion arm (16 elements) the NumPy forces
made ~40 small array calls per evaluation (116 us) and the finite-difference tangent 513 us;
docs/decisions.md, "numba for the 3D beam element", has the measurements.

Tangent (right trivialisation: ``R_i -> R_i exp(dtheta_i)``, ``x_i -> x_i + dx_i``). With
``Q = R1^T R2 = exp(psi)``, ``E = exp(psi/2)``, ``Rm = R1 E``, ``y = Rm^T (x2 - x1)`` the first
variations, each a 3 x 12 matrix acting on ``[dx1, dtheta1, dx2, dtheta2]``, are

    D psi = [0, -Jl^-1(psi), 0, Jr^-1(psi)]          (Q -> exp(-dth1) Q exp(dth2))
    D w   = [0, E^T, 0, 0] + Jr(psi/2) D psi / 2     (Rm -> Rm exp(w))
    D y   = hat(y) D w + Rm^T [-I, 0, I, 0]
    D n   = diag(C_G) D y / L0,   D m = diag(C_K) D psi / L0

and the forces ``f_x2 = -f_x1 = Rm n``, ``g_m = n x y``, ``g_psi = Jl(psi/2) g_m / 2 + m``,
``f_th1 = E g_m - Jr^-1(psi) g_psi``, ``f_th2 = Jl^-1(psi) g_psi`` vary as

    D f_x2   = Rm (D n - hat(n) D w)
    D g_m    = hat(n) D y - hat(y) D n
    D g_psi  = Jl(psi/2) D g_m / 2 + dJl(psi/2; g_m) D psi / 4 + D m
    D f_th1  = E (D g_m - hat(g_m) Jr(psi/2) D psi / 2) - Jr^-1 D g_psi - dJr^-1(psi; g_psi) D psi
    D f_th2  = Jl^-1 D g_psi + dJl^-1(psi; g_psi) D psi

where ``dJ(phi; g)`` is the 3 x 3 derivative of ``J(phi) g`` with respect to ``phi``
(`_d_jl`, `_d_jinv`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["beam_forces", "beam_tangent", "beam_forces_and_tangent", "beam_forces_and_blocks", "compose"]

_jit = numba.njit(cache=True, nogil=True)

# below these angles (rad) the coefficients k, d and the derivative coefficients use their
# series: the closed forms lose eps/h^2 (k, b', k'), eps/t^2 (d) and 720 eps/t^4 (d') to
# cancellation; the series' first omitted terms are below 1e-12 relative there
_SERIES_HALF = 0.05
_SERIES_FULL = 0.1


@_jit
def _hat(a: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    S = np.zeros((3, 3))
    S[0, 1] = -a[2]
    S[0, 2] = a[1]
    S[1, 0] = a[2]
    S[1, 2] = -a[0]
    S[2, 0] = -a[1]
    S[2, 1] = a[0]
    return S


@_jit
def _cross(a: FloatArray, b: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    c = np.empty(3)
    c[0] = a[1] * b[2] - a[2] * b[1]
    c[1] = a[2] * b[0] - a[0] * b[2]
    c[2] = a[0] * b[1] - a[1] * b[0]
    return c


@_jit
def _mm(A: FloatArray, B: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``A @ B`` by loops (numba's matmul calls BLAS: ~1 us a call on these 3 x 3 blocks)."""
    C = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                C[i, j] += a * B[k, j]
    return C


@_jit
def _cross_into(a: FloatArray, b: FloatArray, c: FloatArray) -> None:  # pragma: no cover - compiled
    c0 = a[1] * b[2] - a[2] * b[1]
    c1 = a[2] * b[0] - a[0] * b[2]
    c2 = a[0] * b[1] - a[1] * b[0]
    c[0], c[1], c[2] = c0, c1, c2


@_jit
def _log(Q: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """`flexdyn.nonlinear.spatial.rotations.log_so3` of one matrix (same branches)."""
    v = np.empty(3)
    v[0] = 0.5 * (Q[2, 1] - Q[1, 2])
    v[1] = 0.5 * (Q[0, 2] - Q[2, 0])
    v[2] = 0.5 * (Q[1, 0] - Q[0, 1])
    s = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    c = 0.5 * (Q[0, 0] + Q[1, 1] + Q[2, 2] - 1.0)
    if c >= -0.99:
        theta = math.atan2(s, c)
        f = theta / s if s > 0.0 else 1.0
        return v * f
    # near pi: the axis from the unit quaternion (Shepperd), as `quat_from_matrix`
    tr = Q[0, 0] + Q[1, 1] + Q[2, 2]
    q = np.empty(4)
    if tr >= Q[0, 0] and tr >= Q[1, 1] and tr >= Q[2, 2]:
        r = 2.0 * math.sqrt(max(1.0 + tr, 1e-300))
        q[0], q[1], q[2], q[3] = 0.25 * r, (Q[2, 1] - Q[1, 2]) / r, (Q[0, 2] - Q[2, 0]) / r, (Q[1, 0] - Q[0, 1]) / r
    elif Q[0, 0] >= Q[1, 1] and Q[0, 0] >= Q[2, 2]:
        r = 2.0 * math.sqrt(max(1.0 + Q[0, 0] - Q[1, 1] - Q[2, 2], 1e-300))
        q[0], q[1], q[2], q[3] = (Q[2, 1] - Q[1, 2]) / r, 0.25 * r, (Q[0, 1] + Q[1, 0]) / r, (Q[0, 2] + Q[2, 0]) / r
    elif Q[1, 1] >= Q[2, 2]:
        r = 2.0 * math.sqrt(max(1.0 - Q[0, 0] + Q[1, 1] - Q[2, 2], 1e-300))
        q[0], q[1], q[2], q[3] = (Q[0, 2] - Q[2, 0]) / r, (Q[0, 1] + Q[1, 0]) / r, 0.25 * r, (Q[1, 2] + Q[2, 1]) / r
    else:
        r = 2.0 * math.sqrt(max(1.0 - Q[0, 0] - Q[1, 1] + Q[2, 2], 1e-300))
        q[0], q[1], q[2], q[3] = (Q[1, 0] - Q[0, 1]) / r, (Q[0, 2] + Q[2, 0]) / r, (Q[1, 2] + Q[2, 1]) / r, 0.25 * r
    if q[0] < 0.0:
        q = -q
    u = q[1:] / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w = q[0] / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    su = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    return u * (2.0 * math.atan2(su, w) / su)


@_jit
def _relative_rotation(R1: FloatArray, R2: FloatArray, Q: FloatArray
                       ) -> tuple[FloatArray, float, float, float, float, float, float, float]:  # pragma: no cover
    """``psi = log(Q)``, ``Q = R1^T R2`` (into ``Q``), and the half-angle terms of the element:
    ``t = |psi|`` (floored at 1e-30), ``h = t/2``, ``sin h``, ``cos h``, ``sin(h/2)``,
    ``a = sin h / h``, ``b = 2 sin^2(h/2) / h^2``."""
    for i in range(3):
        for j in range(3):
            Q[i, j] = R1[0, i] * R2[0, j] + R1[1, i] * R2[1, j] + R1[2, i] * R2[2, j]
    psi = _log(Q)
    t = max(math.sqrt(psi[0] * psi[0] + psi[1] * psi[1] + psi[2] * psi[2]), 1e-30)
    h = 0.5 * t
    sh, ch, sq = math.sin(h), math.cos(h), math.sin(0.5 * h)
    return psi, t, h, sh, ch, sq, sh / h, 2.0 * sq * sq / (h * h)


@_jit
def _mid_frame(x1: FloatArray, x2: FloatArray, R1: FloatArray, half: FloatArray, a: float, b: float, ch: float,
               E: FloatArray, Rm: FloatArray, y: FloatArray) -> None:  # pragma: no cover - compiled
    """``E = exp(psi/2) = cos h I + a hat(psi/2) + b (psi/2)(psi/2)^T`` (``half = psi/2``),
    the mid-element frame ``Rm = R1 E`` and ``y = Rm^T (x2 - x1)``, into ``E``, ``Rm``, ``y``."""
    for i in range(3):
        for j in range(3):
            E[i, j] = b * half[i] * half[j]
        E[i, i] += ch
    E[0, 1] -= a * half[2]
    E[1, 0] += a * half[2]
    E[0, 2] += a * half[1]
    E[2, 0] -= a * half[1]
    E[1, 2] -= a * half[0]
    E[2, 1] += a * half[0]
    for i in range(3):
        for j in range(3):
            Rm[i, j] = R1[i, 0] * E[0, j] + R1[i, 1] * E[1, j] + R1[i, 2] * E[2, j]
    for i in range(3):
        y[i] = Rm[0, i] * (x2[0] - x1[0]) + Rm[1, i] * (x2[1] - x1[1]) + Rm[2, i] * (x2[2] - x1[2])


@_jit
def _element(x1: FloatArray, x2: FloatArray, R1: FloatArray, R2: FloatArray, L0: float, CG: FloatArray,
             CK: FloatArray, f: FloatArray, K: FloatArray, tangent: bool, Q: FloatArray, E: FloatArray,
             Rm: FloatArray, w: FloatArray) -> None:  # pragma: no cover - compiled
    """Forces ``f`` (12,) and, with ``tangent``, the tangent ``K`` (12, 12) of one element.
    ``Q``, ``E``, ``Rm`` (3, 3) and ``w`` (10, 3) are scratch space (no allocation on the force path)."""
    psi, t, h, sh, ch, sq, a, b = _relative_rotation(R1, R2, Q)
    # k and d by their series at small angles: the closed forms cancel (absolute error eps/h^2),
    # harmless in the forces (they multiply terms ~h^2) but not in the tangent (terms ~h)
    if h < _SERIES_HALF:
        k = 1.0 / 6.0 - h * h / 120.0 + h * h * h * h / 5040.0
    else:
        k = (h - sh) / (h * h * h)
    if t < _SERIES_FULL:
        d = 1.0 / 12.0 + t * t / 720.0 + t * t * t * t / 30240.0
    else:
        d = 1.0 / (t * t) - ch / (sh * 2.0 * t)
    half, y, n, m, g_m, hg, g_psi, pg, ppg, fx2 = w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7], w[8], w[9]
    for i in range(3):
        half[i] = 0.5 * psi[i]
    _mid_frame(x1, x2, R1, half, a, b, ch, E, Rm, y)
    inv = 1.0 / L0
    for i in range(3):
        n[i] = CG[i] * y[i] * inv
        m[i] = CK[i] * psi[i] * inv
    n[0] -= CG[0]
    for i in range(3):
        fx2[i] = Rm[i, 0] * n[0] + Rm[i, 1] * n[1] + Rm[i, 2] * n[2]
    _cross_into(n, y, g_m)
    _cross_into(half, g_m, hg)
    _cross_into(half, hg, g_psi)
    for i in range(3):
        g_psi[i] = 0.5 * (g_m[i] + b * hg[i] + k * g_psi[i]) + m[i]
    _cross_into(psi, g_psi, pg)
    _cross_into(psi, pg, ppg)
    for i in range(3):
        Eg = E[i, 0] * g_m[0] + E[i, 1] * g_m[1] + E[i, 2] * g_m[2]
        f[i] = -fx2[i]
        f[6 + i] = fx2[i]
        f[3 + i] = Eg - (g_psi[i] + 0.5 * pg[i] + d * ppg[i])
        f[9 + i] = g_psi[i] - 0.5 * pg[i] + d * ppg[i]
    if not tangent:
        return
    # ---- tangent (see the module docstring) ----
    P = _hat(half)
    I3 = np.eye(3)
    S = _hat(psi)
    S2 = _mm(S, S)
    Jr_inv = I3 + 0.5 * S + d * S2
    Jl_inv = I3 - 0.5 * S + d * S2
    P2 = _mm(P, P)
    Jr_half = I3 - b * P + k * P2
    Jl_half = I3 + b * P + k * P2
    Dpsi = np.zeros((3, 12))
    Dpsi[:, 3:6] = -Jl_inv
    Dpsi[:, 9:12] = Jr_inv
    Dw = 0.5 * _mm(Jr_half, Dpsi)
    Dw[:, 3:6] += E.T.copy()
    Dy = _mm(_hat(y), Dw)
    RmT = Rm.T.copy()
    Dy[:, 0:3] -= RmT
    Dy[:, 6:9] += RmT
    Dn = np.empty((3, 12))
    Dm = np.empty((3, 12))
    for i in range(3):
        Dn[i] = CG[i] * inv * Dy[i]
        Dm[i] = CK[i] * inv * Dpsi[i]
    Hn = _hat(n)
    Dfx2 = _mm(Rm, Dn - _mm(Hn, Dw))
    Dgm = _mm(Hn, Dy) - _mm(_hat(y), Dn)
    # derivative coefficients b'(h)/h, k'(h)/h and d'(t)/t
    if h < _SERIES_HALF:
        h2 = h * h
        bp = -1.0 / 12.0 + h2 / 180.0 - h2 * h2 / 6720.0
        kp = -1.0 / 60.0 + h2 / 1260.0 - h2 * h2 / 60480.0
    else:
        bp = (h * sh - 4.0 * sq * sq) / (h * h * h * h)
        kp = (h * 2.0 * sq * sq - 3.0 * (h - sh)) / (h * h * h * h * h)
    if t < _SERIES_FULL:
        t2 = t * t
        dp = 1.0 / 360.0 + t2 / 7560.0 + t2 * t2 / 201600.0
    else:
        dp = (-2.0 / (t * t * t) + ch / (sh * 2.0 * t * t) + 1.0 / (4.0 * t * sh * sh)) / t
    # dJl(phi; g) = -b hat(g) - k (hat(phi x g) + hat(phi) hat(g)) + (b'/h) (phi x g) phi^T + (k'/h) (phi x (phi x g)) phi^T
    Hg = _hat(g_m)
    dJl = -b * Hg - k * (_hat(hg) + _mm(P, Hg)) + bp * np.outer(hg, half) + kp * np.outer(_cross(half, hg), half)
    Dgpsi = 0.5 * _mm(Jl_half, Dgm) + 0.25 * _mm(dJl, Dpsi) + Dm
    # dJr^-1(psi; g) = -hat(g)/2 - d (hat(psi x g) + hat(psi) hat(g)) + (d'/t) (psi x (psi x g)) psi^T; dJl^-1: +hat(g)/2
    Hgp = _hat(g_psi)
    common = -d * (_hat(pg) + _mm(S, Hgp)) + dp * np.outer(ppg, psi)
    Dfth1 = _mm(E, Dgm - 0.5 * _mm(Hg, _mm(Jr_half, Dpsi))) - _mm(Jr_inv, Dgpsi) - _mm(common - 0.5 * Hgp, Dpsi)
    Dfth2 = _mm(Jl_inv, Dgpsi) + _mm(common + 0.5 * Hgp, Dpsi)
    K[0:3] = -Dfx2
    K[3:6] = Dfth1
    K[6:9] = Dfx2
    K[9:12] = Dfth2


@_jit
def beam_forces_and_tangent(x: FloatArray, R: FloatArray, conn: IntArray, L0: FloatArray, CG: FloatArray,
                            CK: FloatArray, F: FloatArray, K: FloatArray, tangent: bool) -> None:  # pragma: no cover
    """Add every element's elastic forces to ``F`` (6 n_nodes,) and, with ``tangent``, its
    tangent to the dense ``K`` (6 n_nodes, 6 n_nodes)."""
    f = np.empty(12)
    ke = np.zeros((12, 12))
    dofs = np.empty(12, dtype=np.int64)
    Q, E, Rm, w = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((10, 3))
    for e in range(conn.shape[0]):
        i, j = conn[e, 0], conn[e, 1]
        _element(x[i], x[j], R[i], R[j], L0[e], CG[e], CK[e], f, ke, tangent, Q, E, Rm, w)
        for c in range(6):
            dofs[c] = 6 * i + c
            dofs[6 + c] = 6 * j + c
        for r in range(12):
            F[dofs[r]] += f[r]
        if tangent:
            for r in range(12):
                for c in range(12):
                    K[dofs[r], dofs[c]] += ke[r, c]


@_jit
def beam_forces_and_blocks(x: FloatArray, R: FloatArray, conn: IntArray, L0: FloatArray, CG: FloatArray,
                           CK: FloatArray, F: FloatArray, blocks: FloatArray) -> None:  # pragma: no cover
    """Add every element's elastic forces to ``F`` and write its 12 x 12 tangent to ``blocks[e]``
    (for sparse assembly: `element_dof_pattern` gives the rows and columns)."""
    f = np.empty(12)
    Q, E, Rm, w = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((10, 3))
    for e in range(conn.shape[0]):
        i, j = conn[e, 0], conn[e, 1]
        _element(x[i], x[j], R[i], R[j], L0[e], CG[e], CK[e], f, blocks[e], True, Q, E, Rm, w)
        for c in range(6):
            F[6 * i + c] += f[c]
            F[6 * j + c] += f[6 + c]


def beam_forces(x: FloatArray, R: FloatArray, conn: IntArray, L0: FloatArray, CG: FloatArray, CK: FloatArray,
                n_tan: int) -> FloatArray:
    """Elastic nodal forces of every element assembled, (n_tan,)."""
    F = np.zeros(n_tan)
    beam_forces_and_tangent(x, R, conn, L0, CG, CK, F, np.zeros((0, 0)), False)
    return F


def beam_tangent(x: FloatArray, R: FloatArray, conn: IntArray, L0: FloatArray, CG: FloatArray, CK: FloatArray,
                 n_tan: int) -> FloatArray:
    """Analytic elastic tangent of every element assembled, dense (n_tan, n_tan)."""
    F = np.zeros(n_tan)
    K = np.zeros((n_tan, n_tan))
    beam_forces_and_tangent(x, R, conn, L0, CG, CK, F, K, True)
    return K


@_jit
def compose(x: FloatArray, R: FloatArray, dq: FloatArray, x_out: FloatArray, R_out: FloatArray) -> None:  # pragma: no cover
    """``x_out = x + dx``, ``R_out = R exp(dtheta)`` for every node (``dq`` (6 n_nodes,)): the
    configuration update `System3D.integrate`, with `rotations.exp_so3`'s cancellation-free
    Rodrigues form."""
    E = np.empty((3, 3))
    for k in range(x.shape[0]):
        o = 6 * k
        for i in range(3):
            x_out[k, i] = x[k, i] + dq[o + i]
        p0, p1, p2 = dq[o + 3], dq[o + 4], dq[o + 5]
        t = max(math.sqrt(p0 * p0 + p1 * p1 + p2 * p2), 1e-30)
        a = math.sin(t) / t
        sq = math.sin(0.5 * t)
        b = 2.0 * sq * sq / (t * t)
        c = math.cos(t)
        E[0, 0] = c + b * p0 * p0
        E[1, 1] = c + b * p1 * p1
        E[2, 2] = c + b * p2 * p2
        E[0, 1] = b * p0 * p1 - a * p2
        E[1, 0] = b * p0 * p1 + a * p2
        E[0, 2] = b * p0 * p2 + a * p1
        E[2, 0] = b * p0 * p2 - a * p1
        E[1, 2] = b * p1 * p2 - a * p0
        E[2, 1] = b * p1 * p2 + a * p0
        for i in range(3):
            for j in range(3):
                R_out[k, i, j] = R[k, i, 0] * E[0, j] + R[k, i, 1] * E[1, j] + R[k, i, 2] * E[2, j]


@_jit
def _jinv_coefficient(e: FloatArray) -> float:  # pragma: no cover - compiled
    """``d`` of ``Jr^-1(e) = I + hat(e)/2 + d hat(e)^2`` (`rotations._inverse_coefficient`, same series)."""
    t2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    t = math.sqrt(t2)
    if t < 1e-4:
        return 1.0 / 12.0 + t2 / 720.0
    return 1.0 / t2 - (1.0 + math.cos(t)) / (2.0 * t * math.sin(t))


@_jit
def joint_rows(x: FloatArray, R: FloatArray, ia: IntArray, ib: IntArray, d_a: FloatArray, d_b: FloatArray,
               C: FloatArray, left: FloatArray, right: FloatArray, clamp: NDArray[np.bool_], first_row: IntArray,
               n_rows: IntArray, g: FloatArray, G: FloatArray) -> None:  # pragma: no cover - compiled
    """Values ``g`` (n_con,) and Jacobian ``G`` (n_con, 6 n_nodes, zero on entry) of the joints'
    rows, those of `flexdyn.nonlinear.spatial.joints3d.JointSet` (see its docstring): position
    ``p_b - p_a``, then a clamp's ``log(C^T Q)`` or the rotation rows ``l_k^T Q r_k`` with
    ``Q = R_a^T R_b``. ``ia[j] = n_nodes`` is ground (``x = 0``, ``R = I``, no columns)."""
    n_nodes = x.shape[0]
    Ra = np.empty((3, 3))
    xa = np.empty(3)
    Q = np.empty((3, 3))
    for j in range(ia.shape[0]):
        a, b, r0 = ia[j], ib[j], first_row[j]
        ground = a >= n_nodes
        for i in range(3):
            xa[i] = 0.0 if ground else x[a, i]
            for k in range(3):
                Ra[i, k] = (1.0 if i == k else 0.0) if ground else R[a, i, k]
        Rb = R[b]
        oa, ob = 6 * a, 6 * b
        Ha = _hat(d_a[j])
        Hb = _hat(d_b[j])
        RaHa = _mm(Ra, Ha)
        RbHb = _mm(Rb, Hb)
        for i in range(3):
            pb = x[b, i] + Rb[i, 0] * d_b[j, 0] + Rb[i, 1] * d_b[j, 1] + Rb[i, 2] * d_b[j, 2]
            pa = xa[i] + Ra[i, 0] * d_a[j, 0] + Ra[i, 1] * d_a[j, 1] + Ra[i, 2] * d_a[j, 2]
            g[r0 + i] = pb - pa
            G[r0 + i, ob + i] = 1.0
            for k in range(3):
                G[r0 + i, ob + 3 + k] = -RbHb[i, k]
            if not ground:
                G[r0 + i, oa + i] = -1.0
                for k in range(3):
                    G[r0 + i, oa + 3 + k] = RaHa[i, k]
        for i in range(3):
            for k in range(3):
                Q[i, k] = Ra[0, i] * Rb[0, k] + Ra[1, i] * Rb[1, k] + Ra[2, i] * Rb[2, k]
        if clamp[j]:
            CtQ = _mm(C[j].T.copy(), Q)
            e = _log(CtQ)
            d = _jinv_coefficient(e)
            S = _hat(e)
            S2 = _mm(S, S)
            Ct = C[j].T.copy()
            for i in range(3):
                g[r0 + 3 + i] = e[i]
            # Jb = Jr^-1(e) = I + S/2 + d S^2;  Ja = -Jl^-1(e) C^T, Jl^-1 = I - S/2 + d S^2
            Jl = np.empty((3, 3))
            for i in range(3):
                for k in range(3):
                    ident = 1.0 if i == k else 0.0
                    G[r0 + 3 + i, ob + 3 + k] = ident + 0.5 * S[i, k] + d * S2[i, k]
                    Jl[i, k] = ident - 0.5 * S[i, k] + d * S2[i, k]
            if not ground:
                JlC = _mm(Jl, Ct)
                for i in range(3):
                    for k in range(3):
                        G[r0 + 3 + i, oa + 3 + k] = -JlC[i, k]
            continue
        for row in range(n_rows[j] - 3):
            l = left[j, row]
            r = right[j, row]
            QR = np.empty(3)
            QtL = np.empty(3)
            for i in range(3):
                QR[i] = Q[i, 0] * r[0] + Q[i, 1] * r[1] + Q[i, 2] * r[2]
                QtL[i] = Q[0, i] * l[0] + Q[1, i] * l[1] + Q[2, i] * l[2]
            g[r0 + 3 + row] = l[0] * QR[0] + l[1] * QR[1] + l[2] * QR[2]
            ca = _cross(l, QR)
            cb = _cross(QtL, r)
            for k in range(3):
                G[r0 + 3 + row, ob + 3 + k] = -cb[k]
                if not ground:
                    G[r0 + 3 + row, oa + 3 + k] = ca[k]


@_jit
def strain_energies(x: FloatArray, R: FloatArray, conn: IntArray, L0: FloatArray, CG: FloatArray, CK: FloatArray,
                    out: FloatArray) -> None:  # pragma: no cover - compiled
    """Strain energy (J) of all elements at every sample: ``x`` (n_t, n_nodes, 3), ``R`` (n_t,
    n_nodes, 3, 3), ``out`` (n_t,); `flexdyn.nonlinear.spatial.beam3d.strain_energy` summed
    over the elements (the same strains as `_element`)."""
    Q, E, Rm = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    half, y = np.empty(3), np.empty(3)
    for s in range(x.shape[0]):
        total = 0.0
        for e in range(conn.shape[0]):
            i, j = conn[e, 0], conn[e, 1]
            R1 = R[s, i]
            psi, _, _, _, ch, _, a, b = _relative_rotation(R1, R[s, j], Q)
            for k in range(3):
                half[k] = 0.5 * psi[k]
            _mid_frame(x[s, i], x[s, j], R1, half, a, b, ch, E, Rm, y)
            inv = 1.0 / L0[e]
            w = 0.0
            for k in range(3):
                gam = y[k] * inv - (1.0 if k == 0 else 0.0)
                kap = psi[k] * inv
                w += CG[e, k] * gam * gam + CK[e, k] * kap * kap
            total += 0.5 * L0[e] * w
        out[s] = total

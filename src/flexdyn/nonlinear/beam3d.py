"""Spatial geometrically exact (Simo-Reissner) beam element, vectorised over elements.

Nodes carry positions x (m) and section frames Lambda (rotation matrices whose columns are the
local x, y, z axes). With phi = log(Lambda_a^T Lambda_b) the relative rotation and the midpoint
frame Lambda_m = Lambda_a exp(phi/2) (one-point, reduced integration):

    Gamma = Lambda_m^T (x_b - x_a)/L - e1   (axial and shear strains),  K = phi / L  (curvatures)
    n = diag(EA, GAy, GAz) Gamma,  m = diag(GJ, EIy, EIz) K,  U = L/2 (Gamma.n + K.m)

Variations with body-frame spins (Lambda <- Lambda exp(dpsi)):

    dphi   = T(phi)^-1 (dpsi_b - Q^T dpsi_a),   Q = exp(phi)
    dpsi_m = exp(-phi/2) dpsi_a + 1/2 T(phi/2) dphi
    dGamma = Lambda_m^T (dx_b - dx_a)/L + hat(Gamma + e1) dpsi_m

give the element forces: f_xb = -f_xa = Lambda_m n; with g_m = L n x (Gamma + e1) and
g_phi = T(phi/2)^T g_m / 2 + m: f_psib = T^-T g_phi, f_psia = exp(-phi/2)^T g_m - Q T^-T g_phi
(moments in the node frames). The tangent is taken by central differences of these forces,
vectorised over elements (12 perturbations), and used as a (modified-)Newton matrix.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexdyn.nonlinear.rotations import exp_so3, log_so3, right_jacobian, right_jacobian_inverse

FloatArray = NDArray[np.float64]


def strains(xa: FloatArray, xb: FloatArray, Ra: FloatArray, Rb: FloatArray, L0: FloatArray
            ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Gamma (ne, 3), K (ne, 3), phi (ne, 3) and the midpoint frames (ne, 3, 3)."""
    Q = np.swapaxes(Ra, -1, -2) @ Rb
    phi = log_so3(Q)
    Rm = Ra @ exp_so3(0.5 * phi)
    d = xb - xa
    Gam = np.einsum("eji,ej->ei", Rm, d) / L0[:, None]
    Gam[:, 0] -= 1.0
    return Gam, phi / L0[:, None], phi, Rm


def internal_forces(xa: FloatArray, xb: FloatArray, Ra: FloatArray, Rb: FloatArray, L0: FloatArray,
                    CN: FloatArray, CM: FloatArray) -> FloatArray:
    """Element forces (ne, 12) ordered [f_xa, m_a, f_xb, m_b] (N; N m in the node frames).

    ``CN`` (ne, 3) = [EA, GAy, GAz], ``CM`` (ne, 3) = [GJ, EIy, EIz].
    """
    Gam, K, phi, Rm = strains(xa, xb, Ra, Rb, L0)
    n = CN * Gam
    m = CM * K
    fx = np.einsum("eij,ej->ei", Rm, n)
    e1 = Gam.copy()
    e1[:, 0] += 1.0
    gm = L0[:, None] * np.cross(n, e1)
    Th = right_jacobian(0.5 * phi)
    gphi = 0.5 * np.einsum("eji,ej->ei", Th, gm) + m
    Tinv = right_jacobian_inverse(phi)
    TinvT_g = np.einsum("eji,ej->ei", Tinv, gphi)
    Q = np.swapaxes(Ra, -1, -2) @ Rb
    E = exp_so3(-0.5 * phi)
    ma = np.einsum("eji,ej->ei", E, gm) - np.einsum("eij,ej->ei", Q, TinvT_g)
    mb = TinvT_g
    return np.concatenate((-fx, ma, fx, mb), axis=1)


def perturbed(xa: FloatArray, xb: FloatArray, Ra: FloatArray, Rb: FloatArray, k: int, h: float
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The element states with local DOF ``k`` (0..11) moved by ``h`` (translation or body spin)."""
    xa2, xb2, Ra2, Rb2 = xa, xb, Ra, Rb
    block, comp = divmod(k, 3)
    if block == 0:
        xa2 = xa.copy()
        xa2[:, comp] += h
    elif block == 2:
        xb2 = xb.copy()
        xb2[:, comp] += h
    else:
        v = np.zeros(3)
        v[comp] = h
        Rh = exp_so3(v)
        if block == 1:
            Ra2 = Ra @ Rh
        else:
            Rb2 = Rb @ Rh
    return xa2, xb2, Ra2, Rb2


_SPIN = exp_so3(1e-6 * np.eye(3))  # the three body-frame perturbation rotations of 1e-6 rad


def tangent(xa: FloatArray, xb: FloatArray, Ra: FloatArray, Rb: FloatArray, L0: FloatArray, CN: FloatArray,
            CM: FloatArray, length_scale: FloatArray) -> FloatArray:
    """d f / d (dx_a, dpsi_a, dx_b, dpsi_b) by central differences, (ne, 12, 12).

    Steps: 1e-6 times the element length for translations, 1e-6 rad for rotations
    (truncation ~1e-12 relative, round-off ~1e-10 relative). All 24 perturbed states of all
    elements are evaluated in one vectorised call.
    """
    ne = L0.shape[0]
    X_a = np.broadcast_to(xa, (24, ne, 3)).copy()
    X_b = np.broadcast_to(xb, (24, ne, 3)).copy()
    R_a = np.broadcast_to(Ra, (24, ne, 3, 3)).copy()
    R_b = np.broadcast_to(Rb, (24, ne, 3, 3)).copy()
    steps = np.empty((24, ne))
    for k in range(12):
        block, comp = divmod(k, 3)
        for sgn, idx in ((1.0, 2 * k), (-1.0, 2 * k + 1)):
            if block in (0, 2):
                h = 1e-6 * length_scale
                (X_a if block == 0 else X_b)[idx, :, comp] += sgn * h
                steps[idx] = h
            else:
                Rh = _SPIN[comp] if sgn > 0 else _SPIN[comp].T
                if block == 1:
                    R_a[idx] = R_a[idx] @ Rh
                else:
                    R_b[idx] = R_b[idx] @ Rh
                steps[idx] = 1e-6
    f = internal_forces(X_a.reshape(-1, 3), X_b.reshape(-1, 3), R_a.reshape(-1, 3, 3), R_b.reshape(-1, 3, 3),
                        np.tile(L0, 24), np.tile(CN, (24, 1)), np.tile(CM, (24, 1))).reshape(24, ne, 12)
    Kt = (f[0::2] - f[1::2]) / (2.0 * steps[0::2, :, None])  # (12, ne, 12): [k, e, i] = d f_i / d u_k
    return np.ascontiguousarray(Kt.transpose(1, 2, 0))

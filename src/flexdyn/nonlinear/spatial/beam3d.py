"""Geometrically exact (Reissner-Simo) spatial beam element, two nodes, vectorised over elements.

Each node carries a position ``x`` (m, global) and a rotation ``R`` whose columns are the section
axes (local x along the beam, y and z the section's principal axes, as in
`flexdyn.fem.frame3d`). Variations are ``dx`` (global) and ``R -> R exp(dtheta)`` with
``dtheta`` in the node's own (material) frame; the 12 element DOFs are
``[dx1, dtheta1, dx2, dtheta2]``.

Strains (constant over the element: one-point, i.e. reduced, integration, free of shear locking)
-----------------------------------------------------------------------------------------------
    psi   = log(R1^T R2)                    relative rotation of the end sections
    R_m   = R1 exp(psi / 2)                 mid-element section (objective interpolation)
    Gamma = R_m^T (x2 - x1) / L0 - e1        axial strain and shear strains   [1]
    kappa = psi / L0                         torsion and curvatures           [1/m]

Stress resultants in the section frame: ``n = [N, Vy, Vz] = diag(EA, GAy, GAz) Gamma``,
``m = [T, My, Mz] = diag(GJ, EIy, EIz) kappa`` (N, N m): the forces on the face whose outward
normal is local +x, moments right-handed (so ``sigma = N/A + My z/Iy - Mz y/Iz``, the
convention of `flexdyn.model.sections`). The internal force vector is the gradient of the
strain energy ``L0/2 (Gamma.C_G Gamma + kappa.C_K kappa)``:

    f_x2 = -f_x1 = R_m n,
    g_m  = n x y (y = R_m^T (x2 - x1)),  g_psi = Jr(psi/2)^T g_m / 2 + m,
    f_theta1 = exp(psi/2) g_m - Jl^-1(psi)^T g_psi,   f_theta2 = Jr^-1(psi)^T g_psi.

The element is objective and captures geometric stiffening exactly in the limit of fine meshes
(the strains are the exact, nonlinear ones). The engine's forces and analytic tangent are the
compiled `flexdyn.nonlinear.spatial.kernels3d`; this NumPy element serves stress recovery over
whole trajectories, Rayleigh-damped models, and (`element_tangent`, central differences on the
Lie group) the tests' reference tangent.

Mass: consistent for translations (``rho A L0 / 6 [2 1; 1 2]`` per direction, constant in global
axes), lumped for rotations (``L0/2 diag(rho J, rho Iy, rho Iz)`` per node in the material frame,
constant, with the gyroscopic force ``W x (J W)``), so the mass matrix is constant in the
velocity coordinates ``(xdot, W)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.nonlinear.spatial.rotations import (
    _rodrigues,
    cross_rows,
    exp_so3,
    half_angle_coefficients,
    log_so3,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "ElementKinematics",
    "element_kinematics",
    "element_strains",
    "forces_from_resultants",
    "element_forces",
    "internal_forces",
    "element_tangent",
    "strain_energy",
    "perturb_nodes",
]

_E1 = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True, slots=True)
class ElementKinematics:
    """Intermediate quantities of the element strains, reused by the force computation."""

    psi: FloatArray  # (n, 3) relative rotation, rad
    E: FloatArray  # (n, 3, 3) exp(psi / 2)
    Rm: FloatArray  # (n, 3, 3) mid-element section rotation
    y: FloatArray  # (n, 3) R_m^T (x2 - x1), m
    Gamma: FloatArray  # (n, 3)
    kappa: FloatArray  # (n, 3), 1/m
    coef: tuple[FloatArray, ...]  # `half_angle_coefficients(psi)`


def element_kinematics(
    x1: FloatArray, x2: FloatArray, R1: FloatArray, R2: FloatArray, L0: FloatArray
) -> ElementKinematics:
    """Strains and their intermediates for every element (see the module docstring)."""
    # stacked matmuls, not einsum: ~5x faster on the (n_t n_el) batches of the post-processing
    Q = np.swapaxes(R1, -1, -2) @ R2
    psi = log_so3(Q)
    coef = half_angle_coefficients(psi)
    a, b, c, _, _ = coef
    E = _rodrigues(0.5 * psi, a, b, c)
    Rm = R1 @ E
    y = (np.swapaxes(Rm, -1, -2) @ (x2 - x1)[..., None])[..., 0]
    inv = 1.0 / L0[:, None]
    return ElementKinematics(psi=psi, E=E, Rm=Rm, y=y, Gamma=y * inv - _E1, kappa=psi * inv, coef=coef)


def element_strains(
    x1: FloatArray, x2: FloatArray, R1: FloatArray, R2: FloatArray, L0: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``(Gamma, kappa)`` of every element, each (n_el, 3): [axial, shear y, shear z] (1) and
    [torsion, curvature about y, curvature about z] (1/m)."""
    k = element_kinematics(x1, x2, R1, R2, L0)
    return k.Gamma, k.kappa


def forces_from_resultants(k: ElementKinematics, n_res: FloatArray, m_res: FloatArray) -> FloatArray:
    """Generalised nodal forces ``[f_x1, m_1, f_x2, m_2]`` (n_el, 12) of the resultants ``n_res``
    (N) and ``m_res`` (N m), section frame, (n_el, 3) each: the virtual work ``L0 (n.dGamma + m.dkappa)``.

    Forces are in global axes (N), moments in each node's material frame (N m).
    """
    f = np.empty((len(k.psi), 12))
    fx2 = (k.Rm @ n_res[..., None])[..., 0]
    f[:, 0:3] = -fx2
    f[:, 6:9] = fx2
    g_m = cross_rows(n_res, k.y)
    _, b, _, kk, d = k.coef
    half = 0.5 * k.psi
    hg = cross_rows(half, g_m)
    # g_psi = Jl(psi/2) g_m / 2 + m
    g_psi = 0.5 * (g_m + b[:, None] * hg + kk[:, None] * cross_rows(half, hg)) + m_res
    # Jl^-1(psi)^T g = Jr^-1(psi) g and Jr^-1(psi)^T g = Jl^-1(psi) g
    pg = cross_rows(k.psi, g_psi)
    ppg = d[:, None] * cross_rows(k.psi, pg)
    f[:, 3:6] = (k.E @ g_m[..., None])[..., 0] - (g_psi + 0.5 * pg + ppg)
    f[:, 9:12] = g_psi - 0.5 * pg + ppg
    return f


def element_forces(
    x1: FloatArray,
    x2: FloatArray,
    R1: FloatArray,
    R2: FloatArray,
    L0: FloatArray,
    n_res: FloatArray,
    m_res: FloatArray,
) -> FloatArray:
    """`forces_from_resultants` for given end states."""
    return forces_from_resultants(element_kinematics(x1, x2, R1, R2, L0), n_res, m_res)


def strain_energy(
    x1: FloatArray, x2: FloatArray, R1: FloatArray, R2: FloatArray, L0: FloatArray, CG: FloatArray, CK: FloatArray
) -> FloatArray:
    """Strain energy of every element, J, (n_el,). ``CG = [EA, GAy, GAz]``, ``CK = [GJ, EIy, EIz]``."""
    G, K = element_strains(x1, x2, R1, R2, L0)
    return 0.5 * L0 * (np.sum(CG * G * G, axis=1) + np.sum(CK * K * K, axis=1))


def perturb_nodes(
    x1: FloatArray, x2: FloatArray, R1: FloatArray, R2: FloatArray, k: int, eps: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The element end states with local DOF ``k`` (0..11) moved by ``eps`` (m or rad, Lie group)."""
    node, comp = divmod(k, 6)
    if comp < 3:
        if node == 0:
            x1 = x1.copy()
            x1[:, comp] += eps
        else:
            x2 = x2.copy()
            x2[:, comp] += eps
    else:
        dR = exp_so3(eps * np.eye(3)[comp - 3])
        if node == 0:
            R1 = R1 @ dR
        else:
            R2 = R2 @ dR
    return x1, x2, R1, R2


def internal_forces(
    x1: FloatArray, x2: FloatArray, R1: FloatArray, R2: FloatArray, L0: FloatArray, CG: FloatArray, CK: FloatArray
) -> FloatArray:
    """Elastic nodal forces (n_el, 12) of the current configuration."""
    k = element_kinematics(x1, x2, R1, R2, L0)
    return forces_from_resultants(k, CG * k.Gamma, CK * k.kappa)


_STEPS = np.concatenate((np.eye(12), -np.eye(12)))  # (24, 12) central-difference directions


def element_tangent(
    x1: FloatArray,
    x2: FloatArray,
    R1: FloatArray,
    R2: FloatArray,
    L0: FloatArray,
    CG: FloatArray,
    CK: FloatArray,
    length_scale: float,
) -> FloatArray:
    """Tangent stiffness ``d f / d q`` (n_el, 12, 12) by central differences on the Lie group.

    The steps are ``1e-6 * length_scale`` m for translations and ``1e-6`` rad for rotations: the
    truncation error (relative ~1e-12) and the round-off (~1e-10 relative) are both far below what
    Newton's convergence needs. All 24 perturbed states of all elements go through one vectorised
    evaluation. It is not symmetric away from equilibrium (right trivialisation of the rotations).
    """
    n = len(L0)
    h = 1e-6 * np.array([length_scale] * 3 + [1.0] * 3 + [length_scale] * 3 + [1.0] * 3)
    d = _STEPS * h  # (24, 12)
    X1 = (x1[None] + d[:, None, 0:3]).reshape(-1, 3)
    X2 = (x2[None] + d[:, None, 6:9]).reshape(-1, 3)
    D1 = exp_so3(d[:, 3:6])  # (24, 3, 3)
    D2 = exp_so3(d[:, 9:12])
    RR1 = np.einsum("nij,sjk->snik", R1, D1).reshape(-1, 3, 3)
    RR2 = np.einsum("nij,sjk->snik", R2, D2).reshape(-1, 3, 3)
    LL = np.tile(L0, 24)
    f = internal_forces(X1, X2, RR1, RR2, LL, np.tile(CG, (24, 1)), np.tile(CK, (24, 1))).reshape(24, n, 12)
    Kt = (f[:12] - f[12:]) / (2.0 * h[:, None, None])  # (12 dof, n, 12 force)
    return np.ascontiguousarray(np.transpose(Kt, (1, 2, 0)))

"""Spatial frame element: axial, biaxial bending, St Venant torsion, optional shear deformation.

Two nodes, 12 DOF per element, in this order::

    [ux1 uy1 uz1 rx1 ry1 rz1  ux2 uy2 uz2 rx2 ry2 rz2]

(translations in m, rotations in rad, right-handed). Local axes: x from node 1 to node 2, y and z
the principal axes of the section (`flexdyn.model.sections`: ``height`` along y, so ``Iz`` is the
strong axis of a tall section). Bending in the x-y plane uses ``Iz`` and the DOFs
``[uy, rz]`` (``rz = dv/dx``); bending in the x-z plane uses ``Iy`` and ``[uz, ry]`` with
``ry = -dw/dx``.

Orientation
-----------
A reference vector ``ref`` (global axes) fixes the roll of the element: it lies in the local
x-y plane on the +y side, so ``z = x × ref / |x × ref|`` and ``y = z × x``. The default is the
global z axis (in a spatial model with gravity -z, a horizontal member then has its local y
axis, the section height, pointing up); for a member parallel to global z the default is the
global x axis.

Shear deformation
-----------------
With shear areas ``Asy`` and ``Asz`` the element is the exact two-node Timoshenko element,
``phi_y = 12 E Iz / (G Asy L^2)`` and ``phi_z = 12 E Iy / (G Asz L^2)``; without them (``None``),
``phi = 0`` and it is Euler-Bernoulli. The consistent mass integrates ``rho A`` (and, with
``rotary_inertia=True``, ``rho I``) over the same interdependent shape functions that make the
Timoshenko stiffness exact, so it reduces to the classical ``rho A L/420`` matrix at ``phi = 0``.
Torsional inertia is ``rho Ip L/6 [2 1; 1 2]`` with ``Ip = Iy + Iz`` (the polar moment about the
shear centre of a doubly symmetric section).

Section forces
--------------
`end_forces` returns ``[N Vy Vz T My Mz]`` at each end, the stress resultants on the face of a
cut whose outward normal is local +x (tension positive, torque and moments right-handed about
local axes). Stresses follow ``sigma = N/A + My z/Iy - Mz y/Iz`` (`flexdyn.model.sections`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "local_axes",
    "local_stiffness",
    "local_mass",
    "transformation",
    "element_matrices",
    "end_forces",
    "geometric_stiffness",
    "shear_parameters",
    "bending_shape_functions",
    "spring_stiffness",
]

# DOF indices of the two bending planes, as [v1, theta1, v2, theta2]
_XY = (1, 5, 7, 11)
_XZ = (2, 4, 8, 10)
# theta_y = -dw/dx: the x-z plane uses the planar matrices with the rotations' signs flipped
_XZ_SIGN = np.array([1.0, -1.0, 1.0, -1.0])

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)  # exact to degree 9 on [-1, 1]


def _broadcast(*values: ArrayLike) -> list[FloatArray]:
    arrays = [np.atleast_1d(np.asarray(v, dtype=float)) for v in values]
    return [np.ascontiguousarray(a, dtype=float) for a in np.broadcast_arrays(*arrays)]


def local_axes(xyz1: ArrayLike, xyz2: ArrayLike, ref: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    """Lengths and rotation matrices of elements.

    Parameters
    ----------
    xyz1, xyz2
        End coordinates, m, shape (n, 3).
    ref
        Reference vector(s) in the local x-y plane, (3,) or (n, 3); see the module docstring.

    Returns
    -------
    L : ndarray, shape (n,)
        Lengths, m.
    R : ndarray, shape (n, 3, 3)
        Rows are the local x, y, z unit vectors in global axes (``v_local = R v_global``).

    Raises
    ------
    ValueError
        For a zero-length element or a reference vector parallel to an element (names it).
    """
    p1 = np.atleast_2d(np.asarray(xyz1, dtype=float))
    p2 = np.atleast_2d(np.asarray(xyz2, dtype=float))
    p1, p2 = np.broadcast_arrays(p1, p2)
    if p1.shape[-1] != 3:
        raise ValueError(f"spatial element end points must have shape (n, 3), got {p1.shape}")
    d = p2 - p1
    L = np.linalg.norm(d, axis=1)
    bad = np.flatnonzero(~(np.isfinite(L) & (L > 0)))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"element {i}: length {float(L[i])!r} m must be positive (ends {p1[i].tolist()} m)")
    ex = d / L[:, None]
    if ref is None:
        r = np.broadcast_to(np.array([0.0, 0.0, 1.0]), ex.shape).copy()
        vertical = np.abs(ex[:, 2]) > 1.0 - 1e-9
        r[vertical] = [1.0, 0.0, 0.0]
    else:
        r = np.broadcast_to(np.asarray(ref, dtype=float), ex.shape).astype(float)
    ez = np.cross(ex, r)
    nz = np.linalg.norm(ez, axis=1)
    rn = np.linalg.norm(r, axis=1)
    bad = np.flatnonzero(~(nz > 1e-9 * np.maximum(rn, 1e-300)))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"element {i}: reference vector {r[i].tolist()} is parallel to the element axis {ex[i].tolist()}; "
            "choose one that is not"
        )
    ez /= nz[:, None]
    ey = np.cross(ez, ex)
    return L, np.stack([ex, ey, ez], axis=1)


def transformation(R: ArrayLike) -> FloatArray:
    """``T = blockdiag(R, R, R, R)`` (n, 12, 12) from rotations (n, 3, 3): ``u_local = T u_global``."""
    Rm = np.asarray(R, dtype=float)
    if Rm.ndim == 2:
        Rm = Rm[None]
    T = np.zeros((Rm.shape[0], 12, 12))
    for o in (0, 3, 6, 9):
        T[:, o : o + 3, o : o + 3] = Rm
    return T


def shear_parameters(
    E: ArrayLike, G: ArrayLike, Iy: ArrayLike, Iz: ArrayLike, L: ArrayLike, Asy: ArrayLike | None, Asz: ArrayLike | None
) -> tuple[FloatArray, FloatArray]:
    """``(phi_y, phi_z)``: ratios of shear to bending flexibility, 0 without shear areas.

    ``phi_y = 12 E Iz / (G Asy L^2)`` (bending in x-y, shear along y),
    ``phi_z = 12 E Iy / (G Asz L^2)``.
    """
    E_, G_, Iy_, Iz_, L_ = _broadcast(E, G, Iy, Iz, L)
    phi_y = np.zeros_like(L_) if Asy is None else 12 * E_ * Iz_ / (G_ * np.asarray(Asy, dtype=float) * L_**2)
    phi_z = np.zeros_like(L_) if Asz is None else 12 * E_ * Iy_ / (G_ * np.asarray(Asz, dtype=float) * L_**2)
    return np.broadcast_to(phi_y, L_.shape).astype(float), np.broadcast_to(phi_z, L_.shape).astype(float)


def _timoshenko_bending(EI: FloatArray, L: FloatArray, phi: FloatArray) -> FloatArray:
    """Bending stiffness on [v1 th1 v2 th2] (th = dv/dx), shape (n, 4, 4)."""
    c = EI / ((1 + phi) * L**3)
    L2 = L * L
    one = np.ones_like(L)
    rows = [
        (12 * one, 6 * L, -12 * one, 6 * L),
        (6 * L, (4 + phi) * L2, -6 * L, (2 - phi) * L2),
        (-12 * one, -6 * L, 12 * one, -6 * L),
        (6 * L, (2 - phi) * L2, -6 * L, (4 + phi) * L2),
    ]
    b = np.stack([np.stack(r, axis=-1) for r in rows], axis=1)
    return b * c[:, None, None]


def bending_shape_functions(xi: ArrayLike, L: ArrayLike, phi: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Interdependent Timoshenko shape functions on [v1 th1 v2 th2] (Friedman-Kosmatka form).

    Parameters
    ----------
    xi
        Positions ``x / L`` in [0, 1], shape (g,).
    L, phi
        Element lengths (m) and shear parameters, shape (n,).

    Returns
    -------
    Nv, Nth : ndarray, shape (n, g, 4)
        Deflection and section-rotation interpolation. ``phi = 0`` gives the Hermite cubics and
        their derivatives.
    """
    x = np.asarray(xi, dtype=float)[None, :]
    L_ = np.atleast_1d(np.asarray(L, dtype=float))[:, None]
    p = np.broadcast_to(np.atleast_1d(np.asarray(phi, dtype=float)), (L_.shape[0],))[:, None]
    d = 1.0 + p
    x2, x3 = x * x, x * x * x
    Nv = np.stack(
        [
            (2 * x3 - 3 * x2 - p * x + 1 + p) / d,
            L_ * (x3 - (2 + p / 2) * x2 + (1 + p / 2) * x) / d,
            (-2 * x3 + 3 * x2 + p * x) / d,
            L_ * (x3 - (1 - p / 2) * x2 - (p / 2) * x) / d,
        ],
        axis=-1,
    )
    Nth = np.stack(
        [
            6 * (x2 - x) / (d * L_),
            (3 * x2 - (4 + p) * x + 1 + p) / d,
            -6 * (x2 - x) / (d * L_),
            (3 * x2 - (2 - p) * x) / d,
        ],
        axis=-1,
    )
    return Nv, Nth


def _bending_mass(rhoA: FloatArray, rhoI: FloatArray, L: FloatArray, phi: FloatArray) -> FloatArray:
    """Consistent bending mass on [v1 th1 v2 th2] by 5-point Gauss quadrature, (n, 4, 4)."""
    xi = 0.5 * (_GAUSS_X + 1.0)
    w = 0.5 * _GAUSS_W
    Nv, Nth = bending_shape_functions(xi, L, phi)
    trans = np.einsum("g,ngi,ngj->nij", w, Nv, Nv) * (rhoA * L)[:, None, None]
    rot = np.einsum("g,ngi,ngj->nij", w, Nth, Nth) * (rhoI * L)[:, None, None]
    return trans + rot


def _place(out: FloatArray, block: FloatArray, idx: tuple[int, ...], sign: FloatArray | None = None) -> None:
    b = block if sign is None else block * sign[None, :, None] * sign[None, None, :]
    out[:, np.array(idx)[:, None], np.array(idx)[None, :]] += b


def local_stiffness(
    E: ArrayLike,
    G: ArrayLike,
    A: ArrayLike,
    Iy: ArrayLike,
    Iz: ArrayLike,
    J: ArrayLike,
    L: ArrayLike,
    *,
    Asy: ArrayLike | None = None,
    Asz: ArrayLike | None = None,
) -> FloatArray:
    """Element stiffness in local axes, shape (n, 12, 12).

    Parameters
    ----------
    E, G
        Young's and shear moduli, Pa.
    A
        Area, m^2.
    Iy, Iz
        Second moments about local y and z, m^4.
    J
        St Venant torsion constant, m^4.
    L
        Length, m.
    Asy, Asz
        Shear areas (m^2) for shear along y and z; ``None`` neglects shear deformation.
    """
    E_, G_, A_, Iy_, Iz_, J_, L_ = _broadcast(E, G, A, Iy, Iz, J, L)
    phi_y, phi_z = shear_parameters(E_, G_, Iy_, Iz_, L_, Asy, Asz)
    n = L_.shape[0]
    k = np.zeros((n, 12, 12))
    ea = E_ * A_ / L_
    gj = G_ * J_ / L_
    for i, j, v in ((0, 0, ea), (6, 6, ea), (0, 6, -ea), (6, 0, -ea), (3, 3, gj), (9, 9, gj), (3, 9, -gj), (9, 3, -gj)):
        k[:, i, j] += v
    _place(k, _timoshenko_bending(E_ * Iz_, L_, phi_y), _XY)
    _place(k, _timoshenko_bending(E_ * Iy_, L_, phi_z), _XZ, _XZ_SIGN)
    return k


def local_mass(
    rho: ArrayLike,
    A: ArrayLike,
    Iy: ArrayLike,
    Iz: ArrayLike,
    L: ArrayLike,
    *,
    phi_y: ArrayLike = 0.0,
    phi_z: ArrayLike = 0.0,
    rotary_inertia: bool = False,
) -> FloatArray:
    """Consistent element mass in local axes, shape (n, 12, 12).

    Parameters
    ----------
    rho
        Density, kg/m^3.
    A, Iy, Iz
        Area (m^2) and second moments (m^4); ``Iy + Iz`` is the polar moment for torsion.
    L
        Length, m.
    phi_y, phi_z
        Shear parameters (`shear_parameters`); 0 for Euler-Bernoulli.
    rotary_inertia
        Add the rotary inertia of bending, ``integral rho I th^2``.
    """
    rho_, A_, Iy_, Iz_, L_, py, pz = _broadcast(rho, A, Iy, Iz, L, phi_y, phi_z)
    n = L_.shape[0]
    m = np.zeros((n, 12, 12))
    bar = rho_ * A_ * L_ / 6.0
    tor = rho_ * (Iy_ + Iz_) * L_ / 6.0
    for i, j, f in ((0, 0, 2), (6, 6, 2), (0, 6, 1), (6, 0, 1)):
        m[:, i, j] += f * bar
        m[:, i + 3, j + 3] += f * tor
    scale = 1.0 if rotary_inertia else 0.0
    _place(m, _bending_mass(rho_ * A_, scale * rho_ * Iz_, L_, py), _XY)
    _place(m, _bending_mass(rho_ * A_, scale * rho_ * Iy_, L_, pz), _XZ, _XZ_SIGN)
    return m


def element_matrices(
    xyz1: ArrayLike,
    xyz2: ArrayLike,
    E: ArrayLike,
    G: ArrayLike,
    A: ArrayLike,
    Iy: ArrayLike,
    Iz: ArrayLike,
    J: ArrayLike,
    rho: ArrayLike,
    *,
    ref: ArrayLike | None = None,
    Asy: ArrayLike | None = None,
    Asz: ArrayLike | None = None,
    rotary_inertia: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """Global stiffness and consistent mass of spatial frame elements.

    Parameters
    ----------
    xyz1, xyz2
        End coordinates, m, (n, 3).
    E, G, A, Iy, Iz, J, rho
        Pa, Pa, m^2, m^4, m^4, m^4, kg/m^3; scalar or (n,).
    ref
        Orientation reference vector(s), see the module docstring.
    Asy, Asz
        Shear areas, m^2, or ``None`` (Euler-Bernoulli).
    rotary_inertia
        Include the rotary inertia of bending in the mass.

    Returns
    -------
    K, M : ndarray, shape (n, 12, 12)
    """
    L, R = local_axes(xyz1, xyz2, ref)
    T = transformation(R)
    k = local_stiffness(E, G, A, Iy, Iz, J, L, Asy=Asy, Asz=Asz)
    phi_y, phi_z = shear_parameters(E, G, Iy, Iz, L, Asy, Asz)
    m = local_mass(rho, A, Iy, Iz, L, phi_y=phi_y, phi_z=phi_z, rotary_inertia=rotary_inertia)
    Tt = np.transpose(T, (0, 2, 1))
    K = Tt @ k @ T
    M = Tt @ m @ T
    return 0.5 * (K + np.transpose(K, (0, 2, 1))), 0.5 * (M + np.transpose(M, (0, 2, 1)))


def end_forces(
    xyz1: ArrayLike,
    xyz2: ArrayLike,
    E: ArrayLike,
    G: ArrayLike,
    A: ArrayLike,
    Iy: ArrayLike,
    Iz: ArrayLike,
    J: ArrayLike,
    u_global: ArrayLike,
    *,
    ref: ArrayLike | None = None,
    Asy: ArrayLike | None = None,
    Asz: ArrayLike | None = None,
) -> FloatArray:
    """Internal section forces ``[N Vy Vz T My Mz]`` at both ends, shape (n, 12), N and N m.

    The convention is that of the module docstring: resultants on the +x face of a cut, so that
    with no span load ``Vy`` and ``Vz`` are constant, ``dMz/dx = -Vy`` and ``dMy/dx = Vz``.
    """
    L, R = local_axes(xyz1, xyz2, ref)
    T = transformation(R)
    k = local_stiffness(E, G, A, Iy, Iz, J, L, Asy=Asy, Asz=Asz)
    u = np.atleast_2d(np.asarray(u_global, dtype=float))
    f = np.einsum("eij,ejk,ek->ei", k, T, u)
    f[:, :6] *= -1.0
    return f


def geometric_stiffness(N: ArrayLike, L: ArrayLike, A: ArrayLike, Iy: ArrayLike, Iz: ArrayLike) -> FloatArray:
    """Geometric stiffness for an axial force ``N`` (tension positive), local axes, (n, 12, 12).

    Bending in both planes: ``N/(30 L) [36 3L -36 3L; 3L 4L^2 -3L -L^2; ...]`` (with the x-z
    plane's rotation signs); torsion: ``N Ip / (A L) [1 -1; -1 1]`` (Wagner term of a doubly
    symmetric section, ``Ip = Iy + Iz``). Axial DOFs carry no geometric stiffness.
    """
    N_, L_, A_, Iy_, Iz_ = _broadcast(N, L, A, Iy, Iz)
    n = L_.shape[0]
    g = np.zeros((n, 12, 12))
    c = N_ / (30.0 * L_)
    L2 = L_ * L_
    one = np.ones_like(L_)
    rows = [
        (36 * one, 3 * L_, -36 * one, 3 * L_),
        (3 * L_, 4 * L2, -3 * L_, -L2),
        (-36 * one, -3 * L_, 36 * one, -3 * L_),
        (3 * L_, -L2, -3 * L_, 4 * L2),
    ]
    block = np.stack([np.stack(r, axis=-1) for r in rows], axis=1) * c[:, None, None]
    _place(g, block, _XY)
    _place(g, block, _XZ, _XZ_SIGN)
    t = N_ * (Iy_ + Iz_) / (A_ * L_)
    for i, j, s in ((3, 3, 1), (9, 9, 1), (3, 9, -1), (9, 3, -1)):
        g[:, i, j] += s * t
    return g


def spring_stiffness(xyz1: ArrayLike, xyz2: ArrayLike, k: ArrayLike) -> FloatArray:
    """Axial springs between two points, global axes, (n, 6, 6) on ``[ux1 uy1 uz1 ux2 uy2 uz2]``.

    ``k`` in N/m, scalar or (n,); see `flexdyn.fem.frame2d.spring_stiffness`.
    """
    L, R = local_axes(xyz1, xyz2)
    k_ = np.broadcast_to(np.asarray(k, dtype=float), L.shape)
    e = R[:, 0, :]
    ee = k_[:, None, None] * e[:, :, None] * e[:, None, :]
    return np.block([[ee, -ee], [-ee, ee]])

"""Rotations for the spatial engine: SO(3) exponential and logarithm, their Jacobians, quaternions.

Every function is vectorised over a leading batch axis: vectors have shape (..., 3) and
matrices (..., 3, 3). Rotations are composed, never added: a configuration is updated by
``R <- R @ exp(dtheta)`` with ``dtheta`` a rotation vector in the body (material) frame.

Conventions
-----------
``hat(a) @ b == cross(a, b)``. ``exp(phi)`` is the rotation by ``|phi|`` rad about ``phi``.
The right Jacobian ``Jr`` satisfies ``exp(phi + d) ~= exp(phi) @ exp(Jr(phi) @ d)`` and the left
one ``Jl(phi) = Jr(-phi) = Jr(phi).T`` satisfies ``exp(phi + d) ~= exp(Jl(phi) @ d) @ exp(phi)``.
Quaternions are ``(w, x, y, z)`` with ``w >= 0`` after `quat_from_matrix`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "hat",
    "vee",
    "exp_so3",
    "log_so3",
    "right_jacobian",
    "right_jacobian_inv",
    "left_jacobian_inv",
    "quat_from_matrix",
    "matrix_from_quat",
    "quat_multiply",
    "rotation_about",
    "cross_rows",
    "half_angle_coefficients",
    "apply_jacobians",
    "apply_left_jacobian",
]

_SMALL = 1e-4  # below this angle (rad) the series expansions are used; their error is < 1e-17


def hat(a: ArrayLike) -> FloatArray:
    """Skew matrix of vectors, ``hat(a) @ b = a x b``; (..., 3) -> (..., 3, 3)."""
    v = np.asarray(a, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def vee(S: ArrayLike) -> FloatArray:
    """Axial vector of the skew part of matrices: ``vee(hat(a)) = a``; (..., 3, 3) -> (..., 3)."""
    m = np.asarray(S, dtype=float)
    return 0.5 * np.stack((m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]), axis=-1)


def _coefficients(phi: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``theta``, ``sin(t)/t``, ``(1 - cos t)/t^2``, ``(t - sin t)/t^3`` with series near zero."""
    t2 = np.einsum("...i,...i->...", phi, phi)
    t = np.sqrt(t2)
    small = t < _SMALL
    ts = np.where(small, 1.0, t)
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(ts)) / ts**2)
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (ts - np.sin(ts)) / ts**3)
    return t, a, b, c


def _rodrigues(p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """``c I + a hat(p) + b p p^T`` for (..., 3) vectors and (...) coefficients."""
    R = b[..., None, None] * (p[..., :, None] * p[..., None, :])
    ap = a[..., None] * p
    R[..., 0, 0] += c
    R[..., 1, 1] += c
    R[..., 2, 2] += c
    R[..., 0, 1] -= ap[..., 2]
    R[..., 1, 0] += ap[..., 2]
    R[..., 0, 2] += ap[..., 1]
    R[..., 2, 0] -= ap[..., 1]
    R[..., 1, 2] -= ap[..., 0]
    R[..., 2, 1] += ap[..., 0]
    return R


def exp_so3(phi: ArrayLike) -> FloatArray:
    """Rotation matrices ``exp(hat(phi))`` (Rodrigues); phi in rad, (..., 3) -> (..., 3, 3).

    Written as ``cos(t) I + (sin t / t) hat(phi) + (2 sin^2(t/2)/t^2) phi phi^T``: no
    cancellation, so no small-angle branch is needed (t is floored at 1e-30 rad, where the terms
    it multiplies vanish); t = 0 gives I.
    """
    p = np.asarray(phi, dtype=float)
    t2 = np.einsum("...i,...i->...", p, p)
    t = np.maximum(np.sqrt(t2), 1e-30)
    sq = np.sin(0.5 * t)
    return _rodrigues(p, np.sin(t) / t, 2.0 * sq * sq / (t * t), np.cos(t))


def log_so3(R: ArrayLike) -> FloatArray:
    """Rotation vectors (rad) of rotation matrices, the inverse of `exp_so3`; (..., 3, 3) -> (..., 3).

    ``theta = atan2(|vee(R - R^T)|/2, (tr R - 1)/2)``, accurate from 0 up to about 3 rad; closer
    to pi the axis is taken from the unit quaternion (Shepperd's method).
    """
    m = np.asarray(R, dtype=float)
    v = vee(m)
    s = np.sqrt(np.einsum("...i,...i->...", v, v))
    c = 0.5 * (m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2] - 1.0)
    theta = np.arctan2(s, c)
    # theta / s -> 1 as s -> 0 (and v = 0 at s = 0)
    out = v * (theta / np.maximum(s, 1e-300) + (s == 0.0))[..., None]
    near_pi = c < -0.99
    if np.any(near_pi):
        q = quat_from_matrix(m[near_pi])
        w = q[..., 0]
        u = q[..., 1:]
        su = np.linalg.norm(u, axis=-1)
        out[near_pi] = u * (2.0 * np.arctan2(su, w) / su)[..., None]
    return np.asarray(out, dtype=float)


def right_jacobian(phi: ArrayLike) -> FloatArray:
    """Right Jacobian of SO(3): ``Jr = I - b hat(phi) + c hat(phi)^2``, (..., 3) -> (..., 3, 3)."""
    p = np.asarray(phi, dtype=float)
    _, _, b, c = _coefficients(p)
    P = hat(p)
    return np.eye(3) - b[..., None, None] * P + c[..., None, None] * (P @ P)


def _inverse_coefficient(phi: FloatArray) -> FloatArray:
    t2 = np.einsum("...i,...i->...", phi, phi)
    t = np.sqrt(t2)
    small = t < _SMALL
    ts = np.where(small, 1.0, t)
    return np.where(small, 1.0 / 12.0 + t2 / 720.0, 1.0 / ts**2 - (1.0 + np.cos(ts)) / (2.0 * ts * np.sin(ts)))


def right_jacobian_inv(phi: ArrayLike) -> FloatArray:
    """Inverse right Jacobian, ``I + hat(phi)/2 + d hat(phi)^2``; valid for |phi| < 2 pi."""
    p = np.asarray(phi, dtype=float)
    d = _inverse_coefficient(p)
    P = hat(p)
    return np.eye(3) + 0.5 * P + d[..., None, None] * (P @ P)


def left_jacobian_inv(phi: ArrayLike) -> FloatArray:
    """Inverse left Jacobian, ``Jr_inv(-phi) = Jr_inv(phi).T``."""
    p = np.asarray(phi, dtype=float)
    d = _inverse_coefficient(p)
    P = hat(p)
    return np.eye(3) - 0.5 * P + d[..., None, None] * (P @ P)


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def cross_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross products of (..., 3) arrays (cheaper than `numpy.cross` for small batches)."""
    return np.asarray(a[..., _I1] * b[..., _I2] - a[..., _I2] * b[..., _I1])


def apply_jacobians(phi: FloatArray, g: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(Jr_inv(phi) g, Jl_inv(phi) g)`` for (n, 3) arrays, without forming the matrices."""
    d = _inverse_coefficient(phi)[..., None]
    pg = cross_rows(phi, g)
    ppg = d * cross_rows(phi, pg)
    return g + 0.5 * pg + ppg, g - 0.5 * pg + ppg


def apply_left_jacobian(phi: FloatArray, g: FloatArray) -> FloatArray:
    """``Jl(phi) g = Jr(phi)^T g = g + b phi x g + c phi x (phi x g)`` for (n, 3) arrays."""
    _, _, b, c = _coefficients(phi)
    pg = cross_rows(phi, g)
    return g + b[..., None] * pg + c[..., None] * cross_rows(phi, pg)


def half_angle_coefficients(psi: FloatArray) -> tuple[FloatArray, ...]:
    """Coefficients shared by ``exp(psi/2)``, ``Jl(psi/2)`` and ``Jr_inv(psi)`` (one trig evaluation).

    Returns ``(a, b, c, k, d)`` with ``h = |psi|/2``: ``exp(psi/2) = c I + a hat(psi/2) +
    b (psi/2)(psi/2)^T`` (``a = sin h/h``, ``b = (1 - cos h)/h^2``, ``c = cos h``),
    ``Jl(psi/2) g = g + b (psi/2) x g + k (psi/2) x ((psi/2) x g)`` (``k = (h - sin h)/h^3``)
    and ``Jr_inv(psi) g = g + psi x g / 2 + d psi x (psi x g)`` with
    ``d = 1/t^2 - cot(t/2)/(2 t)``, ``t = |psi|``. Branch-free: ``a`` and ``b`` (which multiply
    terms linear in psi) are free of cancellation; the cancellation in ``k`` and ``d`` (absolute
    error ~eps/t^2) multiplies terms of size t^2.
    """
    t = np.maximum(np.sqrt(np.einsum("...i,...i->...", psi, psi)), 1e-30)
    h = 0.5 * t
    sh, ch, sq = np.sin(h), np.cos(h), np.sin(0.5 * h)
    a = sh / h
    b = 2.0 * sq * sq / (h * h)  # (1 - cos h)/h^2 without cancellation: it also multiplies hat()
    k = (h - sh) / (h * h * h)
    d = 1.0 / (t * t) - ch / (sh * 2.0 * t)
    return a, b, ch, k, d


def quat_from_matrix(R: ArrayLike) -> FloatArray:
    """Unit quaternions ``(w, x, y, z)``, ``w >= 0``, of rotation matrices (Shepperd), (..., 3, 3) -> (..., 4)."""
    m = np.asarray(R, dtype=float)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    diag = np.stack((tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]), axis=-1)
    k = np.argmax(diag, axis=-1)
    q = np.zeros(m.shape[:-2] + (4,))
    # each branch divides by the largest of the four candidates, so it never loses precision
    w_br = k == 0
    s = np.sqrt(np.maximum(1.0 + tr, 1e-300)) * 2.0
    q0 = np.stack((0.25 * s, (m[..., 2, 1] - m[..., 1, 2]) / s, (m[..., 0, 2] - m[..., 2, 0]) / s,
                   (m[..., 1, 0] - m[..., 0, 1]) / s), axis=-1)
    s1 = np.sqrt(np.maximum(1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2], 1e-300)) * 2.0
    q1 = np.stack(((m[..., 2, 1] - m[..., 1, 2]) / s1, 0.25 * s1, (m[..., 0, 1] + m[..., 1, 0]) / s1,
                   (m[..., 0, 2] + m[..., 2, 0]) / s1), axis=-1)
    s2 = np.sqrt(np.maximum(1.0 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2], 1e-300)) * 2.0
    q2 = np.stack(((m[..., 0, 2] - m[..., 2, 0]) / s2, (m[..., 0, 1] + m[..., 1, 0]) / s2, 0.25 * s2,
                   (m[..., 1, 2] + m[..., 2, 1]) / s2), axis=-1)
    s3 = np.sqrt(np.maximum(1.0 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2], 1e-300)) * 2.0
    q3 = np.stack(((m[..., 1, 0] - m[..., 0, 1]) / s3, (m[..., 0, 2] + m[..., 2, 0]) / s3,
                   (m[..., 1, 2] + m[..., 2, 1]) / s3, 0.25 * s3), axis=-1)
    q = np.where(w_br[..., None], q0, np.where((k == 1)[..., None], q1, np.where((k == 2)[..., None], q2, q3)))
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    return np.asarray(q / np.linalg.norm(q, axis=-1, keepdims=True), dtype=float)


def matrix_from_quat(q: ArrayLike) -> FloatArray:
    """Rotation matrices of (not necessarily unit) quaternions ``(w, x, y, z)``, (..., 4) -> (..., 3, 3)."""
    u = np.asarray(q, dtype=float)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    w, x, y, z = (u[..., i] for i in range(4))
    R = np.empty(u.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quat_multiply(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product ``p q`` (the rotation ``q`` followed by ``p``), (..., 4)."""
    a = np.asarray(p, dtype=float)
    b = np.asarray(q, dtype=float)
    w1, x1, y1, z1 = (a[..., i] for i in range(4))
    w2, x2, y2, z2 = (b[..., i] for i in range(4))
    return np.stack((
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ), axis=-1)


def rotation_about(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Rotation by ``angle`` rad about the (normalised) ``axis``; broadcasts, returns (..., 3, 3)."""
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return exp_so3(n * np.asarray(angle, dtype=float)[..., None])

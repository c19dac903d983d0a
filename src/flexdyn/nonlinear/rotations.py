"""SO(3) helpers, vectorised over leading axes: hat, exp, log and the right Jacobian.

Rotations are updated by composition ``R <- R exp(hat(psi))`` with body-frame increments ``psi``
(rad); they are never added.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def hat(v: FloatArray) -> FloatArray:
    """Skew matrices (..., 3, 3) of vectors (..., 3): hat(a) b = a x b."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def _coefficients(th: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """sin(t)/t, (1 - cos t)/t^2, (t - sin t)/t^3 with series near 0."""
    if th.size and float(th.min()) >= 1e-4:
        s, c = np.sin(th), np.cos(th)
        return s / th, (1.0 - c) / th**2, (th - s) / th**3
    small = th < 1e-4
    ts = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ts)) / ts**2)
    c = np.where(small, 1.0 / 6.0 - th**2 / 120.0, (ts - np.sin(ts)) / ts**3)
    return a, b, c


def exp_so3(v: FloatArray) -> FloatArray:
    """Rotation matrices exp(hat(v)) (Rodrigues), (..., 3, 3)."""
    th = np.linalg.norm(v, axis=-1)
    a, b, _ = _coefficients(th)
    K = hat(v)
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def log_so3(R: FloatArray) -> FloatArray:
    """Rotation vectors (..., 3) with exp(hat(v)) = R, |v| <= pi."""
    tr = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(tr)
    w = np.stack((R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]), axis=-1)
    small = th < 1e-6
    s = np.where(small, 1.0, np.sin(th))
    factor = np.where(small, 0.5 + th**2 / 12.0, th / (2.0 * s))
    v = factor[..., None] * w
    near_pi = th > np.pi - 1e-6
    if np.any(near_pi):
        # axis from the symmetric part when sin(theta) ~ 0
        for idx in zip(*np.nonzero(near_pi)) if R.ndim > 2 else [()]:
            Rm = R[idx]
            B = (Rm + np.eye(3)) / 2.0
            k = int(np.argmax(np.diag(B)))
            axis = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
            v[idx] = np.pi * axis
    return np.asarray(v, dtype=float)


def right_jacobian(v: FloatArray) -> FloatArray:
    """T(v) with exp(hat(v + dv)) = exp(hat(v)) exp(hat(T(v) dv)) to first order, (..., 3, 3)."""
    th = np.linalg.norm(v, axis=-1)
    _, b, c = _coefficients(th)
    K = hat(v)
    return np.eye(3) - b[..., None, None] * K + c[..., None, None] * (K @ K)


def right_jacobian_inverse(v: FloatArray) -> FloatArray:
    """T(v)^-1, (..., 3, 3)."""
    th = np.linalg.norm(v, axis=-1)
    small = th < 1e-4
    ts = np.where(small, 1.0, th)
    d = np.where(small, 1.0 / 12.0 + th**2 / 720.0, 1.0 / ts**2 - (1.0 + np.cos(ts)) / (2.0 * ts * np.sin(np.where(small, 1.0, ts))))
    K = hat(v)
    return np.eye(3) + 0.5 * K + d[..., None, None] * (K @ K)

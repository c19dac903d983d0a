"""Forward kinematics and Jacobians of serial chains of revolute and prismatic joints (standard D-H).

Every function is vectorised: the joint variables ``q`` may have any leading shape
``batch + (n,)`` (for example ``(n_t, n)`` for a time history), and the results carry the same
leading shape. See `flexdyn.model.serial_arm` for the D-H convention:

    A_i(q_i) = Rz(theta_offset_i + q_i) . Tz(d_i) . Tx(a_i) . Rx(alpha_i)    (revolute)
    A_i(q_i) = Rz(theta_offset_i) . Tz(d_i + q_i) . Tx(a_i) . Rx(alpha_i)    (prismatic)
    T_0 = I,  T_i = T_{i-1} . A_i   (pose of frame i in the base frame).

Joint ``i`` (1-based) turns about, or slides along, ``z_{i-1}``, the third column of ``T_{i-1}``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexdyn.model.serial_arm import DHTable

FloatArray = NDArray[np.float64]

__all__ = [
    "dh_transforms",
    "forward_kinematics",
    "point_positions",
    "geometric_jacobian",
    "point_jacobians",
]


def dh_transforms(dh: DHTable, q: FloatArray) -> FloatArray:
    """The link transforms ``A_i(q_i)``.

    Parameters
    ----------
    dh
        D-H table of ``n`` joints.
    q
        Joint variables, rad (prismatic: m), shape ``batch + (n,)``.

    Returns
    -------
    ndarray
        Homogeneous transforms, shape ``batch + (n, 4, 4)``.
    """
    q = np.asarray(q, dtype=float)
    slide = dh.is_prismatic
    theta = np.where(slide, 0.0, q) + dh.theta_offset
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(dh.alpha), np.sin(dh.alpha)
    ca = np.broadcast_to(ca, theta.shape)
    sa = np.broadcast_to(sa, theta.shape)
    a = np.broadcast_to(dh.a, theta.shape)
    d = np.where(slide, q, 0.0) + dh.d
    out = np.zeros(theta.shape + (4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st * ca
    out[..., 0, 2] = st * sa
    out[..., 0, 3] = a * ct
    out[..., 1, 0] = st
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -ct * sa
    out[..., 1, 3] = a * st
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = d
    out[..., 3, 3] = 1.0
    return out


def forward_kinematics(dh: DHTable, q: FloatArray) -> FloatArray:
    """Poses of all frames 0..n in the base frame.

    Parameters
    ----------
    dh
        D-H table of ``n`` joints.
    q
        Joint variables, rad (prismatic: m), shape ``batch + (n,)``.

    Returns
    -------
    ndarray
        ``T_i``, shape ``batch + (n + 1, 4, 4)``; ``T_0`` is the identity.
    """
    a_mats = dh_transforms(dh, q)
    batch = a_mats.shape[:-3]
    n = dh.n_joints
    frames = np.empty(batch + (n + 1, 4, 4))
    frames[..., 0, :, :] = np.eye(4)
    for i in range(n):
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ a_mats[..., i, :, :]
    return frames


def point_positions(frames: FloatArray, frame_index: int, local_point: FloatArray) -> FloatArray:
    """Base-frame position of a point fixed in frame ``frame_index``.

    Parameters
    ----------
    frames
        Output of `forward_kinematics`, shape ``batch + (n + 1, 4, 4)``.
    frame_index
        0..n.
    local_point
        Coordinates in that frame, m, shape (3,).

    Returns
    -------
    ndarray
        Positions, m, shape ``batch + (3,)``.
    """
    T = frames[..., frame_index, :, :]
    return T[..., :3, :3] @ np.asarray(local_point, dtype=float) + T[..., :3, 3]


def geometric_jacobian(
    dh: DHTable, q: FloatArray, local_point: FloatArray | None = None, frame_index: int | None = None
) -> FloatArray:
    """Geometric Jacobian of a point fixed in a frame.

    Parameters
    ----------
    dh
        D-H table of ``n`` joints.
    q
        Joint variables, rad (prismatic: m), shape ``batch + (n,)``.
    local_point
        The point in frame ``frame_index``, m, shape (3,); default the frame's origin.
    frame_index
        Frame the point is fixed in, 0..n; default n (the last link).

    Returns
    -------
    ndarray
        ``J``, shape ``batch + (6, n)``: rows 0-2 map joint rates to the point's velocity (m/s per
        rad/s or per m/s), rows 3-5 to the frame's angular velocity (rad/s per rad/s), both in
        base axes. Columns of joints beyond ``frame_index`` are zero.

    Notes
    -----
    For revolute joint ``j`` (1-based) the columns are ``z_{j-1} x (p - o_{j-1})`` and ``z_{j-1}``;
    for a prismatic one ``z_{j-1}`` and 0.
    """
    frames = forward_kinematics(dh, q)
    n = dh.n_joints
    k = n if frame_index is None else int(frame_index)
    if not 0 <= k <= n:
        raise ValueError(f"frame_index = {frame_index} must lie in 0..{n}")
    p = point_positions(frames, k, np.zeros(3) if local_point is None else local_point)
    return _jacobian_from_frames(frames, p, k, dh.is_prismatic)


def _jacobian_from_frames(frames: FloatArray, p: FloatArray, k: int, prismatic: NDArray[np.bool_]) -> FloatArray:
    n = frames.shape[-3] - 1
    z = frames[..., :n, :3, 2]  # batch + (n, 3): z_{j-1} for j = 1..n
    o = frames[..., :n, :3, 3]
    jac = np.zeros(frames.shape[:-3] + (6, n))
    slide = prismatic[:, None]
    lin = np.where(slide, z, np.cross(z, p[..., None, :] - o))  # batch + (n, 3)
    mask = (np.arange(n) < k)[:, None]
    jac[..., :3, :] = np.swapaxes(lin * mask, -1, -2)
    jac[..., 3:, :] = np.swapaxes(np.where(slide, 0.0, z) * mask, -1, -2)
    return jac


def point_jacobians(frames: FloatArray, local_points: FloatArray, prismatic: NDArray[np.bool_] | None = None
                    ) -> tuple[FloatArray, FloatArray]:
    """Jacobians of one point per link (e.g. the centres of mass), from precomputed frames.

    Parameters
    ----------
    frames
        Output of `forward_kinematics`, shape ``batch + (n + 1, 4, 4)``.
    local_points
        Point ``i`` in frame ``i`` (1..n), m, shape (n, 3).
    prismatic
        Which joints are prismatic, (n,) bool (`DHTable.is_prismatic`); default none.

    Returns
    -------
    positions
        Base-frame positions, m, shape ``batch + (n, 3)``.
    jacobians
        Their geometric Jacobians, shape ``batch + (n, 6, n)`` (link ``i`` is moved by joints 1..i).
    """
    n = frames.shape[-3] - 1
    local_points = np.asarray(local_points, dtype=float)
    R = frames[..., 1:, :3, :3]
    positions = np.einsum("...ij,...j->...i", R, np.broadcast_to(local_points, R.shape[:-1])) + frames[..., 1:, :3, 3]
    slide = np.zeros(n, dtype=bool) if prismatic is None else np.asarray(prismatic, dtype=bool)
    jacs = np.stack([_jacobian_from_frames(frames, positions[..., i, :], i + 1, slide) for i in range(n)], axis=-3)
    return positions, jacs

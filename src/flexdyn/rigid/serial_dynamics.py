"""Rigid-body dynamics of serial arms: Newton-Euler inverse dynamics and a Lagrangian check.

Two independent routes to the joint torques ``tau`` of the equation of motion

    M(q) qdd + C(q, qd) qd + g(q) = tau,

1. `inverse_dynamics_rnea`: the recursive Newton-Euler algorithm (velocities and accelerations
   outwards, forces and moments inwards), with gravity entered as an upward base acceleration;
2. `inverse_dynamics_lagrange`: the mass matrix assembled from the link Jacobians
   ``M = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i``, the Coriolis/centrifugal vector from
   the Christoffel symbols of M (its partial derivatives by central differences), and the gravity
   vector ``g = -sum_i m_i Jv_i^T g_vec`` (the gradient of the potential ``V = -sum m_i g_vec . p_ci``).

Sign conventions: ``tau_i`` is the torque the actuator of joint ``i`` applies to link ``i`` about
``z_{i-1}`` (positive in the positive joint sense; for a prismatic joint the force along
``z_{i-1}``, N); ``gravity`` is the acceleration vector, e.g.
``(0, 0, -9.81)`` m/s^2. Every function is vectorised over leading (time) axes of ``q``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexdyn.kinematics.serial import forward_kinematics, point_jacobians, point_positions
from flexdyn.model.serial_arm import SerialArm
from flexdyn.results import SimulationResult, SolverStats

FloatArray = NDArray[np.float64]

__all__ = [
    "inverse_dynamics_rnea",
    "mass_matrix",
    "gravity_vector",
    "coriolis_vector",
    "inverse_dynamics_lagrange",
    "kinetic_energy",
    "potential_energy",
    "tool_path",
    "simulate_serial_rigid",
]


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product over the last axis (lighter than ``np.cross`` for small batches)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _matvec(m: FloatArray, v: FloatArray) -> FloatArray:
    return (m @ v[..., None])[..., 0]


def _as_batch(q: FloatArray, n: int, what: str) -> FloatArray:
    arr = np.asarray(q, dtype=float)
    if arr.shape[-1:] != (n,):
        raise ValueError(f"{what} must have a last axis of length {n} (one value per joint), got shape {arr.shape}")
    return arr


def inverse_dynamics_rnea(
    arm: SerialArm, q: FloatArray, qd: FloatArray, qdd: FloatArray, *, gravity: FloatArray | None = None
) -> FloatArray:
    """Joint torques by the recursive Newton-Euler algorithm.

    Parameters
    ----------
    arm
        The arm (D-H table and link mass properties).
    q, qd, qdd
        Joint angles (rad), rates (rad/s) and accelerations (rad/s^2), shape ``batch + (n,)``.
    gravity
        Gravitational acceleration in base axes, m/s^2; default ``arm.gravity``.

    Returns
    -------
    ndarray
        Joint torques, N m, shape ``batch + (n,)``.

    Notes
    -----
    All vectors are in base axes. Outward for link i: ``w_i = w_{i-1} + z_{i-1} qd_i``,
    ``dw_i = dw_{i-1} + z_{i-1} qdd_i + w_{i-1} x z_{i-1} qd_i``, origin acceleration
    ``a_i = a_{i-1} + dw_i x r_i + w_i x (w_i x r_i)`` (``r_i = o_i - o_{i-1}``, ``a_0 = -gravity``),
    centre-of-mass acceleration likewise. A prismatic joint keeps ``w_i = w_{i-1}``,
    ``dw_i = dw_{i-1}`` and adds the sliding terms ``2 w_i x z_{i-1} qd_i + z_{i-1} qdd_i`` to
    ``a_i``. Inward: ``f_i = m_i a_ci + f_{i+1}``,
    ``n_i = I_i dw_i + w_i x I_i w_i + (c_i - o_{i-1}) x m_i a_ci + n_{i+1} + r_i x f_{i+1}``
    (moments about ``o_{i-1}``), ``tau_i = z_{i-1} . n_i`` (prismatic: the force
    ``z_{i-1} . f_i``, N).
    """
    n = arm.n_joints
    q = _as_batch(q, n, "q")
    qd = _as_batch(qd, n, "qd")
    qdd = _as_batch(qdd, n, "qdd")
    q, qd, qdd = np.broadcast_arrays(q, qd, qdd)
    g = arm.gravity if gravity is None else np.asarray(gravity, dtype=float)
    masses, coms, inertias = arm.inertial_arrays()
    frames = forward_kinematics(arm.dh, q)
    batch = q.shape[:-1]
    z = frames[..., :, :3, 2]
    o = frames[..., :, :3, 3]
    R = frames[..., :, :3, :3]

    w = np.zeros(batch + (3,))
    dw = np.zeros(batch + (3,))
    acc = np.broadcast_to(-g, batch + (3,)).copy()
    forces = []
    moments_c = []  # inertial moment about the centre of mass, base axes
    lever_c = []
    slide = arm.dh.is_prismatic
    for i in range(n):
        zi = z[..., i, :]
        r = o[..., i + 1, :] - o[..., i, :]
        if slide[i]:  # frame i slides along z_{i-1}: r grows at qd_i along it, w is carried over
            acc = (acc + _cross(dw, r) + _cross(w, _cross(w, r)) + 2.0 * _cross(w, zi) * qd[..., i, None]
                   + zi * qdd[..., i, None])
        else:
            w_prev = w
            w = w_prev + zi * qd[..., i, None]
            dw = dw + zi * qdd[..., i, None] + _cross(w_prev, zi) * qd[..., i, None]
            acc = acc + _cross(dw, r) + _cross(w, _cross(w, r))
        Ri = R[..., i + 1, :, :]
        rc = Ri @ coms[i]  # centre of mass relative to o_i
        a_c = acc + _cross(dw, rc) + _cross(w, _cross(w, rc))
        I_world = Ri @ inertias[i] @ np.swapaxes(Ri, -1, -2)
        Iw = _matvec(I_world, w)
        N = _matvec(I_world, dw) + _cross(w, Iw)
        forces.append(masses[i] * a_c)
        moments_c.append(N)
        lever_c.append(r + rc)  # c_i - o_{i-1}

    tau = np.zeros(batch + (n,))
    f_next = np.zeros(batch + (3,))
    n_next = np.zeros(batch + (3,))
    for i in range(n - 1, -1, -1):
        r = o[..., i + 1, :] - o[..., i, :]
        f_i = forces[i] + f_next
        n_i = moments_c[i] + _cross(lever_c[i], forces[i]) + n_next + _cross(r, f_next)
        tau[..., i] = np.sum(z[..., i, :] * (f_i if slide[i] else n_i), axis=-1)
        f_next, n_next = f_i, n_i
    return tau


def _link_jacobians(arm: SerialArm, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    masses, coms, inertias = arm.inertial_arrays()
    frames = forward_kinematics(arm.dh, q)
    positions, jacs = point_jacobians(frames, coms, arm.dh.is_prismatic)
    return frames, positions, jacs


def mass_matrix(arm: SerialArm, q: FloatArray) -> FloatArray:
    """Joint-space mass matrix ``M(q)`` from the link Jacobians, kg m^2, shape ``batch + (n, n)``.

    ``M = sum_i m_i Jv_i^T Jv_i + Jw_i^T (R_i I_i R_i^T) Jw_i`` with ``Jv_i`` the Jacobian of
    link i's centre of mass and ``Jw_i`` its angular Jacobian.
    """
    q = _as_batch(q, arm.n_joints, "q")
    masses, _, inertias = arm.inertial_arrays()
    frames, _, jacs = _link_jacobians(arm, q)
    Jv = jacs[..., :3, :]
    Jw = jacs[..., 3:, :]
    R = frames[..., 1:, :3, :3]
    I_world = R @ inertias @ np.swapaxes(R, -1, -2)
    M = np.einsum("i,...iaj,...iak->...jk", masses, Jv, Jv)
    M += np.einsum("...iaj,...iab,...ibk->...jk", Jw, I_world, Jw)
    return 0.5 * (M + np.swapaxes(M, -1, -2))


def potential_energy(arm: SerialArm, q: FloatArray, *, gravity: FloatArray | None = None) -> FloatArray:
    """Gravitational potential ``V = -sum_i m_i gravity . p_ci``, J, shape ``batch``."""
    q = _as_batch(q, arm.n_joints, "q")
    g = arm.gravity if gravity is None else np.asarray(gravity, dtype=float)
    masses, coms, _ = arm.inertial_arrays()
    frames = forward_kinematics(arm.dh, q)
    p = np.stack([point_positions(frames, i + 1, coms[i]) for i in range(arm.n_joints)], axis=-2)
    return -np.einsum("i,...ia,a->...", masses, p, g)


def gravity_vector(arm: SerialArm, q: FloatArray, *, gravity: FloatArray | None = None) -> FloatArray:
    """Generalised gravity forces ``g(q) = dV/dq = -sum_i m_i Jv_i^T gravity``, N m, ``batch + (n,)``."""
    q = _as_batch(q, arm.n_joints, "q")
    g = arm.gravity if gravity is None else np.asarray(gravity, dtype=float)
    masses, _, _ = arm.inertial_arrays()
    _, _, jacs = _link_jacobians(arm, q)
    return -np.einsum("i,...iaj,a->...j", masses, jacs[..., :3, :], g)


def mass_matrix_derivatives(arm: SerialArm, q: FloatArray, *, step: float = 1e-6) -> FloatArray:
    """``dM/dq_k`` by central differences, shape ``batch + (n, n, n)`` (last axis k).

    The truncation error is ``step^2/6 |d^3M/dq^3|`` and the round-off ``~eps |M| / step``; with
    ``step = 1e-6`` both are below ``1e-9 |M|``.
    """
    q = _as_batch(q, arm.n_joints, "q")
    n = arm.n_joints
    eye = np.eye(n) * step
    plus = mass_matrix(arm, q[..., None, :] + eye)  # batch + (k, n, n)
    minus = mass_matrix(arm, q[..., None, :] - eye)
    dM = (plus - minus) / (2.0 * step)
    return np.moveaxis(dM, -3, -1)


def coriolis_vector(arm: SerialArm, q: FloatArray, qd: FloatArray, *, step: float = 1e-6) -> FloatArray:
    """Coriolis and centrifugal torques ``C(q, qd) qd`` from the Christoffel symbols of M, N m.

    ``(C qd)_i = sum_jk c_ijk qd_j qd_k`` with ``c_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2``.
    """
    q = _as_batch(q, arm.n_joints, "q")
    qd = _as_batch(qd, arm.n_joints, "qd")
    dM = mass_matrix_derivatives(arm, q, step=step)  # [..., i, j, k] = dM_ij / dq_k
    christoffel = 0.5 * (dM + np.swapaxes(dM, -1, -2) - np.moveaxis(dM, -1, -3))
    return np.einsum("...ijk,...j,...k->...i", christoffel, qd, qd)


def inverse_dynamics_lagrange(
    arm: SerialArm, q: FloatArray, qd: FloatArray, qdd: FloatArray, *, step: float = 1e-6
) -> FloatArray:
    """Joint torques ``M qdd + C qd + g`` from the Lagrangian quantities (independent of RNEA), N m."""
    q = _as_batch(q, arm.n_joints, "q")
    M = mass_matrix(arm, q)
    return (
        np.einsum("...ij,...j->...i", M, np.asarray(qdd, dtype=float))
        + coriolis_vector(arm, q, qd, step=step)
        + gravity_vector(arm, q)
    )


def kinetic_energy(arm: SerialArm, q: FloatArray, qd: FloatArray) -> FloatArray:
    """``T = qd^T M(q) qd / 2``, J, shape ``batch``."""
    M = mass_matrix(arm, q)
    qd = np.asarray(qd, dtype=float)
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, M, qd)


def tool_path(arm: SerialArm, q: FloatArray) -> FloatArray:
    """Base-frame positions of the arm's tool point (stick tip), m, shape ``batch + (3,)``."""
    q = _as_batch(q, arm.n_joints, "q")
    frames = forward_kinematics(arm.dh, q)
    return point_positions(frames, arm.n_joints, arm.tool)


def simulate_serial_rigid(arm: SerialArm, *, n_samples: int = 401) -> SimulationResult:
    """Rigid-body run of a serial arm following its joint laws, as a `SimulationResult`.

    Parameters
    ----------
    arm
        The arm; sampled from 0 to ``arm.end_time`` on a grid that contains ``arm.move_time``.
    n_samples
        Number of time samples (>= 3).

    Returns
    -------
    SimulationResult
        Method ``"rigid"`` with ``joint_angle:<j>`` (rad), ``joint_velocity:<j>`` (rad/s),
        ``joint_acceleration:<j>`` (rad/s^2), ``joint_torque:<j>`` (N m, RNEA, gravity included)
        of revolute joints; ``joint_position:<j>`` (m), ``joint_velocity:<j>`` (m/s),
        ``joint_acceleration:<j>`` (m/s^2), ``joint_force:<j>`` (N) of prismatic ones;
        ``point:<link>.end`` (D-H frame origins, m) and ``point:tip`` (tool point, m).
    """
    import time as _time

    start = _time.perf_counter()
    t = arm.time_grid(n_samples)
    q, qd, qdd = arm.joint_motion(t)
    tau = inverse_dynamics_rnea(arm, q, qd, qdd)
    frames = forward_kinematics(arm.dh, q)
    signals: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    slide = arm.dh.is_prismatic
    for j, law in enumerate(arm.joint_laws):
        kinds = ((("joint_position", q, "m"), ("joint_velocity", qd, "m/s"), ("joint_acceleration", qdd, "m/s^2"),
                  ("joint_force", tau, "N")) if slide[j] else
                 (("joint_angle", q, "rad"), ("joint_velocity", qd, "rad/s"), ("joint_acceleration", qdd, "rad/s^2"),
                  ("joint_torque", tau, "N m")))
        for kind, values, unit in kinds:
            signals[f"{kind}:{law.name}"] = values[:, j]
            units[f"{kind}:{law.name}"] = unit
    for i, link in enumerate(arm.links):
        signals[f"point:{link.name}.end"] = frames[:, i + 1, :3, 3]
        units[f"point:{link.name}.end"] = "m"
    signals["point:tip"] = point_positions(frames, arm.n_joints, arm.tool)
    units["point:tip"] = "m"
    stats = SolverStats(steps=len(t), wall_time_s=_time.perf_counter() - start, message="closed-form joint laws, RNEA")
    return SimulationResult(method="rigid", time=t, signals=signals, units=units,
                            meta={"model": arm.name, "move_time_s": arm.move_time, "end_time_s": arm.end_time}, stats=stats)

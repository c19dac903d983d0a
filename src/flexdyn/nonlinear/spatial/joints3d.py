"""Spatial joint constraints between two nodes (or a node and ground), Lie-group Jacobians.

A node has a position ``x`` (global, m) and a rotation ``R`` (columns: its body axes); its
velocity coordinates are ``(xdot, W)`` with ``W`` the angular velocity in the body frame, so a
Jacobian row is ``dg = J_x . dx + J_theta . dtheta`` with ``R -> R exp(dtheta)``. Ground is a
node with ``x = 0``, ``R = I`` that never moves.

Rows of one joint (``p_a = x_a + R_a d_a`` and ``p_b = x_b + R_b d_b`` the two anchor points;
``d`` body-frame offsets; ``n`` the joint axis, ``u`` and ``w = n x u`` two unit vectors normal
to it, all three stored in each body's frame at the reference pose):

- position (3 rows, clamp and revolute): ``p_b - p_a = 0``;
- clamp orientation (3 rows): ``log(C^T R_a^T R_b) = 0`` with ``C = R_a0^T R_b0``;
- revolute axis (2 rows): ``(R_a u_a).(R_b n_b) = 0`` and ``(R_a w_a).(R_b n_b) = 0``;
- prescribed angle (1 row): ``cos(phi) (R_a w_a).(R_b u_b) - sin(phi) (R_a u_a).(R_b u_b)
  = sin(theta - phi) = 0``, where ``theta`` is the rotation of ``b`` relative to ``a`` about the
  axis since the reference pose (right-handed about ``n``) and ``phi(t)`` the signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.model.signals import Signal
from flexdyn.nonlinear.spatial import kernels3d
from flexdyn.nonlinear.spatial.rotations import hat, left_jacobian_inv, log_so3, right_jacobian_inv

FloatArray = NDArray[np.float64]

__all__ = ["JointConstraint", "normal_pair"]


def normal_pair(n: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors ``u``, ``w = n x u`` completing the unit vector ``n`` to a right-handed basis."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, n)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


@dataclass(slots=True, kw_only=True)
class JointConstraint:
    """One joint's constraint rows (see the module docstring).

    ``node_a = None`` means ground; ``d_a`` is then the ground point (global). ``kind`` is
    ``"clamp"`` or ``"revolute"``; ``signal`` is the prescribed angle of a driven revolute.
    ``row`` is the index of the joint's first Lagrange row.
    """

    name: str
    kind: str
    node_a: int | None
    node_b: int
    d_a: FloatArray
    d_b: FloatArray
    C: FloatArray  # R_a0^T R_b0
    n_a: FloatArray
    n_b: FloatArray
    u_a: FloatArray
    u_b: FloatArray
    w_a: FloatArray
    signal: Signal | None
    row: int = 0

    @property
    def n_rows(self) -> int:
        if self.kind == "clamp":
            return 6
        return 5 + (1 if self.signal is not None else 0)

    def row_names(self) -> list[str]:
        names = ["position x", "position y", "position z"]
        if self.kind == "clamp":
            names += ["rotation 1", "rotation 2", "rotation 3"]
        else:
            names += ["axis alignment 1", "axis alignment 2"]
            if self.signal is not None:
                names.append("prescribed angle")
        return names

    def _frames(self, x: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        if self.node_a is None:
            xa, Ra = np.zeros(3), np.eye(3)
        else:
            xa, Ra = x[self.node_a], R[self.node_a]
        return xa, Ra, x[self.node_b], R[self.node_b]

    def angle(self, x: FloatArray, R: FloatArray) -> float:
        """Relative rotation of ``b`` about the axis since the reference pose, rad in (-pi, pi]."""
        _, Ra, _, Rb = self._frames(x, R)
        ub = Rb @ self.u_b
        return math.atan2(float((Ra @ self.w_a) @ ub), float((Ra @ self.u_a) @ ub))

    def axis_global(self, R: FloatArray) -> FloatArray:
        """The joint axis in global coordinates (carried by ``a``)."""
        Ra = np.eye(3) if self.node_a is None else R[self.node_a]
        return np.asarray(Ra @ self.n_a)

    def evaluate(
        self, x: FloatArray, R: FloatArray, t: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Values (k,) and Jacobian blocks on node a (k, 6) and node b (k, 6) of this joint's rows.

        Uses ``a^T R hat(b) = ((R^T a) x b)^T`` for the rotation columns.
        """
        xa, Ra, xb, Rb = self._frames(x, R)
        k = self.n_rows
        g = np.empty(k)
        Ja = np.zeros((k, 6))
        Jb = np.zeros((k, 6))
        pb = xb + Rb @ self.d_b
        pa = xa + Ra @ self.d_a
        g[0:3] = pb - pa
        Jb[0, 0] = Jb[1, 1] = Jb[2, 2] = 1.0
        Ja[0, 0] = Ja[1, 1] = Ja[2, 2] = -1.0
        Jb[0:3, 3:6] = -Rb @ hat(self.d_b)
        Ja[0:3, 3:6] = Ra @ hat(self.d_a)
        if self.kind == "clamp":
            rel = self.C.T @ Ra.T @ Rb
            e = log_so3(rel)
            g[3:6] = e
            Jb[3:6, 3:6] = right_jacobian_inv(e)
            Ja[3:6, 3:6] = -left_jacobian_inv(e) @ self.C.T
            return g, Ja, Jb
        nb = Rb @ self.n_b
        nb_in_a = Ra.T @ nb
        ua = Ra @ self.u_a
        wa = Ra @ self.w_a
        g[3] = ua @ nb
        g[4] = wa @ nb
        # d/dtheta_a of (R_a v).(n_b) = -((R_a^T n_b) x v);  d/dtheta_b = -((R_b^T R_a v) x n_b)
        Ja[3, 3:6] = -_cross(nb_in_a, self.u_a)
        Ja[4, 3:6] = -_cross(nb_in_a, self.w_a)
        Jb[3, 3:6] = -_cross(Rb.T @ ua, self.n_b)
        Jb[4, 3:6] = -_cross(Rb.T @ wa, self.n_b)
        if self.signal is not None:
            phi = self.signal(t)[0]
            c, s = math.cos(phi), math.sin(phi)
            ub = Rb @ self.u_b
            ub_in_a = Ra.T @ ub
            g[5] = c * (wa @ ub) - s * (ua @ ub)
            Ja[5, 3:6] = -(c * _cross(ub_in_a, self.w_a) - s * _cross(ub_in_a, self.u_a))
            Jb[5, 3:6] = -_cross(Rb.T @ (c * wa - s * ua), self.u_b)
        return g, Ja, Jb


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of two 3-vectors (cheaper than `numpy.cross` for single vectors)."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))


class JointSet:
    """All joints of a system, evaluated at once (same rows as `JointConstraint.evaluate`).

    Ground is an extra node (index ``n_nodes``) with ``x = 0``, ``R = I`` and no Jacobian columns.
    The rows are evaluated by the compiled `flexdyn.nonlinear.spatial.kernels3d.joint_rows`.
    """

    def __init__(self, joints: list[JointConstraint], n_nodes: int) -> None:
        self.joints = joints
        self.n_nodes = n_nodes
        self.n_con = sum(j.n_rows for j in joints)
        J = len(joints)
        self.ia = np.array([n_nodes if j.node_a is None else j.node_a for j in joints], dtype=np.int64)
        self.ib = np.array([j.node_b for j in joints], dtype=np.int64)
        self.d_a = np.array([j.d_a for j in joints]).reshape(J, 3)
        self.d_b = np.array([j.d_b for j in joints]).reshape(J, 3)
        self.C = np.array([j.C for j in joints]).reshape(J, 3, 3)
        self.n_b = np.array([j.n_b for j in joints]).reshape(J, 3)
        self.u_a = np.array([j.u_a for j in joints]).reshape(J, 3)
        self.w_a = np.array([j.w_a for j in joints]).reshape(J, 3)
        self.u_b = np.array([j.u_b for j in joints]).reshape(J, 3)
        self.clamp = np.array([j.kind == "clamp" for j in joints], dtype=bool)
        self.driven = [k for k, j in enumerate(joints) if j.signal is not None]
        # rotation rows l^T Q r: left vectors in a's frame, right vectors in b's frame
        self.left = np.stack((self.u_a, self.w_a, self.w_a), axis=1).reshape(J, 3, 3)
        self.right = np.stack((self.n_b, self.n_b, self.u_b), axis=1).reshape(J, 3, 3)
        # each joint's rows, one after the other
        self.n_rows = np.array([j.n_rows for j in joints], dtype=np.int64)
        self.first_row = np.concatenate(([0], np.cumsum(self.n_rows)[:-1])).astype(np.int64)

    def evaluate(self, x: FloatArray, R: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
        """Values (n_con,) and Jacobian (n_con, 6 n_nodes).

        With ``Q = R_a^T R_b`` every rotation row is ``l^T Q r`` for a vector ``l`` fixed in ``a``
        and ``r`` fixed in ``b`` (``(u_a, n_b)``, ``(w_a, n_b)`` and, for a prescribed angle,
        ``(cos(phi) w_a - sin(phi) u_a, u_b)``); its Jacobian is ``l x (Q r)`` on ``theta_a`` and
        ``-(Q^T l) x r`` on ``theta_b``.
        """
        J = len(self.joints)
        n_tan = 6 * self.n_nodes
        if J == 0:
            return np.zeros(0), np.zeros((0, n_tan))
        left = self.left.copy()
        for k in self.driven:
            sig = self.joints[k].signal
            assert sig is not None
            phi = sig(t)[0]
            left[k, 2] = math.cos(phi) * self.w_a[k] - math.sin(phi) * self.u_a[k]
        g = np.empty(self.n_con)
        G = np.zeros((self.n_con, n_tan))
        # compiled (`kernels3d.joint_rows`): the NumPy form of these rows cost 50-110 us a call
        kernels3d.joint_rows(x, R, self.ia, self.ib, self.d_a, self.d_b, self.C, left, self.right, self.clamp,
                             self.first_row, self.n_rows, g, G)
        return g, G

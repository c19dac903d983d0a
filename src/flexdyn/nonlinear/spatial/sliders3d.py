"""Spatial sliders (prismatic joints, `SliderConstraint` in a 3D model): constraint rows and
their Lie-group Jacobians.

The guide is the line through the point ``p_a = x_a + R_a d_a`` along ``e = R_a e_a`` carried by
node ``a`` (ground: ``x_a = 0``, ``R_a = I``, ``d_a`` the global guide point); ``u = R_a u_a``
and ``w = R_a w_a`` complete ``e`` to an orthonormal basis. With ``D = p_b - p_a`` and
``p_b = x_b + R_b d_b`` the slider's point on ``b``, the rows are

- on the guide (2 rows): ``u.D = 0``, ``w.D = 0``;
- no rotation relative to the guide (3 rows): ``log(C^T R_a^T R_b) = 0``, ``C = R_a0^T R_b0``
  (the rows of a clamp, `flexdyn.nonlinear.spatial.joints3d`);
- a driven slider (1 row): ``e.D - s0 - s(t) = 0``, ``s0 = e.D`` in the reference pose, so the
  signal is the displacement along the guide since the reference pose (m).

Variations (``R -> R exp(dtheta)``, body-frame ``dtheta``): ``dp_b = dx_b - R_b hat(d_b)
dtheta_b`` gives ``d(v.D)/dtheta_b = d_b x (R_b^T v)``; turning ``a`` moves both the guide point
and the vector ``v`` carried by it: ``d(v.D)/dtheta_a = v_a x (d_a + R_a^T D)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ProblemCollector
from flexdyn.model.flexible import ON_GUIDE_TOL, Anchor, SliderConstraint
from flexdyn.model.signals import Signal
from flexdyn.nonlinear.spatial.joints3d import normal_pair
from flexdyn.nonlinear.spatial.rotations import left_jacobian_inv, log_so3, right_jacobian_inv

FloatArray = NDArray[np.float64]

__all__ = ["Slider3D", "make_slider", "slider_rows", "ON_GUIDE_TOL"]



@dataclass(slots=True, kw_only=True)
class Slider3D:
    """One slider's constraint rows (see the module docstring); ``row`` is its first row."""

    name: str
    node_a: int | None
    node_b: int
    d_a: FloatArray
    d_b: FloatArray
    e_a: FloatArray
    u_a: FloatArray
    w_a: FloatArray
    C: FloatArray
    s0: float
    signal: Signal | None
    row: int = 0

    @property
    def n_rows(self) -> int:
        return 5 + (1 if self.signal is not None else 0)

    def row_names(self) -> list[str]:
        names = ["on guide 1", "on guide 2", "rotation 1", "rotation 2", "rotation 3"]
        return names + (["prescribed position"] if self.signal is not None else [])

    def _frames(self, x: FloatArray, R: FloatArray) -> tuple[FloatArray, FloatArray]:
        if self.node_a is None:
            return np.zeros(3), np.eye(3)
        return x[self.node_a], R[self.node_a]

    def motion(self, x: FloatArray, R: FloatArray, v: FloatArray) -> tuple[float, float]:
        """Displacement of ``b`` along the guide since the reference pose (m) and its rate (m/s)
        at velocities ``v`` (n_tan,)."""
        xa, Ra = self._frames(x, R)
        D = x[self.node_b] + R[self.node_b] @ self.d_b - xa - Ra @ self.d_a
        _, ja, jb = self._row(self.e_a, Ra, R[self.node_b], D, self.d_a + Ra.T @ D)
        rate = jb @ v[6 * self.node_b: 6 * self.node_b + 6]
        if self.node_a is not None:
            rate += ja @ v[6 * self.node_a: 6 * self.node_a + 6]
        return float((Ra @ self.e_a) @ D) - self.s0, float(rate)

    def _row(self, v_a: FloatArray, Ra: FloatArray, Rb: FloatArray, D: FloatArray, D_in_a: FloatArray
             ) -> tuple[float, FloatArray, FloatArray]:
        """``v.D`` for ``v = R_a v_a`` and its Jacobian rows on a and b (6,) each."""
        v = Ra @ v_a
        return (float(v @ D), np.concatenate((-v, np.cross(v_a, D_in_a))),
                np.concatenate((v, np.cross(self.d_b, Rb.T @ v))))

    def evaluate(self, x: FloatArray, R: FloatArray, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Values (k,) and Jacobian blocks on node a (k, 6) and node b (k, 6)."""
        xa, Ra = self._frames(x, R)
        Rb = R[self.node_b]
        D = x[self.node_b] + Rb @ self.d_b - xa - Ra @ self.d_a
        D_in_a = self.d_a + Ra.T @ D
        k = self.n_rows
        g = np.empty(k)
        Ja = np.zeros((k, 6))
        Jb = np.zeros((k, 6))
        vectors = [self.u_a, self.w_a] + ([self.e_a] if self.signal is not None else [])
        rows = [0, 1] + ([5] if self.signal is not None else [])
        for r, v_a in zip(rows, vectors):
            g[r], Ja[r], Jb[r] = self._row(v_a, Ra, Rb, D, D_in_a)
        if self.signal is not None:
            g[5] -= self.s0 + self.signal(t)[0]
        e = log_so3(self.C.T @ Ra.T @ Rb)
        g[2:5] = e
        Jb[2:5, 3:] = right_jacobian_inv(e)
        Ja[2:5, 3:] = -left_jacobian_inv(e) @ self.C.T
        return g, Ja, Jb


def make_slider(sc: SliderConstraint, anchor: Callable[[Anchor, ProblemCollector, str], tuple[int | None, FloatArray]],
                x0: FloatArray, R0: FloatArray, length_scale: float, pc: ProblemCollector) -> Slider3D | None:
    """The rows of ``sc`` on the discretised system (``anchor`` resolves an `Anchor` to a node
    and a body-frame offset); problems (an unknown body, ``b`` off its guide) go to ``pc``."""
    nb, db = anchor(sc.b, pc, f"slider '{sc.name}' (b)")
    na: int | None = None
    if sc.a is not None:
        na, _ = anchor(sc.a, pc, f"slider '{sc.name}' (a)")
        if na is None:
            return None
    if nb is None:
        return None
    point = np.asarray(sc.point, dtype=float)
    e = np.asarray(sc.direction, dtype=float)
    e = e / np.linalg.norm(e)
    u, w = normal_pair(e)
    Ra0 = np.eye(3) if na is None else R0[na]
    xa0 = np.zeros(3) if na is None else x0[na]
    pb0 = x0[nb] + R0[nb] @ db
    D0 = pb0 - point
    off = float(np.linalg.norm(D0 - (e @ D0) * e))
    if off > ON_GUIDE_TOL * length_scale:
        pc.add(f"slider '{sc.name}': point b = {np.round(pb0, 9).tolist()} m lies {off:.6g} m off its guide "
               f"(through point = {point.tolist()} m along direction = {np.round(e, 9).tolist()}); b must lie "
               f"on the guide in the reference pose (tolerance {ON_GUIDE_TOL:g} of {length_scale:g} m)")
        return None
    return Slider3D(name=sc.name, node_a=na, node_b=nb, d_a=Ra0.T @ (point - xa0), d_b=db, e_a=Ra0.T @ e,
                    u_a=Ra0.T @ u, w_a=Ra0.T @ w, C=Ra0.T @ R0[nb], s0=float(e @ D0), signal=sc.position)


def slider_rows(sliders: list[Slider3D], x: FloatArray, R: FloatArray, t: float, n_tan: int
                ) -> tuple[FloatArray, FloatArray]:
    """Values (n,) and Jacobian (n, n_tan) of all sliders' rows, in their order."""
    n = sum(s.n_rows for s in sliders)
    g = np.zeros(n)
    G = np.zeros((n, n_tan))
    r = 0
    for s in sliders:
        vals, Ja, Jb = s.evaluate(x, R, t)
        k = s.n_rows
        g[r:r + k] = vals
        G[r:r + k, 6 * s.node_b:6 * s.node_b + 6] += Jb
        if s.node_a is not None:
            G[r:r + k, 6 * s.node_a:6 * s.node_a + 6] += Ja
        r += k
    return g, G

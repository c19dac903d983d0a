"""Dense output of a rigid motion: the solution between the grid points the solver visited.

A slow lift needs few rigid-solver steps (its motion is smooth on the scale of tau), but its
elastic response rings at the structure's frequencies and must be sampled far more finely.
`resample_motion` evaluates the rigid motion on any finer grid by piecewise cubic Hermite
interpolation, which uses the derivatives the solver already has:

* positions from (q, q'):   error O(h^4 max|q''''|)
* velocities from (q', q''): error O(h^4 max|q'''''|) where the acceleration is smooth
* accelerations and multipliers by monotone PCHIP: no overshoot where an acceleration jumps
  (a sine ramp starts and stops with a jump), O(h^3) elsewhere.

The interpolated coordinates satisfy the constraints to the same order; the test suite compares
them with a direct solve on the fine grid.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from flexdyn.errors import ModelError
from flexdyn.rigid.simulate import RigidMotion

FloatArray = NDArray[np.float64]


def resample_motion(motion: RigidMotion, times: FloatArray) -> RigidMotion:
    """The rigid motion evaluated at ``times`` (s), which must lie within the solved span."""
    t = motion.time
    new = np.asarray(times, dtype=float)
    if new.ndim != 1 or len(new) < 2 or np.any(np.diff(new) <= 0):
        raise ModelError("resample_motion: times must be a strictly increasing 1-D array of at least two values (s)")
    span = 1e-9 * max(1.0, t[-1] - t[0])
    if new[0] < t[0] - span or new[-1] > t[-1] + span:
        raise ModelError(
            f"resample_motion: times {new[0]:.6g} to {new[-1]:.6g} s leave the solved span {t[0]:.6g} to {t[-1]:.6g} s"
        )
    new = np.clip(new, t[0], t[-1])
    nodes = _nodes_needed(t, new)
    t = t[nodes]
    # one interpolant per kind, all signals side by side: every column is interpolated on its
    # own (the same numbers as one interpolant each), the per-interpolant setup paid once
    hermite = CubicHermiteSpline(t, np.hstack([motion.q[nodes], motion.qd[nodes]]),
                                 np.hstack([motion.qd[nodes], motion.qdd[nodes]]), axis=0)(new)
    q, qd = np.split(np.asarray(hermite), [motion.q.shape[1]], axis=1)
    fields = ("qdd", "lam", "kinetic", "potential", "driver_power", "external_power")
    columns = [np.asarray(getattr(motion, f))[nodes].reshape(len(t), -1) for f in fields]
    shapes = [np.asarray(getattr(motion, f)).shape[1:] for f in fields]
    pchip = np.asarray(PchipInterpolator(t, np.hstack(columns), axis=0)(new))
    parts = np.split(pchip, np.cumsum([c.shape[1] for c in columns])[:-1], axis=1)
    qdd, lam, kinetic, potential, driver_power, external_power = (
        np.ascontiguousarray(part.reshape((len(new),) + shape)) for part, shape in zip(parts, shapes))
    return dataclasses.replace(
        motion, time=new, q=np.ascontiguousarray(q), qd=np.ascontiguousarray(qd), qdd=qdd, lam=lam, kinetic=kinetic,
        potential=potential, driver_power=driver_power, external_power=external_power,
    )


def _nodes_needed(t: FloatArray, new: FloatArray) -> NDArray[np.int64] | slice:
    """The grid nodes the interpolants at ``new`` depend on (all, ``slice(None)``, unless fewer):
    the ends of each interval holding a new time and one neighbour on either side, since PCHIP's
    slope at a node takes its two intervals (and an end node's, the first or last three nodes).
    Between two runs of these nodes the splines get a spurious interval, which only shifts the
    slopes at the runs' outer nodes, and no new time uses those: the values are the same, bit for
    bit, as from the whole grid, at a cost that follows ``len(new)``, not ``len(t)`` (a KED run
    resamples a 12000-sample motion at a few dozen segment middles)."""
    interval = np.clip(np.searchsorted(t, new, side="right") - 1, 0, len(t) - 2)
    nodes = np.unique(np.clip(interval[:, None] + np.arange(-1, 3), 0, len(t) - 1))
    return nodes if len(nodes) < len(t) else slice(None)

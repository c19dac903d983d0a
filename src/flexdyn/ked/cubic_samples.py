"""A piecewise cubic and its first two derivatives at many samples in one pass (numba).

The quasi-static split (`flexdyn.ked.simulate`) samples the spline of ``z_s = K^-1 P`` and its
rate and acceleration at every output sample (12000 samples x 57 DOF on a slow forging lift),
and the sag's spline at the same samples on the same breakpoints. scipy's `PPoly` takes one
pass, one interval search per sample and one temporary array per derivative; this kernel finds
each sample's interval once and writes the value and both derivatives straight into the
caller's arrays. Its arithmetic is `PPoly`'s (scipy ``_ppoly.evaluate``: the power sum
``c3 + c2 s + c1 s^2 + c0 s^3`` accumulated in that order, each derivative's factor applied
after the power), so the samples are the same bit for bit (tests/test_ked_cubic_samples.py).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["cubic_samples"]


@numba.njit(cache=True, nogil=True)
def _interval(x: FloatArray, t: float, last: int) -> int:  # pragma: no cover (compiled)
    """scipy's ``find_interval_ascending``: ``x[k] <= t < x[k + 1]``, the last interval at or
    beyond its end, the first before the start (extrapolation); ``last`` is the previous answer."""
    nx = x.shape[0]
    if t >= x[nx - 1]:
        return nx - 2
    if t < x[0]:
        return 0
    if t >= x[last]:
        low, high = last, nx - 1
    else:
        low, high = 0, last
    if t < x[low + 1]:
        high = low + 1
    while low < high - 1:
        mid = (high + low) // 2
        if t < x[mid]:
            high = mid
        else:
            low = mid
    return low


@numba.njit(cache=True, nogil=True)
def _samples(x: FloatArray, c: FloatArray, t: FloatArray, value: FloatArray, rate: FloatArray, acc: FloatArray,
             derivatives: int) -> None:  # pragma: no cover (compiled)
    n = c.shape[2]
    k = 0
    for i in range(t.shape[0]):
        k = _interval(x, t[i], k)
        s = t[i] - x[k]
        s2 = s * s
        s3 = s2 * s
        for j in range(n):
            c0, c1, c2, c3 = c[0, k, j], c[1, k, j], c[2, k, j], c[3, k, j]
            value[i, j] = ((c3 + c2 * s) + c1 * s2) + c0 * s3
            if derivatives >= 1:
                rate[i, j] = (c2 + (c1 * s) * 2.0) + (c0 * s2) * 3.0
            if derivatives >= 2:
                acc[i, j] = c1 * 2.0 + (c0 * s) * 6.0


def cubic_samples(breaks: FloatArray, coefficients: FloatArray, t: FloatArray, *, derivatives: int = 0,
                  out: tuple[FloatArray, ...] | None = None) -> tuple[FloatArray, ...]:
    """Values (n_t, n) of the piecewise cubic ``(breaks (m + 1,), coefficients (4, m, n))`` (a
    scipy `PPoly` of order 4 on axis 0, e.g. a `CubicSpline`'s ``x`` and ``c``) at ``t``, and
    its first ``derivatives`` (0, 1 or 2) derivatives; written into ``out`` (that many + 1
    C-contiguous (n_t, n) float arrays) if given."""
    if not 0 <= derivatives <= 2:
        raise ValueError(f"cubic_samples: derivatives must be 0, 1 or 2, got {derivatives!r}")
    c = np.ascontiguousarray(coefficients, dtype=float)
    if c.ndim != 3 or c.shape[0] != 4 or c.shape[1] != len(breaks) - 1:
        raise ValueError(f"cubic_samples: coefficients of shape {c.shape} are not (4, {len(breaks) - 1}, n)")
    t = np.ascontiguousarray(t, dtype=float)
    if out is None:
        out = tuple(np.empty((len(t), c.shape[2])) for _ in range(derivatives + 1))
    if len(out) != derivatives + 1:
        raise ValueError(f"cubic_samples: {len(out)} output arrays for {derivatives} derivatives")
    value, rate, acc = (out + (out[0],) * 2)[:3]
    _samples(np.ascontiguousarray(breaks, dtype=float), c, t, value, rate, acc, derivatives)
    return out

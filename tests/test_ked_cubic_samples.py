"""`flexdyn.ked.cubic_samples` against scipy's `PPoly` evaluation: equal bit for bit.

The split's spline samples enter every KED result; the kernel replaces scipy's evaluation for
speed only, so nothing but exact equality is accepted: breakpoints that are not uniform,
samples on the breakpoints, at both ends and (extrapolated) just outside, in any order, and
every derivative the split takes.
"""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from flexdyn.ked.cubic_samples import cubic_samples


@pytest.mark.parametrize("n_breaks", [2, 3, 7, 41])
def test_values_and_derivatives_equal_scipy_bit_for_bit(n_breaks: int) -> None:
    rng = np.random.default_rng(n_breaks)
    x = np.cumsum(rng.uniform(0.2, 3.0, n_breaks)) - 1.0
    y = rng.standard_normal((n_breaks, 5)) * 10.0 ** rng.integers(-6, 3, 5)
    spline = CubicSpline(x, y, axis=0)
    inside = rng.uniform(x[0], x[-1], 300)
    t = np.concatenate([np.sort(inside), x, [x[0] - 0.1, x[-1] + 0.1], inside[::-1]])
    value, rate, acc = cubic_samples(spline.x, spline.c, t, derivatives=2)
    for nu, got in enumerate((value, rate, acc)):
        assert np.array_equal(got, spline(t, nu)), nu
    (alone,) = cubic_samples(spline.x, spline.c, t)
    assert np.array_equal(alone, spline(t))


def test_writes_into_the_given_arrays() -> None:
    x = np.array([0.0, 0.5, 2.0, 2.2])
    spline = CubicSpline(x, np.arange(12.0).reshape(4, 3) ** 2, axis=0)
    t = np.linspace(0.0, 2.2, 9)
    out = (np.zeros((9, 3)), np.zeros((9, 3)))
    got = cubic_samples(spline.x, spline.c, t, derivatives=1, out=out)
    assert got[0] is out[0] and got[1] is out[1]
    assert np.array_equal(out[1], spline(t, 1))


def test_bad_requests_are_refused() -> None:
    spline = CubicSpline([0.0, 1.0, 2.0], np.ones((3, 2)), axis=0)
    with pytest.raises(ValueError, match="derivatives must be 0, 1 or 2"):
        cubic_samples(spline.x, spline.c, np.zeros(2), derivatives=3)
    with pytest.raises(ValueError, match="are not \\(4, 1, n\\)"):
        cubic_samples(spline.x[:2], spline.c, np.zeros(2))

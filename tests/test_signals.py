"""Signals: values, analytic derivatives, holds beyond the ends, and validation messages."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.model.expression import Expression
from flexdyn.model.signals import (
    ConstantSignal,
    CubicSignal,
    ExpressionSignal,
    LinearSignal,
    SineRampSignal,
    TableSignal,
    check_finite,
)


def _richardson(signal, t, h=1e-4):
    """Rate and acceleration by Richardson-extrapolated central differences (error O(h^4))."""
    def d(hh):
        f0 = signal.evaluate(t)[0]
        fp, fm = signal.evaluate(t + hh)[0], signal.evaluate(t - hh)[0]
        return (fp - fm) / (2 * hh), (fp - 2 * f0 + fm) / hh**2

    (a1, a2), (b1, b2) = d(2 * h), d(h)
    return (4 * b1 - a1) / 3, (4 * b2 - a2) / 3


def test_seed_sine_ramp_matches_its_formula_and_holds():
    # seed Eq. 1: l = l_min + dl/2 (1 + sin(pi t / tau - pi/2)); FORGING.md: 3903 mm, stroke 2630 mm
    ramp = SineRampSignal(name="lift", start=3.903, delta=2.630, duration=4.0)
    t = np.linspace(0, 4, 9)
    value, rate, accel = ramp.evaluate(t)
    np.testing.assert_allclose(value, 3.903 + 2.630 / 2 * (1 + np.sin(np.pi * t / 4 - np.pi / 2)), rtol=1e-15)
    assert value[0] == pytest.approx(3.903) and value[-1] == pytest.approx(6.533)
    assert rate[0] == pytest.approx(0.0, abs=1e-15) and rate[-1] == pytest.approx(0.0, abs=1e-15)
    assert rate[4] == pytest.approx(2.630 / 2 * np.pi / 4)  # peak speed at mid-ramp
    after = ramp.evaluate(np.asarray([5.0, 100.0]))
    np.testing.assert_allclose(after[0], 6.533)
    np.testing.assert_array_equal(after[1], 0.0)
    np.testing.assert_array_equal(after[2], 0.0)
    before = ramp.evaluate(-1.0)
    assert before[0][0] == pytest.approx(3.903) and before[1][0] == 0.0


@pytest.mark.parametrize(
    "signal",
    [
        SineRampSignal(name="s", start=1.0, delta=-0.4, duration=3.0),
        LinearSignal(name="l", start=0.2, rate=-0.05),
        CubicSignal(name="c", coefficients=(1.0, -2.0, 0.5, 0.25)),
        ConstantSignal(name="k", value=4.0),
        TableSignal(name="tc", times=(0.0, 0.5, 1.2, 2.0, 3.0), values=(1.0, 1.4, 0.9, 1.1, 1.0), interpolation="cubic"),
        ExpressionSignal(name="e", expression=Expression(text="0.3*sin(2*t) + t^2/10")),
    ],
    ids=lambda s: type(s).__name__,
)
def test_rates_are_the_derivatives_of_the_value(signal):
    t = np.asarray([0.3, 0.9, 1.7, 2.6])  # away from the table knots and the ramp's end
    value, rate, accel = signal.evaluate(t)
    fd_rate, fd_accel = _richardson(signal, t)
    np.testing.assert_allclose(rate, fd_rate, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(accel, fd_accel, rtol=1e-5, atol=1e-5)


def test_linear_table_interpolates_and_holds_with_zero_slope():
    table = TableSignal(name="tab", times=(0.0, 1.0, 3.0), values=(0.0, 2.0, 1.0))
    value, rate, accel = table.evaluate(np.asarray([-1.0, 0.5, 2.0, 4.0]))
    np.testing.assert_allclose(value, [0.0, 1.0, 1.5, 1.0])
    np.testing.assert_allclose(rate, [0.0, 2.0, -0.5, 0.0])
    np.testing.assert_array_equal(accel, 0.0)


def test_cubic_table_passes_through_knots_and_joins_the_hold_smoothly():
    times, values = (0.0, 1.0, 2.0, 4.0), (0.0, 1.0, 0.5, 2.0)
    table = TableSignal(name="tab", times=times, values=values, interpolation="cubic")
    np.testing.assert_allclose(table.evaluate(np.asarray(times))[0], values, atol=1e-14)
    # clamped ends: zero slope at the ends, equal to the hold's
    _, rate, _ = table.evaluate(np.asarray([0.0, 4.0, 4.0 + 1e-9, 10.0]))
    np.testing.assert_allclose(rate, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "build,fragment",
    [
        (lambda: SineRampSignal(name="r", start=1.0, delta=1.0, duration=0.0), "duration = 0.0 s must be positive"),
        (lambda: SineRampSignal(name="r", start=float("nan"), delta=1.0, duration=1.0), "start = nan"),
        (lambda: LinearSignal(name="l", start=1.0, rate=float("inf")), "rate = inf"),
        (lambda: CubicSignal(name="c", coefficients=(1.0, 2.0)), "needs 4 coefficients"),
        (lambda: TableSignal(name="t", times=(0.0, 1.0, 1.0), values=(0, 1, 2)), "must increase strictly"),
        (lambda: TableSignal(name="t", times=(0.0, 1.0), values=(0.0,)), "2 times but 1 values"),
        (lambda: TableSignal(name="t", times=(0.0,), values=(0.0,)), "at least 2 points"),
        (lambda: TableSignal(name="t", times=(0.0, 1.0), values=(0.0, 1.0), interpolation="quadratic"), "'linear' or 'cubic'"),
    ],
)
def test_invalid_signals_name_the_rule(build, fragment):
    with pytest.raises(ModelError) as info:
        build()
    assert fragment in str(info.value)


def test_check_finite_names_the_time():
    signal = ExpressionSignal(name="bad", expression=Expression(text="log(t - 1)"))
    with pytest.raises(ModelError, match=r"signal 'bad' has a non-finite value at t = 0 s"):
        check_finite(signal, np.linspace(0, 2, 5), "cases.x.drive.c1")


def test_overflowing_cubic_table_is_a_model_error():
    with pytest.raises(ModelError, match="cubic spline through these points overflows"):
        TableSignal(name="t", times=(0.0, 0.2, 1.2e307), values=(0.0, 1.0, 0.3), interpolation="cubic")

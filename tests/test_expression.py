"""Safe expressions of t: values, exact derivatives, and rejection of everything else."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from flexdyn.errors import ModelError
from flexdyn.model.expression import MAX_DEPTH, MAX_LENGTH, Expression

T = np.linspace(0.1, 2.0, 7)

CASES = [
    # text, value, first derivative, second derivative (closed forms)
    ("3", lambda t: 3 + 0 * t, lambda t: 0 * t, lambda t: 0 * t),
    ("2*t + 1", lambda t: 2 * t + 1, lambda t: 2 + 0 * t, lambda t: 0 * t),
    ("-t^2", lambda t: -(t**2), lambda t: -2 * t, lambda t: -2 + 0 * t),
    ("t**3/6", lambda t: t**3 / 6, lambda t: t**2 / 2, lambda t: t),
    ("sin(2*pi*t)", lambda t: np.sin(2 * np.pi * t), lambda t: 2 * np.pi * np.cos(2 * np.pi * t),
     lambda t: -4 * np.pi**2 * np.sin(2 * np.pi * t)),
    ("exp(-t)*cos(t)", lambda t: np.exp(-t) * np.cos(t), lambda t: -np.exp(-t) * (np.cos(t) + np.sin(t)),
     lambda t: 2 * np.exp(-t) * np.sin(t)),
    ("1/(1+t)", lambda t: 1 / (1 + t), lambda t: -1 / (1 + t) ** 2, lambda t: 2 / (1 + t) ** 3),
    ("sqrt(t)", np.sqrt, lambda t: 0.5 / np.sqrt(t), lambda t: -0.25 * t**-1.5),
    ("log(t)", np.log, lambda t: 1 / t, lambda t: -1 / t**2),
    ("tan(t/4)", lambda t: np.tan(t / 4), lambda t: 0.25 / np.cos(t / 4) ** 2,
     lambda t: 0.125 * np.tan(t / 4) / np.cos(t / 4) ** 2),
    ("t^t", lambda t: t**t, lambda t: t**t * (np.log(t) + 1), lambda t: t**t * ((np.log(t) + 1) ** 2 + 1 / t)),
    ("abs(t - 1)", lambda t: np.abs(t - 1), lambda t: np.sign(t - 1), lambda t: 0 * t),
    ("max(t, 1, 0.5)", lambda t: np.maximum(t, 1), lambda t: (t > 1) * 1.0, lambda t: 0 * t),
    ("min(t^2, 1)", lambda t: np.minimum(t**2, 1), lambda t: np.where(t**2 < 1, 2 * t, 0), lambda t: np.where(t**2 < 1, 2, 0)),
    ("2^-1 * e", lambda t: 0.5 * math.e + 0 * t, lambda t: 0 * t, lambda t: 0 * t),
    ("1.5e-1*t - -t", lambda t: 1.15 * t, lambda t: 1.15 + 0 * t, lambda t: 0 * t),
]


@pytest.mark.parametrize("text,f,df,ddf", CASES, ids=[c[0] for c in CASES])
def test_value_and_exact_derivatives(text, f, df, ddf):
    value, rate, accel = Expression(text=text).evaluate(T)
    np.testing.assert_allclose(value, f(T), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(rate, df(T), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(accel, ddf(T), rtol=1e-11, atol=1e-11)


def test_power_binds_tighter_than_unary_minus_and_is_right_associative():
    assert Expression(text="-2^2").evaluate(0.0)[0][0] == -4.0
    assert Expression(text="2^3^2").evaluate(0.0)[0][0] == 512.0
    assert Expression(text="(1+2)*3").evaluate(0.0)[0][0] == 9.0


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("__import__('os')", "unexpected character"),
        ("t.real", "unexpected character"),
        ("os", "unknown name 'os'"),
        ("exp", "expected '('"),
        ("sin(t, 2)", "takes one argument"),
        ("max(t)", "two or more"),
        ("2 t", "unexpected token"),
        ("(t", "expected ')'"),
        ("t +", "expected a number"),
        ("", "empty"),
        ("   ", "empty"),
        ("1e999", "not finite"),
        ("t; 1", "unexpected character"),
    ],
)
def test_rejects_with_clear_message(text, fragment):
    with pytest.raises(ModelError, match="cases.lift.drive.c1") as info:
        Expression(text=text, field="cases.lift.drive.c1")
    assert fragment in str(info.value)


def test_limits_on_length_nesting_and_size():
    with pytest.raises(ModelError, match="characters long"):
        Expression(text="t+" * MAX_LENGTH + "t")
    with pytest.raises(ModelError, match="nests deeper"):
        Expression(text="(" * (MAX_DEPTH + 5) + "t" + ")" * (MAX_DEPTH + 5))
    with pytest.raises(ModelError, match="nests deeper"):
        Expression(text="-" * 200 + "t")
    with pytest.raises(ModelError, match="more than"):
        Expression(text="+".join(["t*t"] * 120))


def test_rejects_non_string():
    with pytest.raises(ModelError, match="expected a string"):
        Expression(text=3)  # type: ignore[arg-type]


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="t0123456789.+-*/^()eEpisncoxlqrtabmx ,", max_size=60))
def test_random_text_gives_an_expression_or_a_model_error(text):
    try:
        expr = Expression(text=text)
    except ModelError:
        return
    value, rate, accel = expr.evaluate(T)  # evaluation never raises, it may give nan/inf
    assert value.shape == rate.shape == accel.shape == T.shape


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.sampled_from(["sin", "cos", "exp", "sqrt", "log"]), min_size=1, max_size=3),
    st.floats(0.2, 2.0),
)
def test_derivatives_match_central_differences(functions, a):
    text = "t"
    for fn in functions:
        text = f"{fn}({a}*{text} + 2)" if fn in ("sqrt", "log") else f"{fn}({a}*{text})"
    expr = Expression(text=text)
    t = np.asarray([0.3, 0.7])
    f0, d1, d2 = expr.evaluate(t)

    def differences(h: float) -> tuple[np.ndarray, np.ndarray]:
        fp, fm = expr.evaluate(t + h)[0], expr.evaluate(t - h)[0]
        return (fp - fm) / (2 * h), (fp - 2 * f0 + fm) / h**2

    if not np.all(np.isfinite(f0)):
        return
    # the differences must resolve the function: it may change little over the stencil 2h
    assume(float(np.max(np.abs(d1))) * 4e-3 < 0.05 and float(np.max(np.abs(d2))) * 4e-3**2 < 0.05)
    # Richardson extrapolation of central differences: truncation error O(h^4); with h = 1e-3
    # the remaining error is dominated by rounding, eps |f| / h^2 ~ 1e-10 |f| for the second
    (a1, a2), (b1, b2) = differences(2e-3), differences(1e-3)
    r1, r2 = (4 * b1 - a1) / 3, (4 * b2 - a2) / 3
    scale1 = 1 + np.max(np.abs(d1)) + np.max(np.abs(d2))
    scale2 = 1 + np.max(np.abs(d2)) + np.max(np.abs(f0))
    np.testing.assert_allclose(r1, d1, rtol=1e-6, atol=1e-6 * scale1)
    np.testing.assert_allclose(r2, d2, rtol=1e-5, atol=1e-5 * scale2)

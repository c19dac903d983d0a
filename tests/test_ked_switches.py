"""The corrected segment switches of the modal solver (``switches="corrected"``, the KedOptions
default): the held segment's first-order error (interaction picture of ``sigma G`` about its
middle, ``G = Lambda' + [C, Lambda]`` from the switch matrix) added at the middle. Reference: an
ODE solution (DOP853, rtol 1e-11) of a two-DOF system whose mode shapes turn by +-0.6 rad and
whose first frequency drifts by 20 %: ``M = I``, ``K(t) = R(a(t)) diag(k1(t), k2) R(a(t))^T``
(2.5 and 4 Hz)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from flexdyn.ked import FunctionSystem, SegmentMatrices, integrate

T_END = 20.0


def stiffness(t: float) -> np.ndarray:
    a = 0.6 * np.sin(2 * np.pi * t / T_END)
    c, s = np.cos(a), np.sin(a)
    R = np.array([[c, -s], [s, c]])
    k1 = (2 * np.pi * 2.5) ** 2 * (1.0 + 0.2 * np.sin(np.pi * t / T_END))
    return R @ np.diag([k1, (2 * np.pi * 4.0) ** 2]) @ R.T


def errors(switches: str, levels: tuple[int, ...]) -> list[float]:
    sol = solve_ivp(lambda t, y: np.concatenate([y[2:], -stiffness(t) @ y[:2]]), (0.0, T_END), [0.01, 0.0, 0.0, 0.0],
                    method="DOP853", rtol=1e-11, atol=1e-14, dense_output=True)
    system = FunctionSystem(n_dof=2, func=lambda t: SegmentMatrices(M=np.eye(2), K=stiffness(t), P=np.zeros(2)))
    t_eval = np.linspace(0.0, T_END, 2001)
    ref = sol.sol(t_eval)[:2].T
    out = []
    for n in levels:
        times = np.linspace(0.0, T_END, n + 1)
        r = integrate(system, times, np.array([0.01, 0.0]), np.zeros(2), t_eval=t_eval, hold="midpoint", switches=switches)
        out.append(float(np.max(np.abs(r.z - ref)) / 0.01))
    return out


def test_corrected_switches_do_not_alias() -> None:
    """At 130 segments (f1 + f2) h = 1.0 where both frequencies are nearly stationary: the sudden
    switches' kicks add up (measured 16.1 % of the amplitude, against 1.2-2.9 % at 115 and 140);
    the corrected ones stay at 1.1 % (0.67 % at the boundaries). Checked: corrected <= 2 % at 130
    (twice the measured) and at least 5x below sudden there; and, away from the resonance, no
    worse than sudden's error plus 0.5 % of the amplitude (the first-order correction is applied
    at the middle, so samples in a segment's first half lack their share of it)."""
    levels = (115, 130, 140)
    sudden = errors("sudden", levels)
    corrected = errors("corrected", levels)
    assert sudden[1] > 0.1, sudden  # the resonance is there
    assert corrected[1] <= 0.02 and 5 * corrected[1] <= sudden[1], (corrected, sudden)
    for c, s in zip(corrected, sudden):
        assert c <= s + 0.005, (corrected, sudden)


def test_corrected_switches_are_second_order() -> None:
    """Observed order of the corrected switches over 160 -> 320 -> 640 segments >= 1.8 (measured
    2.3 and 2.5: the correction leaves the held method's order 2)."""
    e = errors("corrected", (160, 320, 640))
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all(orders >= 1.8), (e, orders)

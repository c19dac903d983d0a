"""The KED self-check's estimate uses the observed order of three levels (flexdyn.ked.selfcheck):
on sequences whose true error is known it is never below the true error, and where the data show
the method's order it is the classical Richardson estimate."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.ked.selfcheck import ORDER, estimate_error, observed_order

T = np.linspace(0.0, 1.0, 201)
EXACT = np.stack([np.sin(2 * np.pi * T), 0.5 * np.cos(3 * np.pi * T)], axis=1)  # m
SHAPE = np.stack([np.cos(5 * T), T * T], axis=1)


def level(n: int, p: float, c: float = 0.4) -> np.ndarray:
    """A run with ``n`` segments whose error is exactly ``c (10 / n)^p SHAPE``."""
    return EXACT + c * (10.0 / n) ** p * SHAPE


def true_error(n: int, p: float) -> float:
    d = level(n, p)
    return float(np.max(np.linalg.norm(d - EXACT, axis=1)) / np.max(np.linalg.norm(d, axis=1)))


def estimate(n: int, p: float, three: bool = True) -> float:
    e = estimate_error({"A": level(n, p)}, {"A": level(n // 2, p)}, T, {"A": "link"}, tolerance=0.01,
                       segments=n, coarse_segments=n // 2, coarser={"A": level(n // 4, p)} if three else None,
                       coarser_segments=n // 4)
    return e.value


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0, 3.0])
def test_estimate_is_not_below_the_true_error(p: float) -> None:
    """Errors of exact order p (1 to 3) over 40, 80, 160 segments: the estimate is at least the
    true error (1e-12 relative slack for round-off), and at most the finest change (order >= 1).
    Orders above the method's (3) are taken as 2: the estimate then errs on the safe side. (An
    order below 1 is taken as 1: the estimate is then the change itself, below the true error by
    (2^p - 1); docs/open-items.md.)"""
    for n in (40, 80, 160):
        est, true = estimate(n, p), true_error(n, p)
        assert est >= true * (1 - 1e-12), (p, n, est, true)
        change = float(np.max(np.linalg.norm(level(n, p) - level(n // 2, p), axis=1)) / np.max(np.linalg.norm(level(n, p), axis=1)))
        assert est <= change * (1 + 1e-12)


def test_order_two_data_give_the_richardson_estimate_and_order_one_data_the_change() -> None:
    """Order-2 data: the estimate is the change over 3 and equals the true error (to the peak's
    normalisation, 1e-9); order-1 data: the fixed change-over-3 rule would claim a third of the
    true error, the observed order gives it exactly (1e-9)."""
    assert estimate(80, 2.0) == pytest.approx(true_error(80, 2.0), rel=1e-9)
    assert estimate(80, 1.0) == pytest.approx(true_error(80, 1.0), rel=1e-9)
    change = estimate(80, 1.0)
    assert change / 3 < 0.34 * true_error(80, 1.0)  # what the old rule (order 2 assumed) reported


def test_observed_order_bounds() -> None:
    assert observed_order(1.0, 4.0) == (2.0, 2.0)
    assert observed_order(1.0, 2.0) == (1.0, 1.0)
    assert observed_order(1.0, 0.5)[0] == 1.0  # diverging: order 1, the change itself
    assert observed_order(1.0, 64.0)[0] == ORDER  # faster than the method: bounded
    assert observed_order(1.0, None)[0] == 1.0  # two runs only: order 1
    assert observed_order(0.0, 1.0)[0] == ORDER


def _levels(sag: float, dynamic_error: float) -> list:
    """Three levels (40, 80, 160 segments) of a heavy machine: a static sag ``sag`` times the
    resolved shape plus a dynamic part EXACT of peak ~1 m whose error is second order,
    ``dynamic_error`` at 160 segments; the sag itself is exact at every level."""
    from flexdyn.ked.selfcheck import Level

    static = sag * np.stack([np.ones_like(T), T], axis=1)
    out: list[Level] = []
    for n in (160, 80, 40):
        dyn = EXACT + dynamic_error * (160 / n) ** 2 * SHAPE
        out.append((n, {"A": static + dyn}, {"A": dyn}))
    return out


def test_the_dynamic_deviation_is_checked_against_its_own_peak() -> None:
    """A 150 m sag on a 1 m dynamic part (the forging lift's ratio): a 3 % dynamic error is
    0.02 % of the total peak and would pass the total's check; against the dynamic peak it is
    found (the error is exactly of order 2, so change / 3 is the true error at 160 segments). With the dynamic part exact, the total's estimate is the one."""
    from flexdyn.ked.selfcheck import estimate_run_error

    e = estimate_run_error(_levels(150.0, 0.03), T, {"A": "link"}, tolerance=0.01)
    assert e.quantity == "dynamic deviation" and not e.ok
    shape_peak = float(np.max(np.linalg.norm(SHAPE, axis=1)))
    dyn_peak = float(np.max(np.linalg.norm(_levels(150.0, 0.03)[0][2]["A"], axis=1)))
    assert e.value == pytest.approx(0.03 * shape_peak / dyn_peak, rel=1e-9)  # exactly the true error
    total_only = estimate_error(*[_levels(150.0, 0.03)[i][1] for i in (0, 1)], T, {"A": "link"}, tolerance=0.01,
                                segments=160, coarse_segments=80, coarser=_levels(150.0, 0.03)[2][1])
    assert total_only.ok and total_only.value < 3e-4
    exact = estimate_run_error(_levels(150.0, 0.0), T, {"A": "link"}, tolerance=0.01)
    assert exact.quantity == "deviation" and exact.ok


def test_a_machine_at_rest_has_no_dynamic_part_to_resolve() -> None:
    """A dynamic part of 1e-6 of the sag, all of it 'error' (noise): below DYNAMIC_FLOOR (1e-3 of
    the total peak) it is measured against the floor, 1e-3 relative change at most, and passes."""
    from flexdyn.ked.selfcheck import DYNAMIC_FLOOR, estimate_run_error

    static = np.stack([np.ones_like(T), T], axis=1)
    noise = [1e-6 * np.roll(SHAPE, k, axis=0) for k in range(3)]
    levels = [(n, {"A": static + d}, {"A": d}) for n, d in zip((160, 80, 40), noise)]
    e = estimate_run_error(levels, T, {"A": "link"}, tolerance=0.01)
    assert e.ok
    assert e.value <= 2e-6 * np.max(np.linalg.norm(SHAPE, axis=1)) / (DYNAMIC_FLOOR * np.sqrt(2)) + 1e-12

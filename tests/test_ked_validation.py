"""The KED validation cases pass, and extra closed forms for the linear load and sparse input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from flexdyn.ked import ConstantSystem, integrate, ramp_coefficients
from flexdyn.validation.registry import all_cases

KED_CASES = ["ked-sdof-step", "ked-cantilever-suddenly-loaded", "ked-quasi-static-limit", "ked-energy"]


@pytest.mark.parametrize("name", KED_CASES)
def test_validation_case_passes(name: str) -> None:
    checks = all_cases()[name]()
    assert checks
    failed = [(c.quantity, c.computed, c.tolerance) for c in checks if not c.passed]
    assert not failed, failed


@pytest.mark.parametrize("zeta", [0.0, 0.1])
def test_linear_load_reproduces_the_ramp_closed_form(zeta: float) -> None:
    m, k, rate = 2.0, 800.0, 10.0
    w = np.sqrt(k / m)
    wd = w * np.sqrt(1 - zeta**2)
    system = ConstantSystem(M=[[m]], K=[[k]], load=lambda t: np.array([rate * t]))
    t = np.linspace(0, 3, 31)
    te = np.linspace(0, 3, 301)
    r = integrate(system, t, "undeformed", load="linear", t_eval=te, damping_ratio=zeta)
    # x'' + 2 zeta w x' + w^2 x = (rate/m) t from rest: particular (rate/k)(t - 2 zeta / w)
    c1 = 2 * zeta / w
    c2 = (-1 + 2 * zeta**2) / wd
    ref = rate / k * (te - c1 + np.exp(-zeta * w * te) * (c1 * np.cos(wd * te) + c2 * np.sin(wd * te)))
    assert np.max(np.abs(r.z[:, 0] - ref)) <= 1e-13 * np.max(np.abs(ref))
    # series and closed branches of the ramp coefficient meet without a jump: E ~ tau^3, so a
    # relative step 4e-7 in tau changes it by at most 3 * 4e-7 (plus round-off)
    e_lo, _ = ramp_coefficients(w, zeta, 0.4999999 / w)
    e_hi, _ = ramp_coefficients(w, zeta, 0.5000001 / w)
    assert 0 < e_hi - e_lo <= 3 * 4e-7 * abs(e_lo) * (1 + 1e-6)


def test_sparse_input_gives_the_dense_result() -> None:
    n = 12
    K = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]) * 1e4
    M = sp.identity(n) * 3.0
    P = np.linspace(0, 1, n) * 100
    t = np.linspace(0, 1, 21)
    for solver in ("modal", "newmark"):
        a = integrate(ConstantSystem(M=M, K=K, load=P), t, "undeformed", solver=solver)
        b = integrate(ConstantSystem(M=M.toarray(), K=K.toarray(), load=P), t, "undeformed", solver=solver)
        assert np.allclose(a.z, b.z, rtol=0, atol=1e-12 * np.max(np.abs(b.z)))

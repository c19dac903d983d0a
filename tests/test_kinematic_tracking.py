"""The compiled kinematic tracking (`flexdyn.kinematics.tracking`) against `iterate_motion`."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from flexdyn.kinematics.constraints import KinematicsOptions, compile_system
from flexdyn.kinematics.motion import iterate_motion
from flexdyn.kinematics.tracking import _factor, track_motion
from flexdyn.model.mechanism_loader import mechanism_from_dict
from flexdyn.studies import forging
from flexdyn.validation.cases_mechanism import fourbar_dict, rotating_guide_dict, slider_crank_dict

# Both paths run the same predictor, the same Newton steps and the same stop; they differ only in
# the order of the LU's round-off. A solve's round-off is ~cond(scaled J) n eps of the solution:
# the sound configurations keep cond <= 1e2 (KinematicsOptions.singular_rcond's note), n <= 15
# here, eps = 2.2e-16: ~3e-13; 1e-12 of each signal's largest entry leaves a factor 3.
RTOL = 1e-12


def _cases() -> list[tuple[object, object, np.ndarray]]:
    mech = forging.default_model()
    with_cases, specs = forging.study_cases(mech, quick=True)
    out = [(with_cases, s.case, np.linspace(s.case.t_start, s.case.t_end, 121)) for s in specs[:1] + specs[-1:]]
    for data in (fourbar_dict(t_end=0.5, dt=0.01), slider_crank_dict(t_end=0.2, dt=0.005), rotating_guide_dict()):
        m = mechanism_from_dict(data)
        out.append((m, m.case(None), m.case(None).times()))
    return out


@pytest.mark.parametrize("index", range(5), ids=["lift", "lean", "fourbar", "slider-crank", "rotating-guide"])
def test_compiled_tracking_matches_iterate_motion(index: int) -> None:
    mech, case, grid = _cases()[index]
    system = compile_system(mech, case)  # type: ignore[arg-type]
    states = list(iterate_motion(system, grid))
    tracked = track_motion(system, grid, factors=True)
    assert tracked.solvers is None  # the compiled loop ran
    for name in ("q", "qd", "qdd"):
        ref = np.array([getattr(s, name) for s in states])
        np.testing.assert_allclose(getattr(tracked, name), ref, rtol=0, atol=RTOL * np.max(np.abs(ref)))
    np.testing.assert_array_equal(tracked.iterations, [s.newton_iterations for s in states])
    # the transposed solves of the multipliers, with each time's factors
    b = np.random.default_rng(1).normal(size=(len(grid), system.n_coords))
    ref = np.array([s.lu.solve_transposed(x) for s, x in zip(states, b)])
    np.testing.assert_allclose(tracked.solve_transposed(b), ref, rtol=0, atol=RTOL * np.max(np.abs(ref)))


def test_sparse_systems_keep_iterate_motion_and_its_factors() -> None:
    mech = mechanism_from_dict(slider_crank_dict(t_end=0.1, dt=0.01))
    system = compile_system(mech, mech.case(None))
    grid = mech.case(None).times()
    tracked = track_motion(system, grid, KinematicsOptions(linear_solver="sparse"), factors=True)
    assert tracked.solvers is not None and len(tracked.solvers) == len(grid)
    dense = track_motion(system, grid, factors=True)
    np.testing.assert_allclose(tracked.q, dense.q, rtol=0, atol=RTOL * np.max(np.abs(dense.q)))
    b = np.ones((len(grid), system.n_coords))
    ref = dense.solve_transposed(b)
    np.testing.assert_allclose(tracked.solve_transposed(b), ref, rtol=0, atol=RTOL * np.max(np.abs(ref)))
    with pytest.raises(ValueError, match="without factors"):
        track_motion(system, grid).solve_transposed(b)


def test_exact_condition_number_is_never_above_lapacks_estimate() -> None:
    # The kernel's test "rcond < singular_rcond" must never accept what iterate_motion rejects:
    # its rcond is the exact 1/(|A|_1 |A^-1|_1), gecon's estimate of |A^-1|_1 is a lower bound.
    rng = np.random.default_rng(7)
    n = 9
    ones = np.ones(n)
    for trial in range(40):
        A = rng.normal(size=(n, n)) @ np.diag(np.logspace(0, -trial / 5, n)) @ rng.normal(size=(n, n))
        lu, piv = np.empty((n, n)), np.empty(n, dtype=np.int64)
        rcond = _factor(A, ones, ones, lu, piv, np.empty(n))
        exact = 1.0 / (np.linalg.norm(A, 1) * np.linalg.norm(np.linalg.inv(A), 1))
        assert rcond == pytest.approx(exact, rel=1e-6 + 1e-12 / exact)  # inv(A) errs by ~eps cond
        f, p, _ = sla.lapack.dgetrf(A)
        lapack, _ = sla.lapack.dgecon(f, np.linalg.norm(A, 1), norm="1")
        # both inverses' column sums carry round-off ~n eps cond: allow 10 times that
        assert rcond <= lapack * (1 + 10 * n * 2.2e-16 / exact)
    # a singular matrix: a zero pivot
    lu, piv = np.empty((2, 2)), np.empty(2, dtype=np.int64)
    assert _factor(np.array([[1.0, 2.0], [2.0, 4.0]]), np.ones(2), np.ones(2), lu, piv, np.empty(2)) < 1e-15

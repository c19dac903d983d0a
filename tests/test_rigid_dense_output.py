"""Dense output of a rigid motion against a direct solve on the fine grid.

Cubic Hermite interpolation errs by O(h^4): on the forging lift (tau = 20 s, h = 0.4 s, motion
time scale tau/pi = 6.4 s) that is ~(h/6.4)^4 * 4 m ~ 6e-5 m at most for the positions, and the
same relative size for the velocities; PCHIP accelerations and multipliers err by O(h^3),
~2.5e-4 relative.
"""

import dataclasses

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.studies.forging import default_model, lifting_case


@pytest.fixture(scope="module")
def motions():  # type: ignore[no-untyped-def]
    mech = default_model()
    case = lifting_case(mech, 20.0, 50)
    mech = dataclasses.replace(mech, cases={**mech.cases, case.name: case})
    coarse = solve_rigid_motion(mech, case.name)
    fine_t = np.linspace(0.0, 20.0, 401)
    return coarse, solve_rigid_motion(mech, case.name, times=fine_t)


def test_resampled_motion_matches_direct_solve(motions) -> None:  # type: ignore[no-untyped-def]
    coarse, fine = motions
    dense = resample_motion(coarse, fine.time)
    assert np.abs(dense.q - fine.q).max() < 6e-5
    assert np.abs(dense.qd - fine.qd).max() < 6e-5 * np.abs(fine.qd).max()
    assert np.abs(dense.qdd - fine.qdd).max() < 2.5e-3 * np.abs(fine.qdd).max()
    assert np.abs(dense.lam - fine.lam).max() < 2.5e-4 * np.abs(fine.lam).max()


def test_resampling_outside_the_solved_span_is_refused(motions) -> None:  # type: ignore[no-untyped-def]
    coarse, _ = motions
    with pytest.raises(ModelError, match="leave the solved span"):
        resample_motion(coarse, np.linspace(0.0, 25.0, 11))


def _whole_grid(motion, new):  # type: ignore[no-untyped-def]
    """The interpolants built over every grid node (what `resample_motion` must reproduce)."""
    from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

    t = motion.time
    return {
        "q": CubicHermiteSpline(t, motion.q, motion.qd, axis=0)(new),
        "qd": CubicHermiteSpline(t, motion.qd, motion.qdd, axis=0)(new),
        **{f: PchipInterpolator(t, getattr(motion, f), axis=0)(new)
           for f in ("qdd", "lam", "kinetic", "potential", "driver_power", "external_power")},
    }


def test_resampling_a_few_instants_equals_the_whole_grid_bit_for_bit(motions) -> None:  # type: ignore[no-untyped-def]
    # a few instants take only the nodes around them: the ends (the end slopes' three nodes),
    # instants on nodes, neighbouring intervals and isolated ones, and the sine ramp's jumps
    # (PCHIP's zero slopes where the slope changes sign) must all come out identical
    _, fine = motions
    t = fine.time
    rng = np.random.default_rng(3)
    picks = [np.array([t[0], t[1] + 0.3 * (t[2] - t[1]), t[-2] + 0.5 * (t[-1] - t[-2]), t[-1]]),
             np.sort(rng.uniform(t[0], t[-1], 25)), np.concatenate([t[[0, 7, 8, 200]], t[[9]] + 1e-3, t[[-1]]])]
    for new in picks:
        new = np.unique(new)
        dense, whole = resample_motion(fine, new), _whole_grid(fine, new)
        for name, value in whole.items():
            assert np.array_equal(getattr(dense, name), value), name

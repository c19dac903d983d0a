"""The modal solver's compiled segment loop (`flexdyn.ked.modal_run`) against its per-segment path.

Both evaluate the same formulas; the kernel sums the corrected switch's moments from each mode's
sine and cosine (addition formulas, at most 4e-14 relative in a moment, `modal_run.MOMENT_SERIES`)
and its matrix products call the same BLAS. Tolerances, from measurements on the forging lifts
and a perturbation of the per-segment path's moments by 1e-14 (which moves its z by 3e-15, its
velocities by 2e-11 and its accelerations by 1e-8 of their peaks: the highest modes'
accelerations amplify round-off by omega^2): z 1e-10, zdot 1e-8, zddot 1e-5 of their peaks, ten
to a thousand times the measured differences; a formula slip (a sign, a missing half) moves them
by 1e-3 or more.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from flexdyn.ked import modal
from flexdyn.ked.modal_run import moment_series, MOMENT_SERIES
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import run_ked
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.validation.cases_ked_mechanisms import load_example

TOLERANCE = {"z": 1e-10, "zdot": 1e-8, "zddot": 1e-5}


@pytest.fixture(scope="module")
def fourbar():  # type: ignore[no-untyped-def]
    mech, case = load_example("flexible_fourbar", t_end=0.2)
    return mech, case, solve_rigid_motion(mech, case.name)


def _both(mech: Any, case: Any, rigid: Any, monkeypatch: pytest.MonkeyPatch, **options: Any) -> tuple[Any, Any, int]:
    calls: list[int] = []
    kernel = modal.run_segments

    def counted(*args: Any) -> None:
        calls.append(1)
        kernel(*args)

    monkeypatch.setattr(modal, "run_segments", counted)
    o = KedOptions(reactions=False, n_segments=40, check="off", **options)
    compiled = run_ked(mech, case, o, rigid=rigid)
    with monkeypatch.context() as m:
        m.setattr(modal.ModalDuhamel, "_compiled_fits", lambda self, mats: False)
        per_segment = run_ked(mech, case, o, rigid=rigid)
    return compiled, per_segment, len(calls)


@pytest.mark.parametrize("options", [
    {},  # corrected switches, linear load, static start
    {"initial_state": "undeformed"},  # every mode rings
    {"switches": "sudden"},
    {"load": "constant"},
    {"damping_ratio": 0.05, "initial_state": "undeformed"},  # damped modes keep the sudden switch
    {"frame": "global"},
])
def test_compiled_loop_matches_the_per_segment_path(fourbar, monkeypatch: pytest.MonkeyPatch,  # type: ignore[no-untyped-def]
                                                    options: dict[str, Any]) -> None:
    mech, case, rigid = fourbar
    compiled, per_segment, kernel_calls = _both(mech, case, rigid, monkeypatch, **options)
    assert kernel_calls >= 1  # the compiled path ran
    for name, tol in TOLERANCE.items():
        a, b = compiled.elastic[name], per_segment.elastic[name]
        assert np.max(np.abs(a - b)) <= tol * np.max(np.abs(b)), name
    # the divergence watch books the same energies
    for key in ("energy_load_work_J", "energy_switch_gain_J", "energy_growth_ratio"):
        assert compiled.options[key] == pytest.approx(per_segment.options[key], rel=1e-9, abs=1e-300), key
    assert compiled.stats.steps == per_segment.stats.steps
    np.testing.assert_array_equal(compiled.omega, per_segment.omega)


def test_drifting_frequencies_keep_the_per_segment_path(fourbar, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid = fourbar
    _, _, kernel_calls = _both(mech, case, rigid, monkeypatch, frequencies="drifting")
    assert kernel_calls == 0


def test_moment_series_and_closed_form_agree_where_they_meet() -> None:
    # (sin y - y cos y) / (2 y^2) ~ y/6 - y^3/60 + ...: at the switch-over both forms must agree
    # to the closed form's cancellation error there, 2e-16 / (y^3 / 3) = 4e-14 relative
    y = MOMENT_SERIES
    closed = (math.sin(y) - y * math.cos(y)) / (2 * y * y)
    assert float(moment_series(y)) == pytest.approx(closed, rel=1e-13)
    assert float(moment_series(1e-6)) == pytest.approx(1e-6 / 6, rel=1e-12)
    assert float(moment_series(-0.1)) == -float(moment_series(0.1))  # odd
    x = np.array([-3.0, -0.3, -1e-4, 0.0, 2e-4, 0.49, 0.51, 7.0])
    direct = np.where(x == 0, 0.0, 2 * (np.sin(x / 2) - (x / 2) * np.cos(x / 2)) / np.where(x == 0, 1, x * x))
    np.testing.assert_allclose(modal._moment(x), direct, rtol=1e-7, atol=1e-12)

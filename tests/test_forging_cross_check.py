"""The forging study's second opinion: the tau = 20 s lift with the nonlinear method beside KED.

Reduced resolution (the study's quick mode: 50 rigid intervals, nonlinear output 15/s with two
steps each, h = 33 ms against a ~3 Hz first mode, 10 steps per period). The static sags must
still agree within 2 %: the static path is solved exactly at each sample, independent of the
step. The dynamic deviation at this step carries the scheme's period and amplitude errors
(O((omega h)^2) ~ 0.1 with generalized-alpha): only its order of magnitude is checked, against
2x KED's; the full-resolution agreement is in benchmarks/forging_cross_check.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.studies import forging
from flexdyn.studies.forging_cross_check import cross_check, render_cross_check


def test_cross_check_reports_both_methods_and_agrees_on_the_sag() -> None:
    mech = forging.default_model()
    case = forging.lifting_case(mech, 20.0, 50)
    mech = dataclasses.replace(mech, cases={**mech.cases, case.name: case})
    motion = resample_motion(solve_rigid_motion(mech, case.name), np.linspace(0.0, 20.0, 301))
    ked = simulate_ked(mech, case.name, KedOptions(flexible="all"), rigid=motion)
    cc = cross_check(mech, case, ked, quick=True)
    assert cc["tau_s"] == 20
    for method in ("ked", "nonlinear"):
        assert {"static_sag_mm", "max_dynamic_dev_mm", "frequency_1_hz"} <= set(cc[method])
    assert abs(cc["difference_percent"]["static_sag_mm"]) < 2.0
    assert 0.5 < cc["nonlinear"]["max_dynamic_dev_mm"] / cc["ked"]["max_dynamic_dev_mm"] < 2.0
    # geometric stiffness of the preloaded structure shifts the first frequency by little beside
    # the oil columns' stiffness (measured -0.01 %)
    assert abs(cc["difference_percent"]["frequency_1_hz"]) < 1.0
    assert cc["agree"] and cc["explained_dynamic_difference_percent"] >= abs(cc["difference_percent"]["max_dynamic_dev_mm"])
    text = render_cross_check(cc)
    assert "Second opinion" in text and "%" in text

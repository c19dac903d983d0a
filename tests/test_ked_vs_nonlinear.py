"""KED against the nonlinear method on the forging manipulator: two independent methods.

Both start at rest in static equilibrium under gravity (the one start convention), so the tong's
deviation at t = 0 is the static sag in both. With only the links flexible (lazy arm, linkage)
both hold the cylinders rigid; with everything flexible both make every cylinder an oil spring
``k(l)`` from `flexdyn.model.hydraulics` (KED: a linear spring at the rigid configuration; nonlinear: a
spring in series with the prescribed piston motion, its stiffness at the prescribed length).
The methods differ in what they include, which sets the tolerance: the nonlinear beams' linear
interpolation errs by L/(4 n^2) in bending (n = 4 to 6 elements per segment: up to 1.6 %), KED's
Hermite elements are exact for nodal loads; the nonlinear equilibrium is geometrically exact
(the sag turns the hangers: a relative change of order sag/length, 1e-3 here). Tolerance 2 %
(the issue's target); measured 0.61 % (links: -2.083 vs -2.095 mm vertical) and 0.24 % (all:
(-4.755, -12.491) vs (-4.724, -12.496) mm).
"""

import dataclasses

import numpy as np
import pytest

from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.nonlinear import method
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.studies import forging


@pytest.mark.parametrize("flexible", ["links", "all"])
def test_forging_static_sag_agrees_between_ked_and_nonlinear(flexible: str) -> None:
    mech = forging.default_model()
    case = dataclasses.replace(mech.case("lifting"), name="start", t_end=0.1, dt=0.05)
    mech = dataclasses.replace(mech, cases={**mech.cases, "start": case})
    args = NonlinearOptions(substeps=5, rho_inf=None, flexible=flexible)
    nonlinear = method.run(mech, case, args)["deviation:A"][0]
    ked = simulate_ked(mech, "start", KedOptions(flexible=flexible))["static_deviation:A"][0]
    assert abs(ked[1]) > 1e-3  # millimetres of sag, vertical
    assert np.linalg.norm(nonlinear - ked) == pytest.approx(0.0, abs=0.02 * np.linalg.norm(ked))


def test_hydraulic_boom_lift_agrees_between_ked_and_nonlinear() -> None:
    """The example boom's whole lift, all flexible (the cylinder an oil spring in both): static
    sag at the start within 2 %, maximum dynamic deviation within what the nonlinear method's
    geometric stiffness and the two discretisations explain
    (`flexdyn.studies.forging_cross_check.explained_difference`). Measured: 3.2575 vs 3.2697 mm
    (-0.37 %), 0.5803 vs 0.5855 mm (-0.9 %)."""
    from pathlib import Path

    from flexdyn.model.mechanism_loader import load_mechanism
    from flexdyn.studies.forging_cross_check import explained_difference

    mech = load_mechanism(Path(__file__).resolve().parents[1] / "examples" / "hydraulic_boom.toml")
    case = mech.case("lifting")
    nl = method.run(mech, case, NonlinearOptions(substeps=10))
    ked = simulate_ked(mech, "lifting", KedOptions(flexible="all"))
    sag_nl, sag_ked = (np.linalg.norm(r["static_deviation:T"][0]) for r in (nl, ked))
    assert sag_nl == pytest.approx(sag_ked, rel=0.02)
    dyn_nl, dyn_ked = (np.linalg.norm(r["dynamic_deviation:T"], axis=1).max() for r in (nl, ked))
    estimate = float(ked.meta["error_estimate_dynamic_value"])  # KED's own, of its dynamic deviation
    assert 0.0 < estimate <= 0.01
    allowed = sum(explained_difference(float(ked["frequency:1"][0]), nl.meta["frequency_1_hz_start"], case.dt,
                                       case.dt / 10, estimate).values())
    assert 100 * abs(dyn_nl - dyn_ked) / dyn_ked <= allowed

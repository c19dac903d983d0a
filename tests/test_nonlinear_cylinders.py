"""Hydraulic cylinders, attachments and the start convention of the nonlinear method."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.model.fields import load_toml
from flexdyn.model.mechanism_loader import mechanism_from_dict
from flexdyn.nonlinear import method
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.rigid.simulate import simulate_rigid
from flexdyn.validation.registry import all_cases

BOOM = Path(__file__).resolve().parents[1] / "examples" / "hydraulic_boom.toml"


@pytest.mark.parametrize("name", ["nonlinear-cylinder-oil-spring", "nonlinear-offset-attachment",
                                  "nonlinear-system-cylinder-geometry"])
def test_validation_case_passes(name: str) -> None:
    checks = all_cases()[name]()
    assert checks
    failed = [(c.quantity, c.computed, c.reference, c.tolerance) for c in checks if not c.passed]
    assert not failed, failed


def _off_axis_boom() -> dict:
    """The example boom with its cylinder pinned to a bracket 150 mm below the arm's axis."""
    data = copy.deepcopy(load_toml(BOOM))
    data["points"]["D"] = ["1500 mm", "-150 mm"]
    data["bodies"]["arm"]["points"] = ["O", "C", "T", "D"]
    data["cylinders"]["lift"]["to"] = "D"
    data["signals"]["lift_ramp"]["start"] = "1165.8 mm"  # |F D| in the assembly pose
    data["cases"]["lifting"]["t_end"] = "0.5 s"
    return data


def test_off_axis_cylinder_pin_runs_with_all_three_methods() -> None:
    """The issue's loader crane failed here: its cylinder pin was not a segment end, and the
    nonlinear conversion hid that message behind a later one; such points are now anchored."""
    mech = mechanism_from_dict(_off_axis_boom(), source="off-axis boom")
    rigid = simulate_rigid(mech, "lifting")
    ked = simulate_ked(mech, "lifting", KedOptions(flexible="all"))
    nl = method.run(mech, mech.case("lifting"), NonlinearOptions(substeps=5, rho_inf=None))
    assert np.allclose(nl["rigid_point:T"], rigid["point:T"], atol=1e-9)
    # both start in static equilibrium at rest: the same sag within the 2 % the two beam models
    # and the nonlinear geometry allow (see tests/test_ked_vs_nonlinear.py)
    sag_ked, sag_nl = ked["static_deviation:T"][0], nl["deviation:T"][0]
    assert np.linalg.norm(sag_ked) > 1e-3
    assert np.linalg.norm(sag_nl - sag_ked) <= 0.02 * np.linalg.norm(sag_ked)
    # the bracket point moves elastically (not with the rigid path)
    assert np.linalg.norm(nl["deviation:D"][0]) > 1e-5


def test_flexible_choice_is_the_same_as_ked() -> None:
    mech = mechanism_from_dict(_off_axis_boom(), source="boom")
    with pytest.raises(ModelError, match="neither a beam member"):
        method.run(mech, mech.case("lifting"), NonlinearOptions(flexible="nothing"))
    links = method.run(mech, mech.case("lifting"), NonlinearOptions(substeps=5, flexible="links"))
    cyl = method.run(mech, mech.case("lifting"), NonlinearOptions(substeps=5, flexible="cylinders"))
    both = method.run(mech, mech.case("lifting"), NonlinearOptions(substeps=5, flexible="all"))
    s_l, s_c, s_a = (np.linalg.norm(r["deviation:T"][0]) for r in (links, cyl, both))
    # springs in series: the sags add to first order (the geometry couples them at sag/length)
    assert s_a == pytest.approx(s_l + s_c, rel=1e-2)
    assert links.meta["flexible_cylinders"] == [] and cyl.meta["flexible_members"] == []


def _boom_in_3d(flexible: str = "all") -> tuple:
    """The example boom converted for the nonlinear method, and the same model in 3D (x-y plane)."""
    import dataclasses

    from flexdyn.model.mechanism_loader import load_mechanism

    mech = load_mechanism(BOOM)
    m2, _, _ = method.convert(mech, mech.case("lifting"), flexible=flexible)

    def z(p: tuple) -> tuple:
        return (*p, 0.0)

    beams = tuple(dataclasses.replace(b, start=z(b.start), end=z(b.end)) for b in m2.beams)
    cyls = tuple(dataclasses.replace(c, ground_point=z(c.ground_point)) for c in m2.cylinders)
    dists = tuple(dataclasses.replace(d, ground_point=z(d.ground_point)) for d in m2.distances)
    return m2, dataclasses.replace(m2, dim=3, beams=beams, cylinders=cyls, distances=dists, gravity=z(m2.gravity))


def test_compliant_cylinder_in_3d_matches_2d() -> None:
    """The spatial engine's cylinder against the planar one on the same in-plane boom. Statics:
    same element, same spring, so the equilibria agree to the Newton tolerances (1e-10 of the
    length: tolerance 1e-9 m). Dynamics from the undeformed start (0.3 s, ringing about the sag):
    the engines differ only in the sections' rotary inertia (consistent in 2D, lumped at the
    nodes in 3D), a share of order 1e-2 of the bending vibration's kinetic energy, which is itself
    ~1e-1 of the 33 mm motion: tolerance 1e-3 of the motion on the tip, of the peak on the force."""
    from flexdyn.nonlinear.simulate import simulate, solve_static

    m2, m3 = _boom_in_3d()
    tip = next(o.at for o in m2.outputs if o.name == "T")
    s2, q2 = solve_static(m2)
    s3, q3 = solve_static(m3)
    assert np.abs(s2.anchor_positions(q2, tip) - s3.anchor_positions([q3], tip)[0, :2]).max() < 1e-9
    r2 = simulate(m2, t_end=0.3, dt=1e-3, output_every=10)
    r3 = simulate(m3, t_end=0.3, dt=1e-3, output_every=10)
    motion = np.abs(r2["point:T"] - r2["point:T"][0]).max()
    assert motion > 0.01
    assert np.abs(r2["point:T"] - r3["point:T"][:, :2]).max() < 1e-3 * motion
    f2, f3 = r2["cylinder_force:lift"], r3["cylinder_force:lift"]
    assert np.abs(f2 - f3).max() < 1e-3 * np.abs(f2).max()
    assert np.abs(r3["point:T"][:, 2]).max() < 1e-12  # stays in its plane


def test_distance_constraint_in_3d_matches_2d() -> None:
    """The boom with a rigid cylinder (a distance constraint; only the arm flexible) in 3D and in
    2D: same element, same constraint, so the statics agree to the Newton tolerance (1e-9 m) and
    the positions within the rotary-inertia difference (1e-3 of the motion; see
    `test_compliant_cylinder_in_3d_matches_2d`); measured: force 113 N of 49 kN."""
    from flexdyn.nonlinear.simulate import simulate, solve_static

    m2, m3 = _boom_in_3d("links")
    assert m2.distances and not m2.cylinders
    tip = next(o.at for o in m2.outputs if o.name == "T")
    s2, q2 = solve_static(m2)
    s3, q3 = solve_static(m3)
    assert np.abs(s2.anchor_positions(q2, tip) - s3.anchor_positions([q3], tip)[0, :2]).max() < 1e-9
    r2 = simulate(m2, t_end=0.2, dt=1e-3, output_every=10)
    r3 = simulate(m3, t_end=0.2, dt=1e-3, output_every=10)
    motion = np.abs(r2["point:T"] - r2["point:T"][0]).max()
    assert np.abs(r2["point:T"] - r3["point:T"][:, :2]).max() < 1e-3 * motion
    # the force is a multiplier: index-3 multipliers err at first order in h (see the driven
    # slider test), and the two engines' schemes place them differently: tolerance |dF/dt| h
    f2, f3 = r2["cylinder_force:lift"], r3["cylinder_force:lift"]
    rate = np.abs(np.diff(f2) / np.diff(r2.time)).max()
    assert np.abs(f2 - f3).max() < rate * 1e-3


def test_system_cylinder_takes_a_stiffness_or_the_oil_column_not_both() -> None:
    from flexdyn.model.nonlinear_loader import flexible_system_from_dict
    from flexdyn.validation.cases_nonlinear_hydraulic import RAM_SYSTEM, oil_column_by_hand

    model, _ = flexible_system_from_dict(RAM_SYSTEM, source="ram")
    cyl = model.cylinders[0]
    for length in (1.2, 1.5, 1.9):  # position-dependent, the hand formula to round-off
        assert abs(cyl.stiffness_at(length) - oil_column_by_hand(length)) <= 1e-12 * oil_column_by_hand(length)
    data = copy.deepcopy(RAM_SYSTEM)
    data["cylinders"]["lift"]["count"] = 2  # cylinders in parallel, as in mechanism files
    assert flexible_system_from_dict(data, source="ram")[0].cylinders[0].stiffness_at(1.5) == pytest.approx(
        2 * oil_column_by_hand(1.5), rel=1e-12)
    data = copy.deepcopy(RAM_SYSTEM)
    data["cylinders"]["lift"]["stiffness"] = "2e7 N/m"
    with pytest.raises(ModelError, match=r"cylinders.lift.stiffness: give either a constant stiffness or the oil column"):
        flexible_system_from_dict(data, source="ram")
    data = copy.deepcopy(RAM_SYSTEM)
    del data["cylinders"]["lift"]["dead_volume_cap"]
    with pytest.raises(ModelError, match=r"cap chamber's dead plus hose volume is 0"):
        flexible_system_from_dict(data, source="ram")
    data = copy.deepcopy(RAM_SYSTEM)
    data["cylinders"]["lift"] = {"b": "ram", "ground_point": [0.0, 0.0]}
    with pytest.raises(ModelError, match=r"cylinders.lift.stiffness"):
        flexible_system_from_dict(data, source="ram")

"""Sliders (free and driven), distance constraints and cylinders in nonlinear [system] files."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.model.nonlinear_loader import flexible_system_from_dict
from flexdyn.nonlinear.simulate import simulate, solve_static
from flexdyn.validation.registry import all_cases

CART = {
    "system": {"name": "cart", "dim": 2, "gravity": [0, -9.81]},
    "bodies": {"cart": {"mass": "50 kg", "inertia": "2 kg m^2", "position": [0, 0]}},
    "sliders": {"guide": {"b": "cart", "point": [0, 0], "direction": [1, 0],
                          "position": {"kind": "cubic", "coefficients": [0, 0, 3, -2]}}},
    "outputs": {"c": {"at": "cart"}},
    "simulation": {"t_end": "1 s", "dt": "1 ms"},
}


def test_elastic_slider_crank_mechanism_and_system_file_agree() -> None:
    checks = all_cases()["nonlinear-slider-crank-elastic-rod"]()
    failed = [(c.quantity, c.computed, c.tolerance) for c in checks if not c.passed]
    assert not failed, failed


def test_driven_slider_follows_its_signal_and_reports_m_a() -> None:
    """s = 3 t^2 - 2 t^3: the position is imposed exactly (constraint row); the drive force is
    m s'' with the multipliers' first-order error of the index-3 scheme: halving h halves it
    (measured 1.52 N -> 0.76 N of a 300 N peak)."""
    model, _ = flexible_system_from_dict(CART)
    errors = []
    for dt in (1e-3, 5e-4):
        r = simulate(model, t_end=1.0, dt=dt)
        t = r.time
        assert np.abs(r["point:c"][:, 0] - (3 * t**2 - 2 * t**3)).max() < 1e-12
        assert np.abs(r["point:c"][:, 1]).max() < 1e-12
        errors.append(np.abs(r["slider_force:guide"] - 50.0 * (6 - 12 * t)).max())
    assert errors[0] < 0.01 * 300.0
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)


def test_cylinder_and_distance_tables() -> None:
    """A 2000 kg ram on a vertical guide: on an oil spring it sags m g / k; on a distance
    constraint it does not move and the constraint carries m g."""
    k = 2.23e7
    data = copy.deepcopy(CART)
    data["bodies"]["cart"]["mass"] = "2000 kg"
    data["sliders"]["guide"] = {"b": "cart", "point": [0, 0], "direction": [0, 1]}
    data["cylinders"] = {"lift": {"b": "cart", "ground_point": [0, -1.5], "stiffness": f"{k} N/m",
                                  "damping": "1e4 N s/m"}}
    sys_, q = solve_static(flexible_system_from_dict(data)[0])
    assert q[1] == pytest.approx(-2000 * 9.81 / k, rel=1e-8)
    del data["cylinders"]
    data["distances"] = {"rod": {"b": "cart", "ground_point": [0, -1.5]}}
    model, _ = flexible_system_from_dict(data)
    r = simulate(model, t_end=0.01, dt=1e-3)
    assert np.abs(r["point:c"]).max() < 1e-12
    bad = copy.deepcopy(data)
    bad["distances"]["rod"].pop("ground_point")
    with pytest.raises(ModelError, match="ground_point"):
        flexible_system_from_dict(bad)


def test_static_start_of_a_system_file_stays_at_rest() -> None:
    """A steel cantilever under its own weight started in static equilibrium does not move, and
    its tip sits at q L^4 / (8 EI) within the linear elements' bending error 1/(4 n^2) = 0.4 %;
    the undeformed start swings about that sag to twice it."""
    data = {"system": {"name": "c", "dim": 2, "gravity": [0, -9.81]},
            "materials": {"steel": {"E": "206 GPa", "nu": 0.3, "rho": "7850 kg/m^3"}},
            "sections": {"bar": {"type": "rectangle", "height": "20 mm", "width": "10 mm"}},
            "beams": {"b": {"start": [0, 0], "end": [1, 0], "section": "bar", "material": "steel", "n_elements": 8}},
            "joints": {"c": {"kind": "clamp", "b": "b.start"}},
            "outputs": {"tip": {"at": "b.end"}}, "simulation": {"t_end": 0.05, "dt": 1e-3}}
    model, _ = flexible_system_from_dict(data)
    sag = 7850 * 2e-4 * 9.81 / (8 * 206e9 * 0.01 * 0.02**3 / 12)
    static = simulate(model, t_end=0.05, dt=1e-3, initial_state="static")["point:tip"][:, 1]
    assert static[0] == pytest.approx(-sag, rel=1 / (4 * 8**2))
    assert np.abs(static - static[0]).max() < 1e-12
    swing = simulate(model, t_end=0.05, dt=1e-3)["point:tip"][:, 1]
    assert swing[0] == 0.0 and swing.min() < 1.9 * static[0]


def test_a_2d_slider_off_its_guide_is_named_with_its_distance() -> None:
    """b must lie on the guide in the file's pose (the rows would snap it there at the start):
    10 mm off is refused with the slider, the point and the distance; a coordinate rounded to
    1e-9 m (within ON_GUIDE_TOL = 1e-6 of the 1 m length scale) is accepted."""
    data = copy.deepcopy(CART)
    data["sliders"]["guide"]["point"] = [0, 0.01]
    model, _ = flexible_system_from_dict(data)
    with pytest.raises(ModelError, match=r"slider 'guide'.*0\.01 m off its guide.*tolerance 1e-06 of 1 m"):
        simulate(model, t_end=0.01, dt=1e-3)
    data["sliders"]["guide"]["point"] = [0, 1e-9]
    model, _ = flexible_system_from_dict(data)
    r = simulate(model, t_end=0.01, dt=1e-3)
    assert np.isfinite(r["slider_force:guide"]).all()

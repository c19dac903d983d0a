"""Spatial sliders: Jacobians against finite differences, the model-file format, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.model.flexible import (Anchor, Beam, BeamProperties, FlexibleSystem, Joint, RigidBody,
                                    SliderConstraint)
from flexdyn.model.nonlinear_loader import flexible_system_from_dict
from flexdyn.model.signals import PolynomialSignal
from flexdyn.nonlinear.spatial.rotations import exp_so3
from flexdyn.nonlinear.spatial.simulate3d import simulate
from flexdyn.nonlinear.spatial.system3d import Configuration, System3D

P3 = BeamProperties(EA=1e6, GAy=1e6, GAz=1e6, EIz=100.0, EIy=120.0, GJ=80.0, rhoA=1.0, rhoIz=1e-4, rhoIy=1e-4,
                    rhoJ=2e-4)


def _arm_with_slider(driven: bool) -> FlexibleSystem:
    # a beam clamped at the origin carries the guide of a rigid sleeve (skew direction, guide
    # point off the beam axis) and a second slider on a ground guide
    beam = Beam(name="arm", start=(0, 0, 0), end=(1.0, 0.2, 0.1), n_elements=2, properties=P3)
    sleeve = RigidBody(name="sleeve", mass=1.0, inertia=(0.1, 0.2, 0.3), position=(1.3, 0.5, 0.4))
    cart = RigidBody(name="cart", mass=1.0, inertia=(0.1, 0.1, 0.1), position=(0.0, 1.0, 0.0))
    push = PolynomialSignal(name="push", coefficients=(0.0, 0.3, 0.7)) if driven else None
    return FlexibleSystem(
        name="sliders", dim=3, beams=(beam,), bodies=(sleeve, cart),
        joints=(Joint(name="root", kind="clamp", b=Anchor(body="arm", end="start")),),
        sliders=(SliderConstraint(name="sleeve", b=Anchor(body="sleeve"), a=Anchor(body="arm", end="end"),
                                  point=(1.1, 0.3, 0.2), direction=(0.2, 0.2, 0.2), position=push),
                 SliderConstraint(name="cart", b=Anchor(body="cart", offset=(0.1, 0.0, 0.0)), point=(0.1, 1.0, 0.0),
                                  direction=(1.0, 0.0, 0.0), position=push)))


@pytest.mark.parametrize("driven", [False, True])
def test_slider_jacobian_matches_central_differences(driven: bool) -> None:
    system = System3D(_arm_with_slider(driven))
    rng = np.random.default_rng(7)
    q0, _ = system.initial_state()
    q = Configuration(q0.x + 0.05 * rng.standard_normal(q0.x.shape), q0.R @ exp_so3(0.3 * rng.standard_normal((system.n_nodes, 3))))
    g, G = system.constraints(q, 0.4)
    gj, Gj = system.constraints_by_joint(q, 0.4)
    assert np.allclose(g, gj, atol=1e-14) and np.allclose(G, Gj, atol=1e-14)
    h = 1e-6
    for _ in range(4):
        dq = rng.standard_normal(system.n_tan)
        fd = (system.constraints(system.integrate(q, h * dq), 0.4)[0]
              - system.constraints(system.integrate(q, -h * dq), 0.4)[0]) / (2 * h)
        # central difference: truncation h^2/6 |g'''| (|dq| ~ 5, curvature O(1)) ~ 1e-10; round-off eps/h ~ 2e-10
        assert np.abs(fd - G @ dq).max() < 1e-8


def test_a_3d_system_file_reads_sliders_and_its_run_follows_the_drive() -> None:
    data = {
        "system": {"name": "sleeve", "dim": 3, "gravity": [0, 0, "-9.81 m/s^2"]},
        "bodies": {"cart": {"mass": "2 kg", "inertia": [0.1, 0.1, 0.1], "position": [0, 0, 0]}},
        "sliders": {"rail": {"b": "cart", "a": "ground", "point": [0, 0, 0], "direction": [1, 1, 1],
                             "position": {"kind": "cubic", "coefficients": [0, 0, 0.3, -0.2]}}},
        "simulation": {"t_end": "0.1 s", "dt": "1 ms"},
    }
    model, _ = flexible_system_from_dict(data)
    res = simulate(model, t_end=0.1, dt=1e-3)
    t = res.time
    s = 0.3 * t**2 - 0.2 * t**3
    assert np.abs(res["slider_position:rail"] - s).max() < 1e-9  # the drive row, Newton tolerance
    # the rail climbs at 1/sqrt(3): the drive carries m (s'' + g / sqrt(3)); generalized-alpha's
    # multiplier error is O(dt) of the force (dt = 1 ms, s'' up to 0.6 m/s^2: 0.01 N allows it)
    force = 2.0 * (0.6 - 1.2 * t + 9.81 / math.sqrt(3.0))
    assert np.abs(res["slider_force:rail"] - force)[1:].max() < 1e-2


def test_bad_sliders_name_field_value_unit_and_rule() -> None:
    base = {"system": {"name": "bad", "dim": 3},
            "bodies": {"cart": {"mass": 1, "inertia": [1, 1, 1], "position": [0, 0.5, 0]}},
            "simulation": {"t_end": 0.1, "dt": 0.01}}
    with pytest.raises(ModelError) as info:
        flexible_system_from_dict({**base, "sliders": {"rail": {"b": "cart", "point": [0, 0, 0], "direction": [1, 0]}}})
    assert "sliders.rail.direction" in str(info.value)
    model, _ = flexible_system_from_dict({**base, "sliders": {"rail": {"b": "cart", "point": [0, 0, 0],
                                                                       "direction": [1, 0, 0]}}})
    with pytest.raises(ModelError) as off:
        System3D(model)
    text = str(off.value)
    assert "slider 'rail'" in text and "0.5 m off its guide" in text and "must lie on the guide" in text
    with pytest.raises(ModelError, match="direction = \\(0.0, 0.0, 0.0\\) \\(1\\) must be a non-zero"):
        SliderConstraint(name="z", b=Anchor(body="cart"), point=(0.0, 0.0, 0.0), direction=(0.0, 0.0, 0.0))


def test_the_rotating_guide_example_slides_out_as_the_closed_form() -> None:
    # examples/rotating_guide.toml: the validation case's rig as a file, its turning start given
    # by the state file its [system] names; the same bound as slider3d-rotating-guide
    # ((lam dt)^2 lam T |s(T) - s_eq| = 9.2e-6 m at dt = 1 ms; seen 6.0e-7 m)
    from pathlib import Path

    import flexdyn

    path = Path(__file__).resolve().parents[1] / "examples" / "rotating_guide.toml"
    res = flexdyn.simulate(flexdyn.load(path), method="nonlinear", progress=False)
    lam = 4.0 * math.sin(math.radians(60.0))
    s_eq = 9.81 * math.cos(math.radians(60.0)) / lam**2
    exact = s_eq + (0.5 - s_eq) * np.cosh(lam * res.time)
    bound = (lam * 1e-3) ** 2 * lam * 0.6 * (0.5 - s_eq) * math.cosh(lam * 0.6)
    assert np.abs(np.asarray(res["slider_position:rod"]) + 0.5 - exact).max() < bound

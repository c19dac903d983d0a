"""The reconstructed DDS forging manipulator reproduces every number of ../shared/FORGING.md.

Tolerances: the reconstruction's figures are quoted to the millimetre (lengths) and to two
decimals (angles, lever ratios); the kinematic solver converges to ~1e-10 m, so the checks allow
the quoted rounding only.
"""

from pathlib import Path

import numpy as np
import pytest

from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.rigid.simulate import simulate_rigid

MODEL = Path(__file__).resolve().parents[1] / "examples" / "forging_dds.toml"


@pytest.fixture(scope="module")
def mechanism():  # type: ignore[no-untyped-def]
    return load_mechanism(MODEL)


@pytest.fixture(scope="module")
def lifting(mechanism):  # type: ignore[no-untyped-def]
    return simulate_rigid(mechanism, "lifting")


def test_seed_lengths(mechanism) -> None:  # type: ignore[no-untyped-def]
    p = {name: np.array(xy) for name, xy in mechanism.points.items()}
    assert np.linalg.norm(p["A"] - p["H"]) == pytest.approx(9.679, abs=5e-4)
    assert np.linalg.norm(p["J"] - p["C"]) == pytest.approx(6.355, abs=5e-4)
    assert np.linalg.norm(p["D"] - p["E"]) == pytest.approx(3.315, abs=5e-4)


def test_lifting_cylinder_stroke_gives_tong_stroke(lifting) -> None:  # type: ignore[no-untyped-def]
    l1 = lifting["cylinder_length:c1"]
    a = lifting["point:A"]
    assert l1[0] == pytest.approx(3.903, abs=5e-4)
    assert l1[-1] == pytest.approx(6.533, abs=5e-4)
    assert a[0, 1] == pytest.approx(-7.984, abs=1e-3)
    assert a[-1, 1] == pytest.approx(-4.184, abs=1e-3)
    assert a[-1, 1] - a[0, 1] == pytest.approx(3.800, abs=2e-3)
    # an arc with about 600 mm of horizontal excursion
    assert np.ptp(a[:, 0]) == pytest.approx(0.600, abs=0.01)


def test_lifting_keeps_the_pitch(lifting) -> None:  # type: ignore[no-untyped-def]
    b, h = lifting["point:B"], lifting["point:H"]
    pitch = np.arctan2(b[:, 1] - h[:, 1], b[:, 0] - h[:, 0])
    assert np.max(np.abs(pitch)) < 1e-8


def test_lever_ratio_along_the_lift(lifting) -> None:  # type: ignore[no-untyped-def]
    l1 = lifting["cylinder_length:c1"]
    y = lifting["point:A"][:, 1]
    ratio = np.gradient(y, l1)
    mid = int(np.argmin(np.abs(l1 - 0.5 * (l1[0] + l1[-1]))))
    assert ratio[1] == pytest.approx(1.57, abs=0.01)
    assert ratio[mid] == pytest.approx(1.44, abs=0.01)
    assert ratio[-2] == pytest.approx(1.38, abs=0.01)


def test_leaning_stroke_pitches_the_tong(mechanism) -> None:  # type: ignore[no-untyped-def]
    r = simulate_rigid(mechanism, "leaning")
    l3 = r["cylinder_length:c3"]
    assert l3[-1] - l3[0] == pytest.approx(1.764, abs=5e-4)
    b, h, a = r["point:B"], r["point:H"], r["point:A"]
    pitch = np.degrees(np.arctan2(b[:, 1] - h[:, 1], b[:, 0] - h[:, 0]))
    assert pitch[0] == pytest.approx(-7.98, abs=0.01)
    assert pitch[-1] == pytest.approx(7.97, abs=0.01)
    assert a[0, 1] - (-6.084) == pytest.approx(-0.462, abs=1e-3)
    assert a[-1, 1] - (-6.084) == pytest.approx(0.462, abs=1e-3)


def test_static_cylinder_forces_are_plausible(lifting) -> None:  # type: ignore[no-untyped-def]
    # FORGING.md: two Ø500 lifting cylinders give 12.6 MN at 32 MPa against 9.5-10.8 MN static
    f1 = -lifting["cylinder_force:c1"]
    assert 9.0e6 < f1.min() and f1.max() < 12.6e6
    assert np.all(lifting["cylinder_pressure:c1"] < 32e6)

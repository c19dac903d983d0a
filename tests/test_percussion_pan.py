"""The steel-pan layout and its placement under the percussion arm."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.rigid.serial_dynamics import tool_path
from flexdyn.studies.percussion import load_percussion_model
from flexdyn.studies.steel_pan import PanLayout, find_note, parse_pan, place_pan, tenor_pan_notes


def test_29_notes_low_at_the_rim() -> None:
    notes = tenor_pan_notes()
    assert len(notes) == 29 and len({n.name for n in notes}) == 29
    assert [sum(n.ring == k for n in notes) for k in range(3)] == [12, 12, 5]
    radius = {n.name: math.hypot(n.centre[0], n.centre[1]) for n in notes}
    # every octave-4 note lies further out than every octave-5 note, which lie beyond octave 6
    r4 = [r for k, r in radius.items() if k.endswith("4")]
    r5 = [r for k, r in radius.items() if k.endswith("5")]
    r6 = [r for k, r in radius.items() if k.endswith("6")]
    assert min(r4) > max(r5) > max(r6) > 0


def test_g_sharp_to_d4_is_the_longest_move() -> None:
    notes = tenor_pan_notes()
    longest = max(float(np.linalg.norm(a.centre - b.centre)) for a, b in itertools.combinations(notes, 2))
    gs, d4 = find_note(notes, "G#4"), find_note(notes, "D4")
    assert float(np.linalg.norm(gs.centre - d4.centre)) == pytest.approx(longest, rel=1e-12)
    assert float(np.linalg.norm(gs.centre - d4.centre)) == pytest.approx(2 * 0.215, rel=1e-12)  # opposite on the ring


def test_notes_lie_on_the_bowl_with_outward_unit_normals() -> None:
    layout = PanLayout(rim_radius=0.28, depth=0.19)
    R = layout.sphere_radius
    assert R == pytest.approx((0.28**2 + 0.19**2) / (2 * 0.19))
    centre = np.array([0.0, 0.0, R - 0.19])
    assert float(layout.surface_height(0.28)) == pytest.approx(0.0, abs=1e-15)  # rim at z = 0
    assert float(layout.surface_height(0.0)) == pytest.approx(-0.19, abs=1e-15)  # lowest point
    for note in tenor_pan_notes(layout):
        assert float(np.linalg.norm(note.centre - centre)) == pytest.approx(R, rel=1e-12)
        assert float(np.linalg.norm(note.normal)) == pytest.approx(1.0, rel=1e-14)
        assert note.normal[2] > 0  # out of the bowl, towards the player
        # normal = gradient direction of the sphere: parallel to centre - point
        np.testing.assert_allclose(np.cross(note.normal, centre - note.centre), 0.0, atol=1e-14)


def test_placement_round_trip_and_fit() -> None:
    layout = PanLayout()
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(4, 3))
    gs, d4 = find_note(tenor_pan_notes(layout), "G#4"), find_note(tenor_pan_notes(layout), "D4")
    # any rigid placement of the two notes is recovered exactly
    from flexdyn.studies.steel_pan import PanPlacement

    truth = PanPlacement(origin=np.array([0.2, -0.4, -0.3]), yaw=0.7)
    np.testing.assert_allclose(truth.to_pan(truth.to_base(pts)), pts, atol=1e-15)
    fitted = place_pan(truth.to_base(gs.centre), truth.to_base(d4.centre), "G#4", "D4", layout)
    assert fitted.yaw == pytest.approx(0.7, abs=1e-12)
    np.testing.assert_allclose(fitted.origin, truth.origin, atol=1e-14)


def test_example_arm_starts_on_g_sharp_and_ends_on_d4_above_the_bowl() -> None:
    arm, pan, _ = load_percussion_model()
    t = np.linspace(0.0, arm.move_time, 201)
    q, _, _ = arm.joint_motion(t)
    tip = tool_path(arm, q)
    g_centre, _ = pan.note("G#4")
    d_centre, _ = pan.note("D4")
    # the file's placement is place_pan() rounded to 1 um and 1 mdeg: < 0.1 mm from the centres
    assert float(np.linalg.norm(tip[0] - g_centre)) < 1e-4
    assert float(np.linalg.norm(tip[-1] - d_centre)) < 1e-4
    clearance = pan.clearance(tip)
    assert np.all(np.isfinite(clearance))  # inside the rim all the way
    # the chosen D-H lets the stick graze the bowl by < 0.5 mm in the last 25 ms (see serial.md)
    assert clearance.min() > -0.5e-3
    assert clearance.max() > 0.04  # it lifts ~45 mm above the bowl in mid-move
    masses = arm.link_masses()
    np.testing.assert_allclose(masses, [0.34, 0.049, 0.30, 0.154], rtol=1e-12)  # Table I


def test_pan_table_errors_name_field_and_rule() -> None:
    table = {"rim_diameter": "560 mm", "depth": "-1 mm", "ring_radii": ["215 mm", "145 mm", "65 mm"], "origin": [0, 0, 0],
             "yaw": "0 deg", "start_note": "G#4", "end_note": "D9"}
    with pytest.raises(ModelError) as info:
        parse_pan(table, source="pan.toml")
    assert "pan.depth" in str(info.value) and "must be positive" in str(info.value)
    table["depth"] = "190 mm"
    with pytest.raises(ModelError, match=r"pan.end_note = 'D9' is not defined"):
        parse_pan(table)

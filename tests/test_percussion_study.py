"""The percussion study end to end (quick resolution) and its flexible model's construction."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexdyn.cli.main import main
from flexdyn.errors import ModelError
from flexdyn.kinematics.serial import forward_kinematics
from flexdyn.studies.percussion import FlexibleSettings, build_flexible_model, load_percussion_model

ISSUE_KEYS = ("move_time_s", "end_time_s", "max_abs_error_after_move_mm", "note_size_mm", "error_to_note_ratio",
              "max_joint_torque_Nm", "max_von_mises_MPa_by_link", "first_frequencies_hz_at_start", "runtime_s")


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("percussion") / "out"
    assert main(["study", "percussion", "--out", str(out), "--quick", "--vtk", "--animate"]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_study_mesh_outputs_read_back(study: tuple[Path, dict]) -> None:
    """``--vtk --animate``: the flexible run's chain as a ParaView series and a GIF; the last VTU's
    tip (pose + elastic displacement) is the flexible tip of time_histories.csv."""
    import meshio
    from PIL import Image

    out, summary = study
    arm, _, _ = load_percussion_model()
    mesh = summary["mesh_outputs"]
    assert mesh["stored_instants"] >= 20 and mesh["animation"]["frames"] == mesh["stored_instants"]
    with Image.open(out / "mesh" / "animation.gif") as gif:
        assert gif.n_frames == mesh["stored_instants"]
    files = sorted((out / "mesh" / "vtk").glob("mesh_*.vtu"))
    assert len(files) == mesh["stored_instants"]
    last = meshio.read(files[-1])
    # --quick: one element a link, the links' end nodes apart (the joints tie them): 2 nodes a link
    assert len(last.points) == 2 * arm.n_joints
    assert sum(len(c.data) for c in last.cells if c.type == "line") == arm.n_joints
    rows = np.loadtxt(out / "time_histories.csv", delimiter=",", skiprows=1)
    header = (out / "time_histories.csv").read_text().splitlines()[0].split(",")
    col = {name: k for k, name in enumerate(header)}
    # undeformed start: the flexible tip starts on the rigid one; the CSV keeps 9 digits (0.5 m: 1e-9 m)
    tip_end = np.array([rows[0, col[f"tip_{a} [m]"]] + rows[-1, col[f"delta_flex_{a} [m]"]] for a in "xyz"])
    deformed = last.points + last.point_data["elastic_displacement"]
    np.testing.assert_allclose(deformed[-1], tip_end, rtol=0, atol=1e-8)


@pytest.mark.slow
def test_study_writes_every_output(study: tuple[Path, dict]) -> None:
    out, summary = study
    for name in ("tip_displacement.png", "joint_torques.png", "pan_layout.png", "error_planes.png",
                 "error_locus_on_note.png", "von_mises.png", "arm_motion.gif", "summary.json", "report.md", "time_histories.csv"):
        assert (out / name).stat().st_size > 0, name
    from PIL import Image

    with Image.open(out / "arm_motion.gif") as gif:
        assert gif.n_frames >= 10
    report = (out / "report.md").read_text()
    assert "the greatest deviation occurs when joint accelerations are at their minimum" in report


def test_summary_has_the_issue_keys_and_consistent_numbers(study: tuple[Path, dict]) -> None:
    _, s = study
    for key in ISSUE_KEYS:
        assert s[key] is not None, key
    assert s["move_time_s"] == 0.238 and s["end_time_s"] == 0.4 and s["note_size_mm"] == 75
    e = s["max_abs_error_after_move_mm"]
    assert set(e) == {"x", "y", "z", "total"}
    assert max(e["x"], e["y"], e["z"]) <= e["total"] <= (e["x"] ** 2 + e["y"] ** 2 + e["z"] ** 2) ** 0.5 + 1e-12
    assert s["error_to_note_ratio"] == pytest.approx(e["total"] / 75)
    assert len(s["max_joint_torque_Nm"]) == 4 and len(s["max_von_mises_MPa_by_link"]) == 4
    assert all(f > 0 for f in s["first_frequencies_hz_at_start"])
    # the flexible drives follow the joint laws (prescribed angles): tracking to solver tolerance
    assert s["flexible"]["max_joint_angle_tracking_error_rad"] < 1e-8
    assert s["rigid"]["tip_move_distance_mm"] == pytest.approx(430.0, abs=0.5)
    assert s["rigid"]["max_abs_torque_difference_RNEA_vs_Lagrange_Nm"] < 1e-6


def test_flexible_chain_matches_the_rigid_start_pose_and_masses() -> None:
    arm, _, settings = load_percussion_model()
    model = build_flexible_model(arm, settings)
    frames = forward_kinematics(arm.dh, np.zeros(4))
    for i, beam in enumerate(model.beams):
        np.testing.assert_allclose(beam.start, frames[i, :3, 3], atol=1e-15)
        np.testing.assert_allclose(beam.end, frames[i + 1, :3, 3], atol=1e-15)
    lumped = sum(m.mass for m in model.point_masses)
    beams = sum(link.beam_mass for link in arm.links)
    assert lumped + beams == pytest.approx(arm.link_masses().sum(), rel=1e-12)
    for joint, i in zip(model.joints, range(4)):
        np.testing.assert_allclose(np.asarray(joint.axis) / np.linalg.norm(joint.axis), frames[i, :3, 2], atol=1e-15)


def test_flexible_chain_rejects_a_rigid_link() -> None:
    from dataclasses import replace

    arm, _, settings = load_percussion_model()
    stiff = replace(arm, links=(replace(arm.links[0], flexible=False), *arm.links[1:]))
    with pytest.raises(ModelError, match="needs every link flexible"):
        build_flexible_model(stiff, FlexibleSettings(elements_per_link=(1, 1, 1, 1)))


def test_static_start_sags_less_than_the_dynamic_release(study: tuple[Path, dict]) -> None:
    _, s = study
    st = s["start_states"]
    assert st["used_for_the_main_results"] == "undeformed"
    # the static sag under gravity is positive and small against the error the motion causes
    assert 0 < st["static_sag_of_the_tip_at_t0_mm"] < 0.2 * st["max_abs_error_after_move_mm"]["static"]
    assert st["max_abs_error_after_move_mm"]["undeformed"] == pytest.approx(s["max_abs_error_after_move_mm"]["total"])


def test_flexible_settings_table_is_checked() -> None:
    from flexdyn.studies.percussion import parse_flexible_settings

    ok = parse_flexible_settings({"elements_per_link": 3, "time_step": "1 ms", "start": "static"}, 4)
    assert ok.elements_per_link == (3, 3, 3, 3) and ok.time_step == pytest.approx(1e-3) and ok.start == "static"
    with pytest.raises(ModelError) as info:
        parse_flexible_settings({"elements_per_link": [3, 0], "start": "sagged", "rho_inf": 2}, 4, source="arm.toml")
    text = str(info.value)
    assert "flexible.elements_per_link" in text and "flexible.start = 'sagged'" in text and "flexible.rho_inf = 2" in text


def test_reported_frequencies_are_mesh_converged() -> None:
    """The study's frequencies are Richardson-extrapolated from its mesh and one with twice the
    elements: on a coarse (2, 1, 2, 1) base they must land much closer to a 4x finer mesh than
    the base does (the element converges as O(h^2): the extrapolation removes the h^2 term, the
    4x mesh itself is still ~1/16 of the base's error off)."""
    from flexdyn.nonlinear.serial_arm import start_frequencies
    from flexdyn.studies.percussion import _converged_frequencies

    arm, _, s = load_percussion_model()
    base = FlexibleSettings(elements_per_link=(2, 1, 2, 1), time_step=s.time_step, rho_inf=s.rho_inf, start=s.start)
    f_base = _converged_frequencies(arm, base, extrapolate=False)
    f_rich = _converged_frequencies(arm, base, extrapolate=True)
    f_fine = start_frequencies(arm, FlexibleSettings(elements_per_link=(8, 4, 8, 4), time_step=s.time_step,
                                                     rho_inf=s.rho_inf, start=s.start))
    assert np.all(np.abs(f_rich - f_fine) < 0.25 * np.abs(f_base - f_fine))

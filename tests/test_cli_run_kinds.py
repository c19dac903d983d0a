"""``flexdyn run`` on the three kinds of model file: mechanism, serial arm, nonlinear system."""

import json
from pathlib import Path

import numpy as np
import pytest

from flexdyn.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_serial_arm_rigid_run_writes_outputs(tmp_path: Path) -> None:
    out = tmp_path / "arm"
    assert main(["run", str(EXAMPLES / "percussion_arm.toml"), "--method", "rigid", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "rigid"
    # the seed's move: the stick travels from G#4 to D4, placed 430 mm apart on the pan's outer
    # ring by the example's chosen D-H offsets (docs: percussion)
    start, end = np.array(summary["points_m"]["tip"]["start"]), np.array(summary["points_m"]["tip"]["end"])
    assert np.linalg.norm(end - start) == pytest.approx(0.430, abs=1e-3)
    assert (out / "joint_torques.png").stat().st_size > 0
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,")


def test_serial_arm_rejects_ked_with_a_clear_message(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["run", str(EXAMPLES / "percussion_arm.toml"), "--method", "ked", "--out", str(tmp_path / "x")])
    assert code == 2
    assert "serial arm file runs with rigid or nonlinear" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_nonlinear_system_file_runs(tmp_path: Path) -> None:
    out = tmp_path / "link"
    assert main(["run", str(EXAMPLES / "single_link.toml"), "--method", "nonlinear", "--out", str(out), "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "nonlinear"
    assert summary["time_span_s"][1] > 0
    assert summary["joints"]


def test_ked_run_summary_reports_the_deviation(tmp_path: Path) -> None:
    out = tmp_path / "boom"
    args = ["run", str(EXAMPLES / "hydraulic_boom.toml"), "--case", "lifting", "--method", "ked", "--out", str(out), "--quiet", "--no-plots"]
    assert main(args) == 0
    dev = json.loads((out / "summary.json").read_text())["end_effector"]["deviation_mm"]
    # a component never exceeds the magnitude; the start is static equilibrium, so the whole
    # deviation at t = 0 is the static sag and bounds it from below
    assert 0 < dev["static_at_start_mm"] <= dev["max_mm"] + 1e-9
    assert max(dev["max_horizontal_mm"], dev["max_vertical_mm"]) <= dev["max_mm"] + 1e-9
    assert dev["max_dynamic_mm"] > 0
    assert 0.0 <= dev["time_of_max_dynamic_s"] <= 4.0

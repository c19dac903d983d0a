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

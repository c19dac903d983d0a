"""Nonlinear model files: the example equals the study's model; errors name the field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.model.nonlinear_loader import is_flexible_system_file, load_flexible_system, run_nonlinear_model

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "single_link.toml"


def test_example_file_gives_the_pre_analysis_model():
    from flexdyn.nonlinear.simulate import simulate
    from flexdyn.studies.pre_analysis import fe_model

    system, cases = load_flexible_system(EXAMPLE)
    assert set(cases) == {"default", "quick"} and cases["default"].dt == pytest.approx(1e-4)
    assert is_flexible_system_file(EXAMPLE)
    from_file = run_nonlinear_model(EXAMPLE, "quick")
    in_code = simulate(fe_model(16), t_end=0.4, dt=1e-3)
    # same model, same solver settings: identical to round-off
    assert np.allclose(from_file["joint_angle:hub"], in_code["joint_angle:hub"], rtol=0, atol=1e-12)
    assert np.allclose(from_file["stress_vm:x0p33"], in_code["stress_vm:x0p33"], rtol=1e-12, atol=1e-3)
    assert from_file.meta["case"] == "quick"


def test_model_file_errors_are_collected_with_field_paths(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        """
[system]
dim = 2
[beams.link]
start = [0, 0]
end = ["-1 kg", 0]
n_elements = 4
section = "nope"
[joints.hub]
kind = "hinge"
b = "link.start"
[simulation]
t_end = "1 s"
dt = -1
"""
    )
    with pytest.raises(ModelError) as info:
        load_flexible_system(bad)
    text = str(info.value)
    assert "beams.link.end[0]" in text
    assert "beams.link.section" in text
    assert "joints.hub.kind" in text
    assert "simulation.dt" in text

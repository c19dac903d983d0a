"""Atomic output and the common result type."""

import json
from pathlib import Path

import numpy as np
import pytest

from flexdyn.io import atomic_output_dir, atomic_write_json
from flexdyn.results import SimulationResult


def test_failed_study_leaves_previous_results_untouched(tmp_path: Path) -> None:
    out = tmp_path / "study"
    with atomic_output_dir(out) as work:
        (work / "summary.json").write_text("{\"v\": 1}")
    with pytest.raises(RuntimeError):
        with atomic_output_dir(out) as work:
            (work / "summary.json").write_text("{\"v\": 2}")
            raise RuntimeError("solver failed half way")
    assert json.loads((out / "summary.json").read_text()) == {"v": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["study"]  # no partial directory left


def test_json_writer_converts_numpy_and_nan(tmp_path: Path) -> None:
    path = atomic_write_json(tmp_path / "s.json", {"a": np.float64(1.5), "b": np.array([1, 2]), "c": float("nan")})
    assert json.loads(path.read_text()) == {"a": 1.5, "b": [1, 2], "c": None}


def test_result_csv_flattens_vector_signals(tmp_path: Path) -> None:
    t = np.linspace(0, 1, 5)
    result = SimulationResult(
        method="rigid",
        time=t,
        signals={"point:A": np.column_stack([t, 2 * t]), "cylinder_force:c1": 3 * t},
        units={"point:A": "m", "cylinder_force:c1": "N"},
    )
    path = result.to_csv(tmp_path / "r.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header == ["time_s", "point:A_x [m]", "point:A_y [m]", "cylinder_force:c1 [N]"]
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 2], 2 * t)
    assert result.names("point") == ["A"]


def test_result_rejects_misaligned_signals() -> None:
    with pytest.raises(ValueError, match="signal 'x' has 3 samples for 4 times"):
        SimulationResult(method="rigid", time=np.zeros(4), signals={"x": np.zeros(3)})

"""`flexdyn run` writes the last instant's elastic state (``end_state.csv``) for the flexible
methods, in the initial-state file format, and a later run started from it with ``--state-file``
continues from that state (KED and nonlinear mechanisms, 2D and 3D ``[system]`` files)."""

import csv
from pathlib import Path

import numpy as np
import pytest

import flexdyn
from flexdyn.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _rows(path: Path) -> dict[tuple[str, int], np.ndarray]:
    with path.open() as f:
        reader = csv.reader(f)
        next(reader)
        return {(r[0], int(r[1])): np.array([float(x) for x in r[2:]]) for r in reader}


def _same_as_result(path: Path, result: flexdyn.SimulationResult) -> None:
    rows = _rows(path)
    assert result.end_state is not None
    assert len(rows) == sum(len(s.displacement) for s in result.end_state.values())
    for part, state in result.end_state.items():
        for node in range(len(state.displacement)):
            expected = np.concatenate((state.displacement[node], state.velocity[node]))
            # written with 17 significant digits: float64 exactly
            assert np.array_equal(rows[(part, node)], expected), (part, node)


def _run(args: list[str]) -> None:
    assert main(["run", *args, "--no-plots", "--quiet"]) == 0


def test_rigid_runs_write_no_end_state(tmp_path) -> None:
    _run([str(EXAMPLES / "hydraulic_boom.toml"), "--case", "holding", "--method", "rigid", "--out", str(tmp_path / "a")])
    assert not (tmp_path / "a" / "end_state.csv").exists()


@pytest.mark.parametrize("method", ["ked", "nonlinear"])
def test_mechanism_end_state_continues_the_run(tmp_path, method) -> None:
    # the boom held by its locked cylinder (a time-invariant case), released undeformed so that it
    # rings: a run started from the end state of that run must start where that one ended, which
    # neither the static nor the undeformed start does
    model = EXAMPLES / "hydraulic_boom.toml"
    first, second = tmp_path / "first", tmp_path / "second"
    _run([str(model), "--case", "holding", "--method", method, "--initial-state", "undeformed", "--out", str(first)])
    result = flexdyn.simulate(flexdyn.load(model), "holding", method, progress=False, initial_state="undeformed")
    _same_as_result(first / "end_state.csv", result)
    static = flexdyn.simulate(flexdyn.load(model), "holding", method, progress=False)
    _run([str(model), "--case", "holding", "--method", method, "--state-file", str(first / "end_state.csv"),
          "--out", str(second)])
    again = flexdyn.simulate(flexdyn.load(model), "holding", method, progress=False,
                             state_file=str(first / "end_state.csv"))
    tip = "deviation:T"
    scale = float(np.abs(result[tip]).max())
    # the end of the ringing run is far from the static and the undeformed starts
    assert np.abs(result[tip][-1] - static[tip][0]).max() > 1e-3 * scale
    assert np.abs(result[tip][-1]).max() > 1e-3 * scale
    # the state is read back exactly (float64 in the file); what remains is the round-off of
    # turning it into the method's coordinates
    assert np.abs(again[tip][0] - result[tip][-1]).max() <= 1e-9 * scale


def test_system_end_state_continues_the_run(tmp_path) -> None:
    # a [system] state file starts at t = 0: the free-swinging link's positions at the new start
    # are those where the first run ended (positions depend on the state only)
    model = EXAMPLES / "single_link.toml"
    out = tmp_path / "first"
    _run([str(model), "--case", "quick", "--method", "nonlinear", "--out", str(out)])
    result = flexdyn.simulate(flexdyn.load(model), "quick", "nonlinear", progress=False)
    _same_as_result(out / "end_state.csv", result)
    again = flexdyn.simulate(flexdyn.load(model), "quick", "nonlinear", progress=False,
                             state_file=str(out / "end_state.csv"))
    reach = float(np.abs(result["point:tip"]).max())
    assert np.abs(again["point:tip"][0] - result["point:tip"][-1]).max() <= 1e-12 * reach


def test_3d_system_end_state_is_the_last_instant(tmp_path) -> None:
    model = EXAMPLES / "rotating_guide.toml"
    out = tmp_path / "first"
    _run([str(model), "--method", "nonlinear", "--out", str(out)])
    result = flexdyn.simulate(flexdyn.load(model), None, "nonlinear", progress=False)
    _same_as_result(out / "end_state.csv", result)
    with (out / "end_state.csv").open() as f:
        assert next(csv.reader(f))[2:] == ["ux", "uy", "uz", "rx", "ry", "rz", "vx", "vy", "vz", "wx", "wy", "wz"]

"""Sweeps: the same numbers in a plain loop, on a local dask cluster and on a scheduler started
here; an interrupted sweep resumes without recomputing; a failed point is recorded; the forging
lift's dynamic deviation against its duration reproduces the study and its tau^-2 law."""

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flexdyn.cli.main import main
from flexdyn.model.fields import load_toml
from flexdyn.model.overrides import parse_variation
from flexdyn.studies.sweep import comparable_columns, plan_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]
FORGING = ROOT / "examples" / "forging_dds.toml"
SRC = ROOT / "src"
# short lifts (the KED run of a 2-6 s lift takes ~0.2 s) and one bad point: a negative duration
LIFTS = "signals.lift.duration,cases.lifting.t_end=2 s,3 s,4 s,-1 s,6 s"


def _plan(vary: str = LIFTS):  # type: ignore[no-untyped-def]
    return plan_sweep(load_toml(FORGING), source=str(FORGING), case="lifting", method="ked",
                      variations=[parse_variation(vary)], options={"n_segments": 20})


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _dask_cli() -> str:
    sibling = Path(sys.executable).with_name("dask")
    found = str(sibling) if sibling.exists() else shutil.which("dask")
    assert found, "the dask command-line tool (dask.distributed) is required"
    return found


def _stop(process: subprocess.Popen) -> None:  # type: ignore[type-arg]
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)


def _table(path: Path) -> pd.DataFrame:
    frame = pd.read_parquet(path / "table.parquet")
    return frame[comparable_columns(frame)]


def test_loop_local_cluster_and_scheduler_give_identical_tables(tmp_path: Path) -> None:
    plan = _plan()
    loop = run_sweep(plan, tmp_path / "loop", workers=0, progress=False, plots=False)
    assert loop.computed == 5 and loop.failed == 1
    bad = loop.rows[3]
    assert bad["status"] == "failed" and "duration" in bad["error"] and "must be positive" in bad["error"]
    assert all(r["status"] == "ok" for i, r in enumerate(loop.rows) if i != 3)

    local = run_sweep(plan, tmp_path / "local", workers=2, progress=False, plots=False)
    assert local.computed == 5

    scheduler_file = tmp_path / "scheduler.json"
    dask = _dask_cli()
    processes = []
    try:
        processes.append(subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file)],
            env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert scheduler_file.exists(), "the dask scheduler did not start within 60 s"
        import json

        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        processes.append(subprocess.Popen(
            [dask, "worker", address, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
            env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        remote = run_sweep(plan, tmp_path / "remote", scheduler=address, progress=False, plots=False)
    finally:
        for process in reversed(processes):
            _stop(process)
    assert remote.computed == 5

    reference = _table(tmp_path / "loop")
    assert len(reference) == 5 and "end_effector.deviation_mm.max_dynamic_mm" in reference.columns
    pd.testing.assert_frame_equal(reference, _table(tmp_path / "local"), check_exact=True)
    pd.testing.assert_frame_equal(reference, _table(tmp_path / "remote"), check_exact=True)
    csv = pd.read_csv(tmp_path / "loop" / "table.csv")
    assert list(csv["status"]) == ["ok", "ok", "ok", "failed", "ok"]


def test_interrupted_sweep_resumes_without_recomputing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep"
    vary = "signals.lift.duration,cases.lifting.t_end=" + ",".join(f"{d} s" for d in range(2, 14))
    command = [sys.executable, "-m", "flexdyn.cli.main", "sweep", str(FORGING), "--case", "lifting", "--method", "ked",
               "--segments", "20", "--vary", vary, "--workers", "0", "--quiet", "--no-plots", "--out", str(out)]
    process = subprocess.Popen(command, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            if len(list((out / "points").glob("*.json"))) >= 3:
                break
            time.sleep(0.02)
        process.send_signal(signal.SIGKILL)  # an interruption without any chance to clean up
        process.wait(timeout=10)
    finally:
        _stop(process)
    finished = {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("*.json")}
    assert 3 <= len(finished) < 12, f"kill landed after {len(finished)} of 12 points"
    assert not (out / "table.parquet").exists()  # the table is gathered only at the end
    # nothing half-written can look like a row: leftovers are hidden .tmp files, ignored
    assert all(not p.name.endswith(".tmp") for p in (out / "points").glob("*.json"))

    arguments = ["sweep", str(FORGING), "--case", "lifting", "--method", "ked", "--segments", "20", "--vary", vary,
                 "--workers", "0", "--quiet", "--no-plots", "--out", str(out)]
    capsys.readouterr()
    assert main(arguments) == 0
    assert f"({12 - len(finished)} computed, {len(finished)} reused, 0 failed)" in capsys.readouterr().out
    for name, mtime in finished.items():  # the finished rows were reused, not written again
        assert (out / "points" / name).stat().st_mtime_ns == mtime
    table = pd.read_parquet(out / "table.parquet")
    assert len(table) == 12 and (table["status"] == "ok").all()
    assert main(arguments) == 0  # a finished sweep run again computes nothing
    assert "(0 computed, 12 reused, 0 failed)" in capsys.readouterr().out
    pd.testing.assert_frame_equal(_table(out), table[comparable_columns(table)])


def test_forging_sweep_reproduces_the_study_and_its_tau_power_law(tmp_path: Path) -> None:
    """The sweep of lifting duration (study resolution of ``forging.run_cases(quick=True)``: 15
    samples a second, 40 KED segments) against the study's own pipeline (rigid motion on 50
    intervals and its dense output, then KED). The two rigid motions differ by the dense
    output's interpolation error, 4.5e-5 of the accelerations at 100 intervals and O(h^3), so
    ~4e-4 at 50: the inertial load, and the dynamic deviation linear in it, agree to 1e-3.
    The tau^-2 law: the fitted log-log slope within 0.15 of -2 (the study's own test and
    its derivation: the ringing of the two acceleration steps beats differently for each tau)."""
    from flexdyn.ked.options import KedOptions
    from flexdyn.ked.simulate import simulate_ked
    from flexdyn.rigid.dense_output import resample_motion
    from flexdyn.rigid.simulate import solve_rigid_motion
    from flexdyn.studies import forging

    taus = (20.0, 50.0, 100.0, 200.0)
    vary = "signals.lift.duration,cases.lifting.t_end=" + ",".join(f"{t:g} s" for t in taus)
    plan = plan_sweep(load_toml(FORGING), source=str(FORGING), case="lifting", method="ked",
                      variations=[parse_variation(vary), parse_variation(f"cases.lifting.dt={1 / 15!r}")], options={})
    outcome = run_sweep(plan, tmp_path / "sweep", workers=0, progress=False)
    table = pd.read_parquet(tmp_path / "sweep" / "table.parquet")
    swept = table["end_effector.deviation_mm.max_dynamic_mm"].to_numpy()
    assert outcome.failed == 0 and (tmp_path / "sweep" / "metric_vs_parameters.png").stat().st_size > 1000

    mechanism = forging.default_model()
    study = []
    for tau in taus:
        case = forging.lifting_case(mechanism, tau, 50)
        mech = __import__("dataclasses").replace(mechanism, cases={**mechanism.cases, case.name: case})
        motion = resample_motion(solve_rigid_motion(mech, case.name), np.linspace(0.0, tau, int(np.ceil(15 * tau)) + 1))
        study.append(forging.deviation_metrics(simulate_ked(mech, case.name, KedOptions(flexible="all"), rigid=motion))["max_dynamic_dev_mm"])
    np.testing.assert_allclose(swept, study, rtol=1e-3)
    slope = math.log(swept[-1] / swept[0]) / math.log(taus[-1] / taus[0])
    assert slope == pytest.approx(-2.0, abs=0.15)
    import json

    ranking = json.loads((tmp_path / "sweep" / "summary.json").read_text())["sensitivity"]
    assert ranking[0]["elasticity"] == pytest.approx(-2.0, abs=0.15)

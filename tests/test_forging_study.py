"""The forging study (reduced resolution): self-consistency of its numbers and its outputs.

The physics checks:
* by member: compliances in series add, so the static sag with all parts flexible equals the
  sum of the sags with the cylinders alone and the links alone, to within the coupling of the
  load paths (a few per cent: the links' flexibility changes the lever geometry seen by the
  cylinders only at second order). Each part alone never deviates more than all together,
  beyond that coupling.
* slow lifts: the sine ramp's inertial load scales as tau^-2, and so does the response to its
  acceleration steps; the dynamic deviation must fall as tau^-2 (slope within 0.15: the ringing
  of the two steps beats differently for each tau), and a 200 s lift must sit on the
  quasi-static deflection (dynamic part below 1e-3 of the static sag).
"""

import json
import math
import resource

import numpy as np
import pytest

from flexdyn.studies import forging
from flexdyn.studies.forging_report import verdicts

COUPLING = 0.10


@pytest.fixture(scope="module")
def cases():  # type: ignore[no-untyped-def]
    return forging.run_cases(forging.default_model(), quick=True, progress=False, workers=2)


@pytest.fixture(scope="module")
def summary(cases):  # type: ignore[no-untyped-def]
    return forging.summarize(cases, runtime_s=0.0)


def test_static_sag_splits_between_members(cases) -> None:  # type: ignore[no-untyped-def]
    for case in cases:
        sag = {k: forging.deviation_metrics(case.ked[k])["static_sag_mm"] for k in forging.FLEXIBLE_CHOICES}
        assert sag["all"] == pytest.approx(sag["cylinders"] + sag["links"], rel=0.05), case.label


def test_by_member_bounded_by_all(summary) -> None:  # type: ignore[no-untyped-def]
    for lift in summary["lifting"]:
        by = lift["by_member"]
        assert by["cylinders"] <= (1 + COUPLING) * by["all"]
        assert by["links"] <= (1 + COUPLING) * by["all"]
        totals = lift["by_member_max_dev_mm"]
        assert max(totals["cylinders"], totals["links"]) <= totals["all"] * (1 + COUPLING)


def test_slow_lifts_approach_quasi_static(summary) -> None:  # type: ignore[no-untyped-def]
    lifts = summary["lifting"]
    taus = [lift["tau_s"] for lift in lifts]
    dyn = [lift["max_dynamic_dev_mm"] for lift in lifts]
    slope = (math.log(dyn[-1]) - math.log(dyn[0])) / (math.log(taus[-1]) - math.log(taus[0]))
    assert slope == pytest.approx(-2.0, abs=0.15)
    slowest = lifts[-1]
    assert slowest["max_dynamic_dev_mm"] < 1e-3 * slowest["static_sag_max_mm"]
    assert slowest["max_dev_mm"] == pytest.approx(slowest["static_sag_max_mm"], rel=1e-3)


def test_undeformed_start_drops_the_load(summary) -> None:  # type: ignore[no-untyped-def]
    # a load dropped onto springs swings to twice its static deflection: the dynamic part
    # reaches the static sag at the start (at least), and damping confines it to the start
    for lift in summary["lifting"]:
        assert lift["undeformed_start"]["max_dynamic_dev_mm"] >= 0.95 * lift["static_sag_mm"]
        damped = lift["undeformed_start_damped"]
        assert damped["max_dynamic_dev_second_half_mm"] < 0.05 * damped["max_dynamic_dev_first_half_mm"]


def test_every_conclusion_gets_a_verdict_with_numbers(summary) -> None:  # type: ignore[no-untyped-def]
    found = verdicts(summary)
    assert len(found) == 5
    assert all(any(ch.isdigit() for ch in v.evidence) for v in found)
    assert found[0].holds is True  # cylinders dominate: FORGING.md's axial estimate, 3.2e9 vs 2.7e8 N/m


@pytest.fixture(scope="module")
def written(tmp_path_factory):  # type: ignore[no-untyped-def]
    """The quick study written twice: in this process (1 worker) and on 2 worker processes."""
    out = {}
    for workers in (1, 2):
        folder = tmp_path_factory.mktemp(f"workers{workers}") / "forging"
        children_cpu = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        summary = forging.run_study(folder, quick=True, progress=False, workers=workers)
        out[workers] = (folder, summary, resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - children_cpu)
    return out


def _numbers(tree, path=""):  # type: ignore[no-untyped-def]
    """Every number of a summary.json tree as (path, value), booleans and strings included."""
    if isinstance(tree, dict):
        return [item for k, v in tree.items() for item in _numbers(v, f"{path}/{k}")]
    if isinstance(tree, list):
        return [item for i, v in enumerate(tree) for item in _numbers(v, f"{path}/{i}")]
    return [(path, tree)]


@pytest.mark.slow
def test_parallel_cases_are_the_serial_ones_to_the_bit(cases) -> None:  # type: ignore[no-untyped-def]
    serial = forging.run_cases(forging.default_model(), quick=True, progress=False, workers=1)
    assert [c.label for c in serial] == [c.label for c in cases]
    compared = 0
    for one, two in zip(serial, cases):
        assert set(one.ked) == set(two.ked)
        for one_run, two_run in [(one.rigid, two.rigid)] + [(one.ked[k], two.ked[k]) for k in one.ked]:
            assert one_run.signals.keys() == two_run.signals.keys()
            for name, values in one_run.signals.items():
                assert np.array_equal(values, two_run.signals[name], equal_nan=True), (one.label, name)
                compared += values.size
    assert compared > 10**6


@pytest.mark.slow
def test_parallel_study_is_the_serial_one_to_the_bit(written) -> None:  # type: ignore[no-untyped-def]
    (serial, _, _), (parallel, _, children_cpu) = written[1], written[2]
    # the cases did run in the worker processes: most of the study's ~10 s of CPU is theirs
    assert children_cpu > 2.0
    timings = {"/runtime_s", "/cross_check/nonlinear/runtime_s"}  # wall times: the only numbers allowed to differ
    one, two = (dict(_numbers(json.loads((folder / "summary.json").read_text()))) for folder in (serial, parallel))
    assert set(one) == set(two)
    assert len(one) > 200
    differ = [(k, one[k], two[k]) for k in one if k not in timings and not (one[k] == two[k] or (one[k] != one[k] and two[k] != two[k]))]
    assert differ == []
    tables = sorted(p.name for p in serial.glob("results_*.csv"))
    assert len(tables) == 7 and tables == sorted(p.name for p in parallel.glob("results_*.csv"))
    for name in tables:
        assert (serial / name).read_bytes() == (parallel / name).read_bytes(), name


@pytest.mark.slow
def test_study_writes_everything(written) -> None:  # type: ignore[no-untyped-def]
    out, summary, _ = written[1]
    names = {p.name for p in out.iterdir()}
    for required in (
        "fig5_trajectory_by_member.png",
        "fig6_trajectories_by_tau.png",
        "fig7_horizontal_displacement.png",
        "fig8_vertical_displacement.png",
        "fig9_leaning_trajectories.png",
        "fig_natural_frequencies.png",
        "summary.json",
        "report.md",
    ):
        assert required in names
    assert len([n for n in names if n.startswith("results_") and n.endswith(".csv")]) == 7
    written = json.loads((out / "summary.json").read_text())
    assert [lift["tau_s"] for lift in written["lifting"]] == [20, 50, 100, 200]
    assert [lean["position"] for lean in written["leaning"]] == ["lowest", "middle", "highest"]
    for key in ("max_dev_mm", "max_dev_horizontal_mm", "max_dev_vertical_mm", "static_sag_mm",
                "max_dynamic_dev_mm", "time_of_max_dynamic_dev_s", "by_member"):
        assert key in written["lifting"][0]
    assert set(written["natural_frequencies_hz"]) == {"lowest", "middle", "highest"}
    cross = written["cross_check"]
    assert cross["tau_s"] == 20 and {"static_sag_mm", "max_dynamic_dev_mm"} <= set(cross["ked"]) & set(cross["nonlinear"])
    assert "Second opinion" in (out / "report.md").read_text()
    assert written["runtime_s"] == pytest.approx(summary["runtime_s"])
    assert "holds" in (out / "report.md").read_text()

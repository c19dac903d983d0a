"""The DDS forging-manipulator study: seed 000 rebuilt end to end.

Runs, on the reconstructed machine (``examples/forging_dds.toml``):

* lifting with the seed's sine ramp for tau = 20, 50, 100 and 200 s (c1 drives, c2 and c3
  locked), rigid and KED with the flexible parts "all", "cylinders" and "links", and "all" again
  from an undeformed start (the naive initial state of DESIGN.md 3.5);
* leaning at v0 = 35 mm/s over the whole stroke of c3 at the lowest, middle and highest position
  (c1 held, c2 locked), rigid and KED with the same three choices.

and writes the seed's figures (5 to 9), the natural frequencies along the lift, one CSV table
per case, ``summary.json`` and ``report.md`` (`flexdyn.studies.forging_report`).

The rigid motion is smooth on the scale of the motion's duration, so the rigid solver visits
`RIGID_INTERVALS` intervals whatever the duration; the elastic response rings at the
structure's frequencies, so the KED outputs are sampled `SAMPLES_PER_SECOND` times a second
(about 20 per period of the first mode) on the rigid motion's dense output
(`flexdyn.rigid.dense_output`, whose interpolation error is ~1e-8 m here).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from flexdyn.io import atomic_output_dir, atomic_write_csv, atomic_write_json, atomic_write_text
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.model.mechanism import LoadCase, Mechanism
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.model.signals import ConstantSignal, SineRampSignal
from flexdyn.post.forging_runs import CaseRuns
from flexdyn.post.summary import deviation_summary
from flexdyn.progress import progress_bar
from flexdyn.results import SimulationResult
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import RigidMotion, solve_rigid_motion, to_result

STUDY_NAME = "forging"

FloatArray = NDArray[np.float64]

TONG = "A"
TAUS_S = (20.0, 50.0, 100.0, 200.0)
POSITIONS = ("lowest", "middle", "highest")
FLEXIBLE_CHOICES = ("all", "cylinders", "links")
RIGID_INTERVALS = 100
SAMPLES_PER_SECOND = 60.0  # about 20 samples per period of the first mode (~3 Hz)
COMPARISON_DAMPING = 0.05  # CHOSEN modal damping ratio for the damped undeformed-start comparison
MODEL_FILE = Path(__file__).resolve().parent / "data" / "forging_dds.toml"


def default_model() -> Mechanism:
    """The reconstructed forging manipulator shipped with flexdyn."""
    return load_mechanism(MODEL_FILE)


def lifting_case(mechanism: Mechanism, tau: float, n_intervals: int) -> LoadCase:
    """The model's lifting case with the sine ramp stretched to ``tau`` seconds."""
    base = mechanism.case("lifting")
    ramp = base.drivers["c1"]
    if not isinstance(ramp, SineRampSignal):
        raise TypeError(f"lifting case: c1 must be driven by a sine ramp, got {type(ramp).__name__}")
    drivers = dict(base.drivers)
    drivers["c1"] = dataclasses.replace(ramp, duration=tau)
    return dataclasses.replace(base, name=f"lifting_tau{tau:g}", drivers=drivers, t_end=tau, dt=tau / n_intervals)


def leaning_case(mechanism: Mechanism, position: str, n_intervals: int) -> LoadCase:
    """The model's leaning case with c1 held at the lowest, middle or highest position."""
    base = mechanism.case("leaning")
    c1 = mechanism.cylinder("c1")
    lengths = {
        "lowest": c1.min_length,
        "middle": float(base.drivers["c1"].evaluate(np.zeros(1))[0][0]),
        "highest": c1.min_length + c1.stroke,
    }
    drivers = dict(base.drivers)
    drivers["c1"] = ConstantSignal(name=f"c1_{position}", value=lengths[position])
    duration = base.t_end - base.t_start
    return dataclasses.replace(base, name=f"leaning_{position}", drivers=drivers, dt=duration / n_intervals)


#: the study reports each run's self-check estimate (summary.json) instead of stopping on it: the
#: undamped ringing's phase over a whole slow lift needs more segments than the quick grid allows
SELF_CHECK: Literal["warn"] = "warn"


def _ked_variants(mechanism: Mechanism, case: str, motion: RigidMotion, *, undeformed: bool, mesh: bool
                  ) -> dict[str, SimulationResult]:
    # the variants of one case share the structures and the prepared instants (`cache`); the
    # study reports no joint forces and no stresses, so none are recovered (the mesh fields only
    # for the run it exports, ``mesh``: all flexible)
    shared: dict[str, Any] = {}

    def ked(flexible: str, fields: bool = False, **options: Any) -> SimulationResult:
        opts = KedOptions(flexible=flexible, check=SELF_CHECK, reactions=False, fields=fields, **options)
        return simulate_ked(mechanism, case, opts, rigid=motion, cache=shared)

    runs = {choice: ked(choice, fields=mesh and choice == "all") for choice in FLEXIBLE_CHOICES}
    # the seed's structure (no geometric stiffness) beside it: what the geometric stiffness changes
    runs["all_no_geometric"] = ked("all", geometric=False)
    if undeformed:
        runs["all_undeformed"] = ked("all", initial_state="undeformed")
        # the same naive start on a machine with some damping: where the "initial stage" goes
        runs["all_undeformed_damped"] = ked("all", initial_state="undeformed", damping_ratio=COMPARISON_DAMPING)
    return runs


def run_cases(mechanism: Mechanism, *, quick: bool = False, progress: bool = True) -> list[CaseRuns]:
    """Solve every case of the study (rigid once per case, then the KED variants)."""
    n_intervals = 50 if quick else RIGID_INTERVALS
    rate = 15.0 if quick else SAMPLES_PER_SECOND
    specs: list[tuple[str, float | None, str | None, LoadCase]] = [
        ("lifting", tau, None, lifting_case(mechanism, tau, n_intervals)) for tau in TAUS_S
    ] + [("leaning", None, pos, leaning_case(mechanism, pos, n_intervals)) for pos in POSITIONS]
    # the study's cases join the model's own, so that every solver can find them by name
    mechanism = dataclasses.replace(mechanism, cases={**mechanism.cases, **{s[3].name: s[3] for s in specs}})
    out: list[CaseRuns] = []
    with progress_bar(len(specs), "forging study", unit="case", enabled=progress) as advance:
        for kind, tau, position, case in specs:
            coarse = solve_rigid_motion(mechanism, case.name)
            n_out = max(n_intervals, int(np.ceil(rate * (case.t_end - case.t_start))))
            motion = resample_motion(coarse, np.linspace(case.t_start, case.t_end, n_out + 1))
            runs = CaseRuns(
                kind=kind,
                label=case.name.replace(".", "p"),
                duration_s=case.t_end - case.t_start,
                tau_s=tau,
                position=position,
                rigid=to_result(motion),
            )
            runs.ked = _ked_variants(mechanism, case.name, motion, undeformed=kind == "lifting",
                                     mesh=kind == "lifting" and tau == min(TAUS_S))
            out.append(runs)
            advance()
    return out


# ---- metrics ---------------------------------------------------------------------------------


def _norm(v: FloatArray) -> FloatArray:
    return np.asarray(np.linalg.norm(v, axis=1))


#: the study's names (summary.json of the study) for the keys of the one deviation metric
STUDY_METRIC_NAMES = {
    "max_mm": "max_dev_mm", "max_horizontal_mm": "max_dev_horizontal_mm", "max_vertical_mm": "max_dev_vertical_mm",
    "static_at_start_mm": "static_sag_mm", "static_max_mm": "static_sag_max_mm", "max_dynamic_mm": "max_dynamic_dev_mm",
    "max_dynamic_horizontal_mm": "max_dynamic_dev_horizontal_mm", "max_dynamic_vertical_mm": "max_dynamic_dev_vertical_mm",
    "time_of_max_dynamic_s": "time_of_max_dynamic_dev_s",
}


def deviation_metrics(result: SimulationResult, point: str = TONG) -> dict[str, float]:
    """Extremes of the deviation of ``point`` (flexible minus rigid), in mm and s: the one
    metric (`flexdyn.post.summary.deviation_summary`) under the study's names."""
    metric = deviation_summary(result, point)
    return {STUDY_METRIC_NAMES[k]: metric[k] for k in STUDY_METRIC_NAMES}


def halves(result: SimulationResult, point: str = TONG) -> tuple[float, float]:
    """Maximum dynamic deviation (mm) in the first and in the second half of the motion."""
    t = result.time
    dyn = _norm(result[f"dynamic_deviation:{point}"])
    mid = 0.5 * (t[0] + t[-1])
    return 1e3 * float(dyn[t <= mid].max()), 1e3 * float(dyn[t >= mid].max())


def frequencies_hz(result: SimulationResult, index: int) -> list[float]:
    """The natural frequencies (Hz) the KED result reports at sample ``index``."""
    names = sorted(result.names("frequency"), key=int)
    return [float(result[f"frequency:{k}"][index]) for k in names]


def summarize(cases: list[CaseRuns], runtime_s: float) -> dict[str, Any]:
    """The study's ``summary.json`` (lengths in mm, times in s, frequencies in Hz)."""
    lifting = []
    for c in (c for c in cases if c.kind == "lifting"):
        entry: dict[str, Any] = {"tau_s": c.tau_s}
        entry.update(deviation_metrics(c.ked["all"]))
        entry["by_member"] = {k: deviation_metrics(c.ked[k])["max_dynamic_dev_mm"] for k in FLEXIBLE_CHOICES}
        entry["by_member_max_dev_mm"] = {k: deviation_metrics(c.ked[k])["max_dev_mm"] for k in FLEXIBLE_CHOICES}
        for variant, key in (("all_undeformed", "undeformed_start"), ("all_undeformed_damped", "undeformed_start_damped")):
            m = deviation_metrics(c.ked[variant])
            first, second = halves(c.ked[variant])
            entry[key] = {
                "max_dev_mm": m["max_dev_mm"],
                "max_dynamic_dev_mm": m["max_dynamic_dev_mm"],
                "time_of_max_dynamic_dev_s": m["time_of_max_dynamic_dev_s"],
                "max_dynamic_dev_first_half_mm": first,
                "max_dynamic_dev_second_half_mm": second,
            }
        entry["undeformed_start_damped"]["damping_ratio"] = COMPARISON_DAMPING
        first, second = halves(c.ked["all"])
        entry["max_dynamic_dev_first_half_mm"], entry["max_dynamic_dev_second_half_mm"] = first, second
        lifting.append(entry)
    leaning = []
    for c in (c for c in cases if c.kind == "leaning"):
        m = deviation_metrics(c.ked["all"])
        first, second = halves(c.ked["all"])
        leaning.append(
            {
                "position": c.position,
                "max_dev_mm": m["max_dev_mm"],
                "max_dynamic_dev_mm": m["max_dynamic_dev_mm"],
                "time_of_max_dynamic_dev_s": m["time_of_max_dynamic_dev_s"],
                "static_sag_mm": m["static_sag_mm"],
                "max_dynamic_dev_first_half_mm": first,
                "max_dynamic_dev_second_half_mm": second,
                "by_member": {k: deviation_metrics(c.ked[k])["max_dynamic_dev_mm"] for k in FLEXIBLE_CHOICES},
            }
        )
    geometric = []
    for c in cases:
        with_g, without = deviation_metrics(c.ked["all"]), deviation_metrics(c.ked["all_no_geometric"])
        geometric.append(
            {
                "case": c.label,
                **{f"{k}_with_mm": with_g[k] for k in ("max_dev_mm", "static_sag_mm", "max_dynamic_dev_mm")},
                **{f"{k}_without_mm": without[k] for k in ("max_dev_mm", "static_sag_mm", "max_dynamic_dev_mm")},
                "first_frequency_with_hz": frequencies_hz(c.ked["all"], 0)[0],
                "first_frequency_without_hz": frequencies_hz(c.ked["all_no_geometric"], 0)[0],
            }
        )
    fastest = next(c for c in cases if c.kind == "lifting")
    n = len(fastest.time)
    freqs = {
        "lowest": frequencies_hz(fastest.ked["all"], 0),
        "middle": frequencies_hz(fastest.ked["all"], n // 2),
        "highest": frequencies_hz(fastest.ked["all"], n - 1),
    }
    estimates = {f"{c.label}/{k}": float(r.meta.get("error_estimate", float("nan"))) for c in cases for k, r in c.ked.items()}
    return {
        "lifting": lifting, "leaning": leaning, "natural_frequencies_hz": freqs, "geometric_stiffness": geometric,
        "ked_error_estimates": estimates, "ked_error_estimate_max": max(estimates.values()), "runtime_s": runtime_s,
    }


# ---- tables ----------------------------------------------------------------------------------


def write_case_csv(path: Path, case: CaseRuns) -> None:
    """One CSV per case: the rigid tong path, each variant's deviations and the cylinder forces."""
    t = case.time
    rigid_a = case.rigid[f"point:{TONG}"]
    header = ["time_s", "rigid_tong_x_m", "rigid_tong_y_m"]
    cols: list[FloatArray] = [t, rigid_a[:, 0], rigid_a[:, 1]]
    for variant, result in case.ked.items():
        dev = result[f"deviation:{TONG}"]
        dyn = result[f"dynamic_deviation:{TONG}"]
        header += [f"{variant}_dev_x_mm", f"{variant}_dev_y_mm", f"{variant}_dynamic_dev_x_mm", f"{variant}_dynamic_dev_y_mm"]
        cols += [1e3 * dev[:, 0], 1e3 * dev[:, 1], 1e3 * dyn[:, 0], 1e3 * dyn[:, 1]]
    for name in case.rigid.names("cylinder_length"):
        header += [f"{name}_length_m", f"{name}_rigid_force_kN", f"{name}_ked_all_force_kN"]
        cols += [
            case.rigid[f"cylinder_length:{name}"],
            1e-3 * case.rigid[f"cylinder_force:{name}"],
            1e-3 * case.ked["all"][f"cylinder_force:{name}"],
        ]
    for k in sorted(case.ked["all"].names("frequency"), key=int):
        header.append(f"frequency_{k}_Hz")
        cols.append(case.ked["all"][f"frequency:{k}"])
    atomic_write_csv(path, header, cols)


# ---- driver ----------------------------------------------------------------------------------


def second_opinion(mechanism: Mechanism, cases: list[CaseRuns], *, quick: bool) -> dict[str, Any]:
    """The tau = 20 s lift on the nonlinear method beside KED (`flexdyn.studies.forging_cross_check`)."""
    from flexdyn.studies.forging_cross_check import TAU_S, cross_check

    lift = next(c for c in cases if c.kind == "lifting" and c.tau_s == TAU_S)
    case = lifting_case(mechanism, TAU_S, 50 if quick else RIGID_INTERVALS)
    return cross_check(mechanism, case, lift.ked["all"], point=TONG, quick=quick)


def run_study(out_dir: Path, *, quick: bool = False, model: Path | None = None, progress: bool = True,
              mesh: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run the whole study and write its figures, tables, summary and report into ``out_dir``.

    The directory is replaced atomically: a failed run leaves any previous results untouched.
    ``mesh``: keywords of `flexdyn.post.field_outputs.write_field_outputs` (``vtk``, ``animate``,
    ``magnification``, ``max_instants``) for the fastest lift, all flexible, into
    ``<out_dir>/mesh_<case>/`` (``flexdyn study forging --vtk --animate``).
    """
    from flexdyn.post import forging_plots as plots
    from flexdyn.studies.forging_report import render_report

    start = time.perf_counter()
    mechanism = load_mechanism(model) if model is not None else default_model()
    cases = run_cases(mechanism, quick=quick, progress=progress)
    cross = second_opinion(mechanism, cases, quick=quick)
    runtime = time.perf_counter() - start
    summary = summarize(cases, runtime)
    summary["cross_check"] = cross
    summary["quick"] = quick
    with atomic_output_dir(out_dir) as work:
        for case in cases:
            write_case_csv(work / f"results_{case.label}.csv", case)
        figures = plots.write_all(cases, work)
        if mesh:
            from flexdyn.post.field_outputs import write_field_outputs

            lift = min((c for c in cases if c.kind == "lifting"), key=lambda c: c.tau_s or 0.0)
            summary["mesh_outputs"] = write_field_outputs(lift.ked["all"], work / f"mesh_{lift.label}",
                                                          title=f"forging {lift.label} (KED, all flexible)", **mesh)
        atomic_write_json(work / "summary.json", summary)
        atomic_write_text(work / "report.md", render_report(summary, figures, mechanism))
    return summary

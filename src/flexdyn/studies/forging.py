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
from flexdyn.ked.simulate import release_instants, simulate_ked
from flexdyn.model.mechanism import LoadCase, Mechanism
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.model.signals import ConstantSignal, SineRampSignal
from flexdyn.post.forging_runs import CaseRuns
from flexdyn.post.summary import deviation_summary
from flexdyn.progress import progress_bar
from flexdyn.results import SimulationResult
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import RigidMotion, solve_rigid_motion, to_result
from flexdyn.studies.parallel import Work, worker_pool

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

    runs = {}
    for choice in FLEXIBLE_CHOICES:
        runs[choice] = ked(choice, fields=mesh and choice == "all")
        if choice != "all":  # no later variant runs on these structures: their instants go
            release_instants(shared, choice, geometric=True)
    # the seed's structure (no geometric stiffness) beside it: what the geometric stiffness changes
    runs["all_no_geometric"] = ked("all", geometric=False)
    release_instants(shared, "all", geometric=False)
    if undeformed:
        runs["all_undeformed"] = ked("all", initial_state="undeformed")
        # the same naive start on a machine with some damping: where the "initial stage" goes
        runs["all_undeformed_damped"] = ked("all", initial_state="undeformed", damping_ratio=COMPARISON_DAMPING)
    return runs


@dataclasses.dataclass(frozen=True, slots=True)
class CaseSpec:
    """One case of the study: a lift (``tau``) or a leaning position, and its load case."""

    kind: str  # "lifting" or "leaning"
    tau: float | None
    position: str | None
    case: LoadCase


#: cost of each case (rigid + every KED variant) and of the second opinion, s: the order in which
#: the pool starts them, longest first (the pieces one after the other in one process, wall time,
#: median of 3, `benchmarks/forging_study.py`; main at 58f532f: host-DOF self-check levels, the
#: body-axes assembly, the block mass factors, the compiled kinematics; 14:41 UTC, load ~1). Only
#: the order matters; a piece not listed goes by its duration.
EXPECTED_COST_S = {"lifting_tau20": 0.96, "lifting_tau50": 1.40, "lifting_tau100": 1.04, "lifting_tau200": 0.89,
                   "leaning_lowest": 0.80, "leaning_middle": 0.72, "leaning_highest": 0.82, "second_opinion": 0.19}


def _resolution(quick: bool) -> tuple[int, float]:
    """Rigid intervals per case and KED samples per second."""
    return (50, 15.0) if quick else (RIGID_INTERVALS, SAMPLES_PER_SECOND)


def study_cases(mechanism: Mechanism, *, quick: bool = False) -> tuple[Mechanism, list[CaseSpec]]:
    """The study's seven cases, and the mechanism with them among its own cases (so that every
    solver finds them by name)."""
    n_intervals, _ = _resolution(quick)
    specs = [CaseSpec("lifting", tau, None, lifting_case(mechanism, tau, n_intervals)) for tau in TAUS_S]
    specs += [CaseSpec("leaning", None, pos, leaning_case(mechanism, pos, n_intervals)) for pos in POSITIONS]
    mechanism = dataclasses.replace(mechanism, cases={**mechanism.cases, **{s.case.name: s.case for s in specs}})
    return mechanism, specs


def solve_case(mechanism: Mechanism, spec: CaseSpec, quick: bool = False) -> CaseRuns:
    """One case: its rigid motion, then its KED variants (which share one cache: they stay together)."""
    n_intervals, rate = _resolution(quick)
    case = spec.case
    coarse = solve_rigid_motion(mechanism, case.name)
    n_out = max(n_intervals, int(np.ceil(rate * (case.t_end - case.t_start))))
    motion = resample_motion(coarse, np.linspace(case.t_start, case.t_end, n_out + 1))
    runs = CaseRuns(
        kind=spec.kind,
        label=case.name.replace(".", "p"),
        duration_s=case.t_end - case.t_start,
        tau_s=spec.tau,
        position=spec.position,
        rigid=to_result(motion),
    )
    runs.ked = _ked_variants(mechanism, case.name, motion, undeformed=spec.kind == "lifting",
                             mesh=spec.kind == "lifting" and spec.tau == min(TAUS_S))
    return runs


def _cost(name: str, duration_s: float) -> float:
    return EXPECTED_COST_S.get(name, duration_s / 100.0)


def study_work(mechanism: Mechanism, *, quick: bool, second_opinion: bool) -> list[Work[Any]]:
    """The study's independent pieces: each case, and (``second_opinion``) the nonlinear lift."""
    from flexdyn.studies.forging_cross_check import TAU_S, nonlinear_opinion

    with_cases, specs = study_cases(mechanism, quick=quick)
    work: list[Work[Any]] = [Work(name=s.case.name, fn=solve_case, args=(with_cases, s, quick),
                                  cost=_cost(s.case.name, s.case.t_end - s.case.t_start)) for s in specs]
    if second_opinion:
        lift = lifting_case(mechanism, TAU_S, _resolution(quick)[0])
        work.append(Work(name="second_opinion", fn=nonlinear_opinion, args=(mechanism, lift),
                         cost=_cost("second_opinion", TAU_S)))
    return work


def _run_study_work(work: list[Work[Any]], *, workers: int | None, progress: bool) -> list[Any]:
    with worker_pool(workers, len(work)) as pool:  # the workers start before the bar's thread
        with progress_bar(len(work), "forging study", unit="run", enabled=progress) as advance:
            return pool.run(work, on_done=lambda _name: advance())


def run_cases(mechanism: Mechanism, *, quick: bool = False, progress: bool = True,
              workers: int | None = None) -> list[CaseRuns]:
    """Solve every case of the study (rigid once per case, then the KED variants), the cases on
    ``workers`` processes (`flexdyn.studies.parallel`; ``None``: one per usable core; 1: a plain
    loop in this process). The results do not depend on ``workers``."""
    work = study_work(mechanism, quick=quick, second_opinion=False)
    return _run_study_work(work, workers=workers, progress=progress)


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


def compute(mechanism: Mechanism, *, quick: bool = False, progress: bool = True,
            workers: int | None = None) -> tuple[list[CaseRuns], dict[str, Any]]:
    """The study's computing part: every case (`run_cases`) and the second opinion, the tau = 20 s
    lift on the nonlinear method beside KED (`flexdyn.studies.forging_cross_check`), all on
    ``workers`` processes (the nonlinear run needs no KED result; only the comparison does)."""
    from flexdyn.studies.forging_cross_check import TAU_S, compare_with_ked

    *cases, (nonlinear, nonlinear_s) = _run_study_work(study_work(mechanism, quick=quick, second_opinion=True),
                                                       workers=workers, progress=progress)
    lift = next(c for c in cases if c.kind == "lifting" and c.tau_s == TAU_S)
    cross = compare_with_ked(lifting_case(mechanism, TAU_S, _resolution(quick)[0]), lift.ked["all"], nonlinear,
                             nonlinear_s, point=TONG, quick=quick)
    return cases, cross


def run_study(out_dir: Path, *, quick: bool = False, model: Path | None = None, progress: bool = True,
              mesh: dict[str, Any] | None = None, workers: int | None = None) -> dict[str, Any]:
    """Run the whole study and write its figures, tables, summary and report into ``out_dir``.

    The directory is replaced atomically: a failed run leaves any previous results untouched.
    ``mesh``: keywords of `flexdyn.post.field_outputs.write_field_outputs` (``vtk``, ``animate``,
    ``magnification``, ``max_instants``) for the fastest lift, all flexible, into
    ``<out_dir>/mesh_<case>/`` (``flexdyn study forging --vtk --animate``). ``workers``: processes
    for the seven cases and the second opinion's nonlinear run (see `run_cases`).
    """
    from flexdyn.post import forging_plots as plots
    from flexdyn.studies.forging_cross_check import TAU_S, compare_with_ked
    from flexdyn.studies.forging_report import render_report

    start = time.perf_counter()
    mechanism = load_mechanism(model) if model is not None else default_model()
    *cases, (nonlinear, nonlinear_s) = _run_study_work(study_work(mechanism, quick=quick, second_opinion=True),
                                                       workers=workers, progress=progress)
    lift = next(c for c in cases if c.kind == "lifting" and c.tau_s == TAU_S)
    cross = compare_with_ked(lifting_case(mechanism, TAU_S, _resolution(quick)[0]), lift.ked["all"], nonlinear,
                             nonlinear_s, point=TONG, quick=quick)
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

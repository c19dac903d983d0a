"""The forging study's second opinion: the tau = 20 s lift with the nonlinear method beside KED.

Both methods run the same machine with every part flexible (links as beams, every cylinder an
oil spring of `flexdyn.model.hydraulics`), both start at rest in static equilibrium, both undamped.
What the nonlinear method adds: geometric stiffness (the preloaded hangers and cylinders turn
with their loads: pendulum stiffness, `N/l` across each cylinder), large rotations of the
elastic deflection, the coupling of the elastic motion with the rigid one, and exact
(Reissner) beams instead of KED's linearised frozen-segment structure.

`NONLINEAR_STEP_S` comes from the convergence study in ``benchmarks/forging_cross_check.py``:
the coarsest step whose maximum dynamic deviation is within 1 % of the finest run.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

from flexdyn.model.mechanism import LoadCase, Mechanism
from flexdyn.results import SimulationResult

TAU_S = 20.0
#: output step of the nonlinear run, s (the KED study samples at 60 per second)
OUTPUT_STEP_S = 1.0 / 60.0
#: nonlinear steps per output step: h = 1/60 s. Convergence (benchmarks/forging_cross_check.py):
#: the maximum dynamic tong deviation at h = 16.7 / 8.3 / 3.3 / 1.7 ms is within +0.83 / +0.44 /
#: +0.28 / -0.16 % of the h = 0.83 ms run (the static sag identical to 1e-4 mm): the coarsest
#: step within 1 % keeps the study fast (7 s for the lift)
NONLINEAR_SUBSTEPS = 1


def nonlinear_lift(mechanism: Mechanism, case: LoadCase, *, substeps: int = NONLINEAR_SUBSTEPS,
                   output_step: float = OUTPUT_STEP_S, progress: bool = False) -> SimulationResult:
    """The lift ``case`` on the nonlinear engine, all parts flexible, static start, undamped."""
    from flexdyn.nonlinear import method
    from flexdyn.nonlinear.options import NonlinearOptions

    fine = dataclasses.replace(case, dt=output_step)
    mech = dataclasses.replace(mechanism, cases={**mechanism.cases, fine.name: fine})
    options = NonlinearOptions(substeps=substeps, rho_inf=0.9, flexible="all", initial_state="static", damping_ratio=0.0)
    return method.run(mech, fine, options, progress=progress)


def _metrics(result: SimulationResult, point: str) -> dict[str, float]:
    from flexdyn.studies.forging import deviation_metrics

    m = deviation_metrics(result, point)
    return {key: m[key] for key in ("static_sag_mm", "static_sag_max_mm", "max_dev_mm", "max_dynamic_dev_mm",
                                    "max_dynamic_dev_horizontal_mm", "max_dynamic_dev_vertical_mm",
                                    "time_of_max_dynamic_dev_s")}


def explained_difference(f_ked: float, f_nonlinear: float, dt_out: float, h: float, ked_estimate: float
                         ) -> dict[str, float]:
    """How far (%) the two methods' maximum dynamic deviations may differ, and why: first
    frequencies ``f_ked``, ``f_nonlinear`` (Hz), output step ``dt_out`` and nonlinear step ``h`` (s),
    and the KED run's self-check estimate of its dynamic deviation's error ``ked_estimate``
    (relative to its peak; `flexdyn.ked.selfcheck.estimate_run_error`).

    The dynamic deviation is the response to the motion's acceleration steps, ~ m a / k ~
    1/omega^2, so the frequency shift the nonlinear method's geometric stiffness causes changes it
    by twice that shift; the maximum of a ringing sampled every ``dt_out`` is missed by up to
    ``1 - cos(pi f dt_out)`` (both runs are sampled, at different phases); the nonlinear step errs
    in the period by ``(omega h)^2 / 12`` (second-order scheme), twice that on the amplitude
    (forging benchmark: 0.83 % at h = 16.7 ms, estimated 1.6 %); KED's segments by what its own
    self-check estimates (NaN if the run had no self-check: nothing is then explained).
    """
    f1 = f_ked
    return {
        "geometric_stiffness_percent": 200.0 * abs(f_nonlinear - f_ked) / f_ked,
        "sampling_percent": 100.0 * (1.0 - math.cos(math.pi * f1 * dt_out)),
        "nonlinear_step_percent": 200.0 * (2 * math.pi * f1 * h) ** 2 / 12.0,
        "ked_segments_percent": 100.0 * ked_estimate,
    }


def nonlinear_opinion(mechanism: Mechanism, case: LoadCase, *, quick: bool = False,
                      progress: bool = False) -> tuple[SimulationResult, float]:
    """The second opinion's simulation: the lift ``case`` on the nonlinear method at the study's
    resolution (``quick``: the reduced one), with its wall time in s. Needs no KED result, so a
    study may run it beside its KED runs (`compare_with_ked` then puts the two side by side)."""
    start = time.perf_counter()
    nl = nonlinear_lift(mechanism, case, substeps=_substeps(quick), output_step=1 / 15 if quick else OUTPUT_STEP_S,
                        progress=progress)
    return nl, time.perf_counter() - start


def _substeps(quick: bool) -> int:
    return 2 if quick else NONLINEAR_SUBSTEPS


def compare_with_ked(case: LoadCase, ked_all: SimulationResult, nl: SimulationResult, runtime_s: float, *,
                     point: str = "A", quick: bool = False) -> dict[str, Any]:
    """``{"tau_s", "ked": {...}, "nonlinear": {...}, "difference_percent": {...}, ...}`` for the
    lift ``case``: KED's run with every part flexible ``ked_all`` beside the nonlinear run ``nl``
    of `nonlinear_opinion` (which took ``runtime_s``)."""
    substeps = _substeps(quick)
    ked_m, nl_m = _metrics(ked_all, point), _metrics(nl, point)
    ked_m["frequency_1_hz"] = float(ked_all["frequency:1"][0])
    nl_m["frequency_1_hz"] = float(nl.meta["frequency_1_hz_start"])
    diff = {k: 100.0 * (nl_m[k] - ked_m[k]) / ked_m[k] for k in ("static_sag_mm", "static_sag_max_mm",
                                                                   "max_dev_mm", "max_dynamic_dev_mm",
                                                                   "frequency_1_hz")}
    # what the nonlinear method's extra physics and the discretisations explain
    dt_out = float(nl.time[1] - nl.time[0])
    h = dt_out / substeps
    by = explained_difference(ked_m["frequency_1_hz"], nl_m["frequency_1_hz"], dt_out, h,
                              float(ked_all.meta.get("error_estimate_dynamic_value", float("nan"))))
    explained = sum(by.values())
    return {
        "tau_s": float(case.drivers["c1"].duration) if hasattr(case.drivers["c1"], "duration") else TAU_S,
        "ked": ked_m,
        "nonlinear": {**nl_m, "step_s": h, "output_step_s": dt_out, "runtime_s": runtime_s},
        "difference_percent": diff,
        "explained_dynamic_difference_percent": explained,
        "explained_by": by,
        "agree": bool(abs(diff["static_sag_mm"]) <= 2.0 and abs(diff["max_dynamic_dev_mm"]) <= explained),
    }


def cross_check(mechanism: Mechanism, case: LoadCase, ked_all: SimulationResult, *, point: str = "A",
                quick: bool = False, progress: bool = False) -> dict[str, Any]:
    """`nonlinear_opinion` of the lift ``case`` (tau = 20 s), then `compare_with_ked` with
    ``ked_all``, the study's KED run with every part flexible."""
    nl, runtime = nonlinear_opinion(mechanism, case, quick=quick, progress=progress)
    return compare_with_ked(case, ked_all, nl, runtime, point=point, quick=quick)


def render_cross_check(cc: dict[str, Any]) -> str:
    """The report's section on the second opinion."""
    k, n, d = cc["ked"], cc["nonlinear"], cc["difference_percent"]
    rows = [
        ("static sag at the start", "static_sag_mm"),
        ("largest static sag along the lift", "static_sag_max_mm"),
        ("maximum deviation", "max_dev_mm"),
        ("maximum dynamic deviation", "max_dynamic_dev_mm"),
    ]
    table = "\n".join(f"| {label} | {k[key]:.3f} | {n[key]:.3f} | {d[key]:+.2f} % |" for label, key in rows)
    table += (f"\n| first natural frequency at the start (Hz) | {k['frequency_1_hz']:.4f} | {n['frequency_1_hz']:.4f} "
              f"| {d['frequency_1_hz']:+.2f} % |")
    explained = cc["explained_dynamic_difference_percent"]
    by = cc["explained_by"]
    reason = (
        "What the nonlinear method's extra physics explains: geometric stiffness (the preloaded hangers and "
        f"cylinders turn with their loads) shifts the first frequency by {d['frequency_1_hz']:+.2f} %, and the "
        "dynamic deviation, the response to the ramp's acceleration step, scales as 1/omega^2 "
        f"({by['geometric_stiffness_percent']:.2f} %); the discretisations add {by['sampling_percent']:.1f} % "
        f"(peak of a {k['frequency_1_hz']:.2f} Hz ringing sampled every {1e3 * n['output_step_s']:.1f} ms), "
        f"{by['nonlinear_step_percent']:.1f} % (nonlinear step) and {by['ked_segments_percent']:.1f} % (KED "
        f"segments): {explained:.1f} % in all."
    )
    verdict = (
        f"The two methods agree: static sags within {abs(d['static_sag_mm']):.2f} % (2 % allowed), dynamic "
        f"deviations within {abs(d['max_dynamic_dev_mm']):.2f} % ({explained:.1f} % explained). {reason} "
        "So none of the seed study's conclusions changes: the cylinders' oil columns dominate the deviation, "
        "the dynamic part is small beside the static sag, and it rings from the acceleration step at the start."
        if cc["agree"] else
        f"The two methods disagree beyond what is explained (static 2 %, dynamic {explained:.1f} %). {reason} "
        "The nonlinear effects KED leaves out matter here; read the seed study's conclusions with that in mind."
    )
    return (
        f"## Second opinion: the tau = {cc['tau_s']:g} s lift with the nonlinear method\n\n"
        "Every part flexible (links as Reissner beams, cylinders as oil springs in series with the piston "
        "motion), static start at rest, undamped, nonlinear step "
        f"{1e3 * n['step_s']:.2f} ms, output every {1e3 * n['output_step_s']:.1f} ms ({n['runtime_s']:.1f} s).\n\n"
        "| tong A | KED (mm) | nonlinear (mm) | difference |\n|---|---|---|---|\n"
        f"{table}\n\n{verdict}\n"
    )


__all__ = ["compare_with_ked", "cross_check", "explained_difference", "render_cross_check", "nonlinear_lift",
           "nonlinear_opinion", "TAU_S", "NONLINEAR_SUBSTEPS"]

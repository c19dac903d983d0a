"""Convergence of the nonlinear tau = 20 s forging lift (the forging study's second opinion).

Runs the lift with every part flexible at several nonlinear steps and prints the tong's static
sag, maximum dynamic deviation, wall time and the error against the finest run; KED beside it.
Usage: PYTHONPATH=src python benchmarks/forging_cross_check.py
"""

from __future__ import annotations

import time

import dataclasses

import numpy as np

from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.studies import forging
from flexdyn.studies.forging import deviation_metrics, lifting_case
from flexdyn.studies.forging_cross_check import OUTPUT_STEP_S, nonlinear_lift


def main() -> None:
    mech = forging.default_model()
    case = lifting_case(mech, 20.0, forging.RIGID_INTERVALS)
    mech = dataclasses.replace(mech, cases={**mech.cases, case.name: case})
    t0 = time.perf_counter()
    # KED as the study runs it: the rigid motion's dense output sampled 60 times a second
    motion = resample_motion(solve_rigid_motion(mech, case.name), np.linspace(0.0, 20.0, 1201))
    ked = deviation_metrics(simulate_ked(mech, case.name, KedOptions(flexible="all"), rigid=motion))
    print(f"KED all: static sag {ked['static_sag_mm']:.4f} mm, max dynamic {ked['max_dynamic_dev_mm']:.4f} mm "
          f"({time.perf_counter() - t0:.2f} s)")
    rows = []
    for substeps in (1, 2, 5, 10, 20):
        t0 = time.perf_counter()
        m = deviation_metrics(nonlinear_lift(mech, case, substeps=substeps))
        rows.append((substeps, m, time.perf_counter() - t0))
    ref = rows[-1][1]["max_dynamic_dev_mm"]
    for substeps, m, wall in rows:
        h = OUTPUT_STEP_S / substeps
        print(f"h = {1e3 * h:.3f} ms: static sag {m['static_sag_mm']:.4f} mm, max dynamic {m['max_dynamic_dev_mm']:.4f} mm "
              f"(error vs finest {100 * (m['max_dynamic_dev_mm'] - ref) / ref:+.2f} %), {wall:.1f} s, "
              f"{20.0 / h / wall:.0f} steps/s")


if __name__ == "__main__":
    main()

"""Time of the forging study (seed 000), by part, median of repeats (issue 15).

The goal: the study's computing part (what ``summary.json`` reports as ``runtime_s``: the rigid
solves, the 36 KED runs with their self-checks, and the nonlinear second opinion) under 5 s on
this 2-core machine. Printed for each part: wall time and the process's CPU time (the machine
is shared, so the CPU time is the steadier figure), and the whole study with its figures, CSV
tables and report.

    .venv/bin/python benchmarks/forging_study.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flexdyn.studies import forging


def _timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def one_pass() -> dict[str, float]:
    mech = forging.default_model()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the study reports its self-check estimates
        cases, w_cases, c_cases = _timed(lambda: forging.run_cases(mech, progress=False))
        _, w_cross, c_cross = _timed(lambda: forging.second_opinion(mech, cases, quick=False))
        with tempfile.TemporaryDirectory() as tmp:
            summary, w_all, c_all = _timed(lambda: forging.run_study(Path(tmp) / "f", progress=False))
    return {
        "rigid_and_ked_wall": w_cases, "rigid_and_ked_cpu": c_cases,
        "nonlinear_cross_check_wall": w_cross, "nonlinear_cross_check_cpu": c_cross,
        "computing_part_wall": w_cases + w_cross, "computing_part_cpu": c_cases + c_cross,
        "study_runtime_s_in_summary": float(summary["runtime_s"]),
        "whole_study_incl_figures_wall": w_all, "whole_study_incl_figures_cpu": c_all,
        "ked_runs": float(sum(len(c.ked) for c in cases)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    runs = [one_pass() for _ in range(args.repeats)]
    print(f"forging study, median of {args.repeats} (2-core machine, shared):")
    for key in runs[0]:
        values = [r[key] for r in runs]
        unit = "" if key == "ked_runs" else " s"
        print(f"  {key:32s} {statistics.median(values):9.2f}{unit}   (min {min(values):.2f}, max {max(values):.2f})")
    med = statistics.median(r["computing_part_wall"] for r in runs)
    print(f"  goal measure (computing part, wall) {med:.2f} s against 5 s")


if __name__ == "__main__":
    main()

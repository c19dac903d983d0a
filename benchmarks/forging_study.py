"""Wall time of the forging study (seed 000), by part, median of repeats.

The issue's goal: the whole study, all seven cases (rigid and KED with the three flexibility
choices), in under 5 s on this 2-core machine. Printed: the rigid solves, the 21 KED runs the
goal counts, the study's 8 extra initial-state runs, and the figures and report.

    .venv/bin/python benchmarks/forging_study.py [--repeats N]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from flexdyn.ked.simulate import simulate_ked
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.studies import forging


def one_pass() -> dict[str, float]:
    mech = forging.default_model()
    specs = [forging.lifting_case(mech, tau, forging.RIGID_INTERVALS) for tau in forging.TAUS_S]
    specs += [forging.leaning_case(mech, p, forging.RIGID_INTERVALS) for p in forging.POSITIONS]
    mech = dataclasses.replace(mech, cases={**mech.cases, **{c.name: c for c in specs}})
    times = {"rigid": 0.0, "ked_21_runs": 0.0, "ked_extra_initial_states": 0.0}
    samples = 0
    for case in specs:
        t0 = time.perf_counter()
        coarse = solve_rigid_motion(mech, case.name)
        n_out = max(forging.RIGID_INTERVALS, int(np.ceil(forging.SAMPLES_PER_SECOND * (case.t_end - case.t_start))))
        motion = resample_motion(coarse, np.linspace(case.t_start, case.t_end, n_out + 1))
        t1 = time.perf_counter()
        for choice in forging.FLEXIBLE_CHOICES:
            simulate_ked(mech, case.name, flexible=choice, rigid=motion)
        t2 = time.perf_counter()
        if case.name.startswith("lifting"):
            simulate_ked(mech, case.name, flexible="all", rigid=motion, initial_state="undeformed")
            simulate_ked(mech, case.name, flexible="all", rigid=motion, initial_state="undeformed",
                         damping_ratio=forging.COMPARISON_DAMPING)
        t3 = time.perf_counter()
        times["rigid"] += t1 - t0
        times["ked_21_runs"] += t2 - t1
        times["ked_extra_initial_states"] += t3 - t2
        samples += len(motion.time)
    times["output_samples_per_run"] = samples / len(specs)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        forging.run_study(Path(tmp) / "f", progress=False)
        times["whole_study_incl_figures"] = time.perf_counter() - t0
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    runs = [one_pass() for _ in range(args.repeats)]
    print(f"forging study, median of {args.repeats} (2-core machine):")
    for key in runs[0]:
        values = [r[key] for r in runs]
        unit = "" if key == "output_samples_per_run" else " s"
        print(f"  {key:32s} {statistics.median(values):9.2f}{unit}   (min {min(values):.2f}, max {max(values):.2f})")
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    goal = med["rigid"] + med["ked_21_runs"]
    print(f"  goal measure (rigid + 21 KED runs) {goal:.2f} s against 5 s")


if __name__ == "__main__":
    main()

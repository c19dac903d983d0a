"""Growth of the nonlinear engine's cost per step with the element count on one member.

    .venv/bin/python benchmarks/nonlinear_scaling.py [--steps 500] [--repeats 3]

The Simeon slider-crank (`_mechanisms2d.SliderCrank`) with 16 to 256 elements on the rod,
h = 1e-5 s, the first ``--steps`` steps. Prints CPU and wall time per step (medians), Newton
iterations and factorisations per step, and the fitted exponent p of cost ~ n^p over the whole
range and over its upper half (goal p <= 1.1). CPU time is quoted besides wall time because the
machine is shared: CPU time is what the engine spends, wall time includes waiting for a core.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _mechanisms2d import SliderCrank, slider_crank_flexdyn, slider_crank_initial_velocity  # noqa: E402

from flexdyn.nonlinear.integrator import simulate_problem  # noqa: E402
from flexdyn.nonlinear.simulate import build_system  # noqa: E402

DT = 1e-5


def run(n_el: int, steps: int) -> tuple[float, float, float, float]:
    sc = SliderCrank()
    system = build_system(slider_crank_flexdyn(sc, n_el))
    system.initial_velocity = slider_crank_initial_velocity(sc, system)
    c0, w0 = time.process_time(), time.perf_counter()
    traj = simulate_problem(system, t_end=steps * DT, dt=DT)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    st = traj.stats
    return cpu / st.steps, wall / st.steps, st.newton_iterations / st.steps, st.factorizations / st.steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    counts = [16, 32, 64, 128, 256]
    run(4, 10)  # compile the kernels outside the timings
    print("| elements | unknowns | CPU ms/step | wall ms/step | Newton it/step | factorisations/step |")
    print("|---|---|---|---|---|---|")
    cpu_med = []
    for n in counts:
        rows = [run(n, args.steps) for _ in range(args.repeats)]
        cpu = statistics.median(r[0] for r in rows)
        wall = statistics.median(r[1] for r in rows)
        cpu_med.append(cpu)
        print(f"| {n} | {3 * (n + 3)} | {cpu * 1e3:.3f} | {wall * 1e3:.3f} | {rows[0][2]:.2f} | {rows[0][3]:.2f} |")
    print_growth_exponents(counts, cpu_med)


def print_growth_exponents(counts: list[int], cpu: list[float]) -> None:
    """The fitted exponent p of cost ~ n^p over all counts and over the upper three (also the 3D
    engine's `nonlinear3d_growth.py`)."""
    x, y = np.log(counts), np.log(cpu)
    p_all = float(np.polyfit(x, y, 1)[0])
    p_hi = float(np.polyfit(x[2:], y[2:], 1)[0])
    print(f"\nfitted exponent (CPU per step ~ n^p): p = {p_all:.2f} for {counts[0]}-{counts[-1]} elements, {p_hi:.2f} "
          f"for {counts[2]}-{counts[-1]} (goal <= 1.1)")


if __name__ == "__main__":
    main()

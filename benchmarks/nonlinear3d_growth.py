"""Growth of the 3D nonlinear engine's cost per step with the element count on one member.

    .venv/bin/python benchmarks/nonlinear3d_growth.py [--steps 800] [--dt 0.5] [--repeats 3]

The seed-001 percussion arm (`examples/percussion_arm.toml`) with 16 to 256 elements on its upper
arm (the 0.42 m shoulder link) and one element on each other link, the whole 0.4 s move at
h = ``--dt`` ms (default 0.5 ms, 800 steps). Times the integration alone (`integrate_system`:
residuals, tangents, factorisations, solves; the post-processing of `simulate` is not part of a
step). Prints CPU and wall time per step (medians of ``--repeats``), Newton iterations and
factorisations per step, the band's half width of the iteration matrix, and the fitted exponent
p of CPU per step ~ n^p over 16-256 and over 64-256 elements (goal p <= 1.1; the planar engine's
`benchmarks/nonlinear_scaling.py` measures the same for 2D).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from nonlinear_scaling import print_growth_exponents  # noqa: E402
from percussion_vs_exudyn import T_END, arm_model  # noqa: E402

from flexdyn.nonlinear.spatial.integrator3d import integrate_system  # noqa: E402
from flexdyn.nonlinear.spatial.system3d import System3D  # noqa: E402


def run(n_el: int, dt: float, steps: int) -> tuple[float, float, float, float, int, int]:
    system = System3D(arm_model((n_el, 1, 1, 1)))
    c0, w0 = time.process_time(), time.perf_counter()
    traj = integrate_system(system, t_end=min(T_END, steps * dt), dt=dt)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    st = traj.stats
    pattern = getattr(system, "pattern", None)  # (absent before the band path: the old code for comparisons)
    bw = pattern.bw if pattern is not None else -1
    return (cpu / st.steps, wall / st.steps, st.newton_iterations / st.steps, st.factorizations / st.steps,
            system.n_tan + system.n_con, bw)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--dt", type=float, default=0.5, help="time step, ms")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    dt = args.dt * 1e-3
    counts = [16, 32, 64, 128, 256]
    run(4, 4e-3, 10)  # load the compiled kernels outside the timings
    print("| elements on the upper arm | unknowns | band half width | CPU ms/step | wall ms/step | "
          "Newton it/step | factorisations/step |")
    print("|---|---|---|---|---|---|---|")
    cpu_med = []
    for n in counts:
        rows = [run(n, dt, args.steps) for _ in range(args.repeats)]
        cpu = statistics.median(r[0] for r in rows)
        wall = statistics.median(r[1] for r in rows)
        cpu_med.append(cpu)
        bw = "dense" if rows[0][5] < 0 else str(rows[0][5])
        print(f"| {n} | {rows[0][4]} | {bw} | {cpu * 1e3:.3f} | {wall * 1e3:.3f} | {rows[0][2]:.2f} | {rows[0][3]:.2f} |")
    print_growth_exponents(counts, cpu_med)

if __name__ == "__main__":
    main()

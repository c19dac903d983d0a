"""Benchmark and convergence study of the nonlinear engine on its two studies.

    .venv/bin/python benchmarks/nonlinear.py [--quick]

Prints markdown tables:
1. pre-analysis (seed 001 single link, 0.4 s): convergence in elements and step against a fine
   reference (32 elements, dt = 25 us), and the wall time (median of 3) of the fastest setting
   meeting the target (hub-angle error < 0.5 %) - target < 1 s;
2. spin-up (Simo & Vu-Quoc, 20 s): the same, reference 40 elements, dt = 2.5 ms; target < 2 s at
   tip-deflection error < 0.5 %.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from flexdyn.studies import pre_analysis, spin_up


def _median_time(fn, repeats: int = 3) -> tuple[float, object]:
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def pre_analysis_study(quick: bool) -> None:
    R = pre_analysis.Resolution
    ref_res = R(n_elements=16 if quick else 32, dt=1e-4 if quick else 2.5e-5)
    ref, _ = pre_analysis.run_fe(ref_res)
    t_ref = ref["time"]
    th_ref = ref["theta"][-1]
    vm_peak = ref["von_mises"].max()

    def errors(fe: dict) -> tuple[float, float, float, float]:
        e_th = abs(fe["theta"][-1] - th_ref) / abs(th_ref)
        e_om = np.abs(np.interp(t_ref, fe["time"], fe["omega"]) - ref["omega"]).max() / np.abs(ref["omega"]).max()
        e_pk = abs(fe["von_mises"].max() - vm_peak) / vm_peak
        e_vm = np.abs(np.interp(t_ref, fe["time"], fe["von_mises"]) - ref["von_mises"]).max() / vm_peak
        return e_th, e_om, e_pk, e_vm

    print(f"\n### pre-analysis: reference {ref_res.n_elements} elements, dt = {ref_res.dt:g} s;"
          f" theta(0.4 s) = {th_ref:.6f} rad, peak von Mises at 0.33 m = {vm_peak / 1e6:.4f} MPa\n")
    print("| elements | dt [s] | wall [s] | steps/s | theta(0.4) err | max omega err / peak | peak vM err | max vM err / peak |")
    print("|---|---|---|---|---|---|---|---|")
    grid = [(4, 1e-4), (8, 1e-4), (16, 1e-4)] + ([] if quick else [(32, 1e-4)])
    grid += [(16, 1e-3), (16, 5e-4), (16, 2.5e-4)] + ([] if quick else [(16, 5e-5)])
    grid += [(8, 1e-3), (4, 1e-3), (8, 2e-3)]
    for n, dt in grid:
        fe, wall = pre_analysis.run_fe(R(n_elements=n, dt=dt))
        e = errors(fe)
        print(f"| {n} | {dt:g} | {wall:.2f} | {0.4 / dt / wall:.0f} | {e[0]:.2e} | {e[1]:.2e} | {e[2]:.2e} | {e[3]:.2e} |")
    for n, dt in ((8, 1e-3), (4, 2e-3)):
        wall, out = _median_time(lambda: pre_analysis.run_fe(R(n_elements=n, dt=dt))[0])
        e = errors(out)  # type: ignore[arg-type]
        print(f"\nTimed (median of 3): {n} elements, dt = {dt:g} s: {wall:.3f} s wall for 0.4 s simulated, "
              f"hub-angle error {e[0]:.2e} (target < 1 s at < 0.5 %), peak-stress error {e[2]:.2e}")
    an_res = pre_analysis.Resolution(n_modes=3, rtol=1e-8)
    t0 = time.perf_counter()
    an, _ = pre_analysis.run_analytical(an_res, t_ref)
    print(f"\nAssumed modes (3 modes, rtol 1e-8): {time.perf_counter() - t0:.2f} s; vs FE reference: "
          f"theta(0.4) diff {abs(an['theta'][-1] - th_ref) / th_ref:.2e} rel, peak vM diff "
          f"{abs(an['von_mises'].max() - vm_peak) / 1e6:.3f} MPa, max |vM_FE - vM_AM| = "
          f"{np.abs(an['von_mises'] - ref['von_mises']).max() / 1e6:.3f} MPa")


def spin_up_study(quick: bool) -> None:
    n_ref, dt_ref = (20, 0.005) if quick else (40, 0.0025)
    t_ref, w_ref, _ = spin_up.run_fe(n_ref, dt_ref)
    wmin = w_ref.min()
    print(f"\n### spin-up: reference {n_ref} elements, dt = {dt_ref:g} s; min tip transverse = {wmin:.5f} m at "
          f"t = {t_ref[np.argmin(w_ref)]:.3f} s, max |w| after 15 s = {np.abs(w_ref[t_ref >= 15]).max():.5f} m\n")
    print("| elements | dt [s] | wall [s] | steps/s | min w err | max |w - w_ref| / |min w_ref| |")
    print("|---|---|---|---|---|---|")
    grid = [(4, 0.005), (6, 0.005), (10, 0.005), (20, 0.005), (10, 0.02), (10, 0.01), (6, 0.02), (4, 0.02)]
    for n, dt in grid:
        t, w, wall = spin_up.run_fe(n, dt)
        e_min = abs(w.min() - wmin) / abs(wmin)
        e_hist = np.abs(np.interp(t_ref, t, w) - w_ref).max() / abs(wmin)
        print(f"| {n} | {dt:g} | {wall:.2f} | {20 / dt / wall:.0f} | {e_min:.2e} | {e_hist:.2e} |")
    wall, out = _median_time(lambda: spin_up.run_fe(6, 0.02))
    t, w, _ = out  # type: ignore[misc]
    print(f"\nTimed (median of 3): 6 elements, dt = 0.02 s: {wall:.3f} s wall for 20 s simulated, min-deflection "
          f"error {abs(w.min() - wmin) / abs(wmin):.2e}, history error {np.abs(np.interp(t_ref, t, w) - w_ref).max() / abs(wmin):.2e}"
          f" (target < 2 s at < 0.5 %)")
    w_am = spin_up.run_assumed_modes(t_ref, n_modes=5, stiffening=True)
    print(f"\nAssumed modes (5 modes) vs FE reference: min {w_am.min():.5f} m, max difference "
          f"{np.abs(w_am - w_ref).max():.2e} m")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="coarser references (for a fast look)")
    args = parser.parse_args()
    import os

    print(f"# nonlinear engine benchmark ({os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f})")
    pre_analysis_study(args.quick)
    spin_up_study(args.quick)


if __name__ == "__main__":
    main()

"""Benchmark of the spatial nonlinear engine on a representative 4-link flexible arm, 0.4 s.

The arm is the percussion robot of ``examples/percussion_arm.toml`` (seed 001: links 0.42, 0.06,
0.37, 0.19 m, hollow rectangular aluminium, cubic joint laws over 0.238 s then held, gravity -z,
no damping), built with the 3D chain builder. For every resolution (elements per link, step) it
prints the wall time (median of repeats), steps/s, Newton iterations per step, and the error
against a converged reference run: the tip position (mm, and relative to the tip's elastic
deviation from the stiff-link run), the peak drive torques and the peak von Mises stresses.

    .venv/bin/python benchmarks/nonlinear3d.py            # resolutions + reference
    .venv/bin/python benchmarks/nonlinear3d.py --quick    # two resolutions, coarse reference
    .venv/bin/python benchmarks/nonlinear3d.py --convergence   # element and step sweeps
    .venv/bin/python benchmarks/nonlinear3d.py --rotating      # spinning-beam frequency vs Ritz
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np

from flexdyn.nonlinear.spatial.simulate3d import simulate


def arm_model(elements: tuple[int, ...], stiffness_scale: float = 1.0) -> Any:
    from flexdyn.model.serial_loader import load_serial_arm
    from flexdyn.studies.percussion import FlexibleSettings, build_flexible_model

    arm = load_serial_arm("examples/percussion_arm.toml", extra_tables=("pan", "flexible"))
    return build_flexible_model(arm, FlexibleSettings(elements_per_link=elements), stiffness_scale=stiffness_scale)


def run(elements: tuple[int, ...], dt: float, repeats: int = 1, stiffness_scale: float = 1.0) -> tuple[Any, float, float]:
    """``(result, median wall time s, median CPU time s)`` of the 0.4 s run."""
    model = arm_model(elements, stiffness_scale)
    walls, cpus = [], []
    res = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate(model, t_end=0.4, dt=dt)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    assert res is not None
    return res, statistics.median(walls), statistics.median(cpus)


def on_grid(res: Any, t: np.ndarray, key: str) -> np.ndarray:
    """A signal interpolated to the times ``t`` (component-wise)."""
    y = res[key]
    if y.ndim == 1:
        return np.interp(t, res.time, y)
    return np.column_stack([np.interp(t, res.time, y[:, k]) for k in range(y.shape[1])])


def compare(res: Any, ref: Any, stiff: Any) -> dict[str, float]:
    t = ref.time
    tip, tip_ref, tip_stiff = on_grid(res, t, "point:tip"), ref["point:tip"], on_grid(stiff, t, "point:tip")
    deviation = float(np.linalg.norm(tip_ref - tip_stiff, axis=1).max())
    tip_err = float(np.linalg.norm(tip - tip_ref, axis=1).max())
    joints = ref.names("joint_torque")
    tq = max(abs(float(np.abs(res[f"joint_torque:{j}"]).max() - np.abs(ref[f"joint_torque:{j}"]).max()))
             / float(np.abs(ref[f"joint_torque:{j}"]).max()) for j in joints)
    beams = ref.names("stress_vm_max")
    vm = max(abs(float(res[f"stress_vm_max:{b}"].max() - ref[f"stress_vm_max:{b}"].max())) / float(ref[f"stress_vm_max:{b}"].max())
             for b in beams)
    return {"tip_err_mm": tip_err * 1e3, "tip_err_rel_deviation": tip_err / deviation, "deviation_mm": deviation * 1e3,
            "peak_torque_rel_err": tq, "peak_vm_rel_err": vm}


def rotating_convergence() -> None:
    """Flapwise frequency of the cantilever spun at Omega_bar = 3 against the Ritz reference:
    error vs elements (fine step) and vs step (10 elements); O(h^2) slopes fitted."""
    import math

    from flexdyn.validation.cases_nonlinear3d import ritz_flapwise_frequency, rotating_cantilever_frequency

    w_ref = ritz_flapwise_frequency(3.0) * math.sqrt(50.0)
    print(f"Ritz reference w = {w_ref:.6f} rad/s (Omega_bar = 3)")
    ns, errs = (5, 10, 20, 40), []
    for n in ns:
        t0 = time.perf_counter()
        w, w0 = rotating_cantilever_frequency(3.0, n_elements=n, dt=5e-4)
        errs.append(w / w_ref - 1)
        print(f"  n = {n:3d}, dt = 0.5 ms: w = {w:.6f}, rel err {errs[-1]:+.3e}; at rest {w0:.6f} "
              f"(EB {1.875104068711961**2 * math.sqrt(50):.6f}); wall {time.perf_counter() - t0:.1f} s")
    slope = np.polyfit(np.log(ns[:3]), np.log(np.abs(errs[:3])), 1)[0]
    print(f"  slope of |error| vs n (5..20): {slope:.2f}")
    for dt in (4e-3, 2e-3, 1e-3):
        w, _ = rotating_cantilever_frequency(3.0, n_elements=40, dt=dt)
        print(f"  n = 40, dt = {dt * 1e3:g} ms: rel err {w / w_ref - 1:+.3e} (omega h = {w_ref * dt:.3f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--convergence", action="store_true")
    ap.add_argument("--rotating", action="store_true")
    args = ap.parse_args()
    if args.rotating:
        rotating_convergence()
        return
    ref_res = ((8, 2, 8, 4), 2.5e-4) if args.quick else ((12, 2, 12, 6), 1.25e-4)
    print(f"reference: elements {ref_res[0]}, dt {ref_res[1] * 1e3:g} ms ...", flush=True)
    ref, ref_wall, _ = run(*ref_res)
    stiff, _, _ = run((2, 1, 2, 1), 5e-4, stiffness_scale=1e4)
    print(f"  wall {ref_wall:.1f} s, {ref.stats.steps} steps")
    cases = [((3, 1, 3, 1), 1e-3), ((6, 1, 6, 3), 5e-4)] if args.quick else \
        [((3, 1, 3, 1), 1e-3), ((4, 1, 4, 2), 1e-3), ((6, 1, 6, 3), 1e-3), ((6, 1, 6, 3), 5e-4), ((8, 2, 8, 4), 5e-4)]
    if args.convergence:
        cases = [((n, max(1, n // 4), n, max(1, n // 2)), 2.5e-4) for n in (2, 4, 8)] + \
                [((8, 2, 8, 4), dt) for dt in (2e-3, 1e-3, 5e-4)]
    print("(wall time on a shared machine; CPU time = this process only)")
    print(f"{'elements':>14} {'dt ms':>6} {'wall s':>7} {'CPU s':>6} {'steps/s':>8} {'it/step':>7} {'tip err mm':>10} "
          f"{'/deviation':>10} {'torque err':>10} {'vM err':>8}")
    for elements, dt in cases:
        res, wall, cpu = run(elements, dt, repeats=1 if args.convergence else 3)
        c = compare(res, ref, stiff)
        it = res.stats.newton_iterations / res.stats.steps
        print(f"{str(elements):>14} {dt * 1e3:6.3g} {wall:7.2f} {cpu:6.2f} {res.stats.steps / wall:8.0f} {it:7.2f} "
              f"{c['tip_err_mm']:10.4f} {c['tip_err_rel_deviation']:10.2e} {c['peak_torque_rel_err']:10.2e} "
              f"{c['peak_vm_rel_err']:8.2e}", flush=True)
    print(f"tip elastic deviation (reference vs stiff links): max {c['deviation_mm']:.3f} mm")


if __name__ == "__main__":
    main()

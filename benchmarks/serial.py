"""Timing of the serial-arm kernels: forward kinematics, Jacobian, RNEA (and the Lagrangian check).

Prints, for one configuration per call and for a vectorised time history of N samples, the
median wall time of repeated runs, the time per sample (step) and samples per second, and the
accuracy of RNEA against the Lagrangian computation.

With ``--flexible`` it also times the percussion arm's flexible run (nonlinear 3D engine) at
three resolutions and reports how the positioning error after the move converges.

Run: .venv/bin/python benchmarks/serial.py [N] [--flexible]
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flexdyn.kinematics.serial import forward_kinematics, geometric_jacobian
from flexdyn.model.serial_loader import load_serial_arm
from flexdyn.rigid.serial_dynamics import inverse_dynamics_lagrange, inverse_dynamics_rnea, mass_matrix

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "percussion_arm.toml"


def median_time(func: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(n_samples: int = 4001) -> None:
    arm = load_serial_arm(EXAMPLE, extra_tables=("pan", "flexible"))
    t = np.linspace(0.0, arm.end_time, n_samples)
    q, qd, qdd = arm.joint_motion(t)
    q1, qd1, qdd1 = q[n_samples // 4], qd[n_samples // 4], qdd[n_samples // 4]
    kernels: dict[str, tuple[Callable[[], object], Callable[[], object]]] = {
        "forward kinematics (all frames)": (lambda: forward_kinematics(arm.dh, q1), lambda: forward_kinematics(arm.dh, q)),
        "geometric Jacobian (tool)": (lambda: geometric_jacobian(arm.dh, q1, arm.tool), lambda: geometric_jacobian(arm.dh, q, arm.tool)),
        "RNEA torques": (lambda: inverse_dynamics_rnea(arm, q1, qd1, qdd1), lambda: inverse_dynamics_rnea(arm, q, qd, qdd)),
        "mass matrix": (lambda: mass_matrix(arm, q1), lambda: mass_matrix(arm, q)),
        "Lagrange torques (FD Christoffel)": (
            lambda: inverse_dynamics_lagrange(arm, q1, qd1, qdd1),
            lambda: inverse_dynamics_lagrange(arm, q, qd, qdd),
        ),
    }
    print(f"serial-arm kernels, arm '{arm.name}' ({arm.n_joints} joints), vectorised batch of {n_samples} samples")
    print(f"{'kernel':36s} {'single call':>12s} {'batch total':>12s} {'per sample':>12s} {'samples/s':>12s}")
    for name, (single, batch) in kernels.items():
        t1 = median_time(single, 200)
        tb = median_time(batch, 7)
        print(f"{name:36s} {t1 * 1e6:10.1f} us {tb * 1e3:10.2f} ms {tb / n_samples * 1e6:10.2f} us {n_samples / tb:12.0f}")
    tau_r = inverse_dynamics_rnea(arm, q, qd, qdd)
    tau_l = inverse_dynamics_lagrange(arm, q, qd, qdd)
    print(f"accuracy: max |tau_RNEA - tau_Lagrange| = {np.abs(tau_r - tau_l).max():.3e} N m "
          f"(max |tau| = {np.abs(tau_r).max():.3f} N m)")


def flexible_convergence() -> None:
    from flexdyn.studies.percussion import FlexibleSettings, flexible_analysis, load_percussion_model, rigid_analysis

    arm, _, settings = load_percussion_model(EXAMPLE)
    base = settings.elements_per_link
    levels = [
        (tuple(max(1, n // 2) for n in base), settings.time_step * 2),
        (base, settings.time_step),
        (tuple(2 * n for n in base), settings.time_step / 2),
    ]
    print("\nflexible percussion run (0.4 s), positioning error after the move")
    print(f"{'elements per link':20s} {'dt [ms]':>8s} {'wall [s]':>9s} {'steps/s':>8s} {'max|E| [mm]':>12s} {'|E|(0.4 s) [mm]':>16s}")
    results = []
    for elements, dt in levels:
        start = time.perf_counter()
        res = flexible_analysis(arm, FlexibleSettings(elements_per_link=elements, time_step=dt, rho_inf=settings.rho_inf))
        wall = time.perf_counter() - start
        rigid = rigid_analysis(arm, res.time)
        tip = np.asarray(res["point:tip"])
        E = rigid.delta - (tip - tip[0])
        after = res.time >= arm.move_time - 1e-12
        results.append((res.time, E))
        print(f"{str(list(elements)):20s} {dt * 1e3:8.3g} {wall:9.2f} {res.stats.steps / wall:8.0f} "
              f"{np.linalg.norm(E[after], axis=1).max() * 1e3:12.4f} {np.linalg.norm(E[-1]) * 1e3:16.4f}")
    t_fine, E_fine = results[-1]
    for (t, E), (elements, dt) in zip(results[:-1], levels[:-1]):
        E_ref = np.column_stack([np.interp(t, t_fine, E_fine[:, k]) for k in range(3)])
        print(f"max |E - E_finest| over the run, {list(elements)} / {dt * 1e3:g} ms: {np.abs(E - E_ref).max() * 1e3:.4f} mm")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(int(args[0]) if args else 4001)
    if "--flexible" in sys.argv:
        flexible_convergence()

"""Timing of the serial-arm kernels: forward kinematics, Jacobian, RNEA (and the Lagrangian check).

Prints, for one configuration per call and for a vectorised time history of N samples, the
median wall time of repeated runs, the time per sample (step) and samples per second, and the
accuracy of RNEA against the Lagrangian computation.

Run: .venv/bin/python benchmarks/serial.py [N]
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
    arm = load_serial_arm(EXAMPLE, extra_tables=("pan",))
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


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4001)

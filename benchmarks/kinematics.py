"""Benchmark: planar kinematics and rigid inverse dynamics, time per step.

Models: the examples (four-bar, slider-crank, hydraulic boom, forging manipulator) and a
generated chain of 24 four-bar loops with 50 bodies (``chain_mechanism``). For each: wall time
per step of the kinematics alone and of kinematics + inverse dynamics (median of repeats),
steps/s, Newton iterations per step, and an accuracy figure (four-bar: error against
Freudenstein; all: loop-closure residual, and the power balance d/dt(T + V) vs driver power by
central differences). It also times one dense LU (LAPACK getrf + gecon, what the solver uses)
against scipy's sparse LU of the same Jacobian.

Usage: .venv/bin/python benchmarks/kinematics.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from flexdyn.kinematics.planar import KinematicsOptions, ScaledLU, SparseScaledLU, compile_system, solve_kinematics
from flexdyn.model.expression import Expression
from flexdyn.model.mechanism import Mechanism
from flexdyn.model.mechanism_loader import load_mechanism, mechanism_from_dict
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.validation.cases_mechanism import FB_CRANK, fourbar_dict, freudenstein

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def chain_mechanism(n_loops: int = 24, steps: int = 200) -> dict[str, Any]:
    """A chain of ``n_loops`` four-bar loops: rockers pivoted on the ground 2 m apart, each
    joined to the next by a coupler; rocker 0 is swung by a cylinder; a tool on the last rocker
    is held by a locked cylinder. Bodies: (n_loops + 1) rockers + n_loops couplers + 1 tool."""
    points: dict[str, list[float]] = {}
    bodies: dict[str, Any] = {}
    joints: dict[str, Any] = {}
    for k in range(n_loops + 1):
        length = 1.0 + 0.1 * (k % 2)
        angle = math.radians(80 + 6 * math.sin(0.7 * k))
        points[f"P{k}"] = [2.0 * k, 0.0]
        points[f"R{k}"] = [2.0 * k + length * math.cos(angle), length * math.sin(angle)]
        bodies[f"rocker{k}"] = {"points": [f"P{k}", f"R{k}"], "mass": 10.0, "inertia": 1.0}
        joints[f"P{k}"] = {"point": f"P{k}", "bodies": [f"rocker{k}"]}
    for k in range(n_loops):
        bodies[f"coupler{k}"] = {"points": [f"R{k}", f"R{k + 1}"], "mass": 5.0, "inertia": 2.0}
        joints[f"A{k}"] = {"point": f"R{k}", "bodies": [f"coupler{k}", f"rocker{k}"]}
        joints[f"B{k}"] = {"point": f"R{k + 1}", "bodies": [f"coupler{k}", f"rocker{k + 1}"]}
    last = n_loops
    tip = points[f"R{last}"]
    points["T"] = [tip[0] + 1.0, tip[1]]
    points["S"] = [tip[0] + 1.0, tip[1] - 1.0]
    points["M"] = [1.0, 0.3]
    points["Q"] = [0.5 * points["R0"][0], 0.5 * points["R0"][1]]
    bodies["rocker0"]["points"].append("Q")
    bodies["tool"] = {"points": [f"R{last}", "T"], "mass": 20.0, "inertia": 3.0}
    joints["tool"] = {"point": f"R{last}", "bodies": ["tool", f"rocker{last}"]}
    l0 = math.dist(points["M"], points["Q"])
    cyl = {"bore": 0.1, "rod": 0.05, "min_length": 0.3, "stroke": 1.0, "dead_volume_cap": 1e-4, "dead_volume_rod": 1e-4}
    return {
        "mechanism": {"name": f"chain-{2 * n_loops + 2}-bodies"},
        "points": points,
        "bodies": bodies,
        "joints": joints,
        "cylinders": {"drive": {"from": "M", "to": "Q", **cyl}, "hold": {"from": "S", "to": "T", **cyl}},
        "cases": {"swing": {"t_end": 2.0, "dt": 2.0 / steps, "end_effector": "T", "locked": ["hold"],
                            "drive": {"drive": {"kind": "sine_ramp", "start": l0, "delta": 0.15, "duration": 2.0}}}},
    }


def _median_time(func: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _accuracy(mech: Mechanism, case: str | None) -> dict[str, float]:
    motion = solve_rigid_motion(mech, case)
    system = motion.system
    values, _, _ = system.driver_values(motion.time)
    closure = max(float(np.max(np.abs(system.scaled_residual(system.residual(q, values[:, k]))))) for k, q in enumerate(motion.q))
    E = motion.kinetic + motion.potential
    P = motion.driver_power + motion.external_power
    h = motion.time[1] - motion.time[0]
    balance = float(np.max(np.abs((E[2:] - E[:-2]) / (2 * h) - P[1:-1]))) / max(float(np.max(np.abs(P))), 1e-300)
    return {"closure_m": closure, "power_rel": balance}


def _lu_comparison(mech: Mechanism, case: str | None, repeats: int) -> tuple[float, float]:
    c = mech.case(case)
    system = compile_system(mech, c)
    q = solve_kinematics(mech, case, times=c.times()[:1]).q[0]
    J = system.jacobian(q)
    dense = _median_time(lambda: [ScaledLU(J, system.row_scale, system.col_scale) for _ in range(100)], repeats) / 100
    Js = system.jacobian_sparse(q, scaled=True)
    sparse = _median_time(lambda: [SparseScaledLU(Js, system.row_scale, system.col_scale) for _ in range(100)], repeats) / 100
    return dense, sparse


def main() -> None:
    with threadpool_limits(1, "blas"):  # as the solver does: one BLAS thread for small dense LU
        _main()


def _main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    models: list[tuple[str, Mechanism, str | None]] = [
        ("four-bar", load_mechanism(EXAMPLES / "fourbar.toml"), None),
        ("slider-crank", load_mechanism(EXAMPLES / "slider_crank.toml"), None),
        ("hydraulic boom", load_mechanism(EXAMPLES / "hydraulic_boom.toml"), "lifting"),
        ("forging (lifting)", load_mechanism(EXAMPLES / "forging_dds.toml"), "lifting"),
        ("chain, 50 bodies", mechanism_from_dict(chain_mechanism()), None),
    ]
    solvers = {"chain, 50 bodies": ("dense", "sparse")}
    print(f"{'model':<20} {'bodies':>6} {'coords':>6} {'steps':>6} {'kin ms/step':>12} {'kin+ID ms/step':>15} "
          f"{'steps/s':>9} {'Newton/step':>12} {'closure m':>10} {'power rel':>10} {'dense LU us':>12} {'sparse LU us':>13}")
    for label0, mech, case in models:
        for solver in solvers.get(label0, ("auto",)):
            label = label0 if solver == "auto" else f"{label0} ({solver})"
            opts = KinematicsOptions(linear_solver=solver)
            c = mech.case(case)
            n_steps = len(c.times())
            t_kin = _median_time(lambda: solve_kinematics(mech, case, options=opts), args.repeats) / n_steps
            t_all = _median_time(lambda: solve_rigid_motion(mech, case, options=opts), args.repeats) / n_steps
            motion = solve_rigid_motion(mech, case)
            newton = motion.stats.newton_iterations / max(n_steps - 1, 1)
            acc = _accuracy(mech, case)
            dense, sparse = _lu_comparison(mech, case, args.repeats)
            print(f"{label:<20} {len(mech.bodies):>6} {3 * len(mech.bodies):>6} {n_steps:>6} {t_kin * 1e3:>12.3f} "
                  f"{t_all * 1e3:>15.3f} {1 / t_all:>9.0f} {newton:>12.2f} {acc['closure_m']:>10.1e} {acc['power_rel']:>10.1e} "
                  f"{dense * 1e6:>12.1f} {sparse * 1e6:>13.1f}")
    print("\ndense vs sparse LU, kinematics + inverse dynamics, ms/step (chains of four-bar loops)")
    for n_loops in (2, 5, 9, 14, 24):
        mech = mechanism_from_dict(chain_mechanism(n_loops, steps=100))
        n_steps = len(mech.case(None).times())
        row = []
        for solver in ("dense", "sparse"):
            opts = KinematicsOptions(linear_solver=solver)
            row.append(_median_time(lambda: solve_rigid_motion(mech, options=opts), args.repeats) / n_steps * 1e3)
        print(f"  {len(mech.bodies):>3} bodies ({3 * len(mech.bodies):>3} coordinates): dense {row[0]:.3f}, sparse {row[1]:.3f}")
    mech = mechanism_from_dict(fourbar_dict())
    motion = solve_rigid_motion(mech)
    th2, w2, a2 = Expression(text=FB_CRANK).evaluate(motion.time)
    ref = freudenstein(th2, w2, a2, -1.0)
    _, qd, qdd = motion.body_state("rocker")
    err = max(float(np.max(np.abs(qd[:, 2] - ref["w4"]))) / float(np.max(np.abs(ref["w4"]))),
              float(np.max(np.abs(qdd[:, 2] - ref["al4"]))) / float(np.max(np.abs(ref["al4"]))))
    print(f"\nfour-bar vs Freudenstein (validation model, 201 steps): max relative rate/acceleration error {err:.1e}")


if __name__ == "__main__":
    main()

"""KED integrator benchmark: steps per second and cost per step against the DOF count.

Systems: frame2d cantilevers (3 DOF per node) of 10 to 300 DOFs, tip load applied suddenly.
Two regimes per solver:

* constant  - M and K constant (one eigen-solution / factorisation, then stepping only);
* varying   - K changes every segment (K(t) = K0 (1 + 0.2 t/T)): the modal solver re-solves
              the eigenproblem and re-projects the state at each segment, Newmark refactorises.

Accuracy: the modal solver is exact for the piecewise-constant system, so it is the reference;
Newmark's error (max over the tip history, relative to the peak) is reported with its
sub-step count. Wall time is the median of ``--repeats`` runs.

Then the forging model (examples/forging_dds.toml): the wall time of a 20 s lift (rigid and
KED), the study's 7 cases x 3 flexibility choices (lifting tau = 20, 50, 100, 200 s; leaning at
three heights; 201 output samples each), and the convergence of the maximum dynamic tong
deviation with the number of segments (split and plain recursion) and of modes kept.

    .venv/bin/python benchmarks/ked.py [--repeats 3] [--segments 200] [--skip-dof]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from flexdyn.ked import ConstantSystem, FunctionSystem, KedResponse, SegmentMatrices, integrate
from flexdyn.validation.cases_ked import cantilever


def median_time(fn: Callable[[], KedResponse], repeats: int) -> tuple[float, KedResponse]:
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    assert result is not None
    return statistics.median(times), result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--segments", type=int, default=200)
    parser.add_argument("--skip-dof", action="store_true", help="skip the DOF-scaling table")
    args = parser.parse_args(argv)
    if not args.skip_dof:
        dof_scaling(args.repeats, args.segments)
    forging(args.repeats)
    return 0


def dof_scaling(repeats: int, n_seg: int) -> None:
    """Cost per segment and steps per second against the DOF count (frame2d cantilevers)."""
    print(f"{'DOF':>5} {'regime':>9} {'solver':>8} {'substeps':>8} {'wall s':>9} {'steps/s':>10} {'us/segment':>11} {'eig':>5} {'fact':>5} {'rel. err':>9}")
    for n_el in (3, 10, 33, 100):
        M, K, tip = cantilever(n_el)
        n = len(M)
        P = np.zeros(n)
        P[tip] = -1.0e3
        w1 = np.sqrt(np.linalg.eigvalsh(np.linalg.solve(np.linalg.cholesky(M), np.linalg.solve(np.linalg.cholesky(M), K).T))[0])
        T = 5 * 2 * np.pi / w1
        t = np.linspace(0.0, T, n_seg + 1)

        def varying(tt: float, M: Any = M, K: Any = K, P: Any = P, T: float = T) -> SegmentMatrices:
            return SegmentMatrices(M=M, K=K * (1 + 0.2 * tt / T), P=P)

        systems = {"constant": ConstantSystem(M=M, K=K, load=P), "varying": FunctionSystem(n_dof=n, func=varying)}
        for regime, system in systems.items():
            t_ref, ref = median_time(lambda: integrate(system, t, "undeformed", solver="modal"), repeats)
            peak = np.max(np.abs(ref.z[:, tip]))
            rows: list[tuple[str, int, float, KedResponse]] = [("modal", 1, t_ref, ref)]
            for sub in (10,):
                tw, res = median_time(lambda: integrate(system, t, "undeformed", solver="newmark", substeps=sub), repeats)
                rows.append(("newmark", sub, tw, res))
            for solver, sub, wall, res in rows:
                err = float(np.max(np.abs(res.z[:, tip] - ref.z[:, tip])) / peak)
                print(
                    f"{n:>5} {regime:>9} {solver:>8} {sub:>8} {wall:>9.4f} {res.stats.steps / wall:>10.0f} "
                    f"{1e6 * wall / n_seg:>11.1f} {res.stats.eigensolves:>5} {res.stats.factorizations:>5} {err:>9.2e}"
                )


def _forging_cases() -> tuple[Any, list[str]]:
    import dataclasses
    from pathlib import Path

    from flexdyn.model.mechanism_loader import load_mechanism
    from flexdyn.model.signals import ConstantSignal, SineRampSignal

    mech = load_mechanism(Path(__file__).resolve().parents[1] / "examples" / "forging_dds.toml")
    lift, lean = mech.case("lifting"), mech.case("leaning")
    cases = []
    for tau in (20.0, 50.0, 100.0, 200.0):
        signal = SineRampSignal(name="lift", start=3.903, delta=2.630, duration=tau)
        cases.append(dataclasses.replace(lift, name=f"lifting_tau{int(tau)}", drivers={"c1": signal}, t_end=tau, dt=tau / 200))
    for position, l1 in (("lowest", 3.953), ("middle", 5.2), ("highest", 6.483)):
        drivers = {**lean.drivers, "c1": ConstantSignal(name="c1", value=l1)}
        cases.append(dataclasses.replace(lean, name=f"leaning_{position}", drivers=drivers, dt=50.4 / 200))
    return dataclasses.replace(mech, cases={c.name: c for c in cases}), [c.name for c in cases]


def forging(repeats: int) -> None:
    from flexdyn.ked.options import KedOptions
    from flexdyn.ked.simulate import simulate_ked
    from flexdyn.rigid import solve_rigid_motion

    mech, names = _forging_cases()
    print("\nforging_dds: 7 cases x 3 flexibility choices (201 samples per case, 40 segments)")
    t_rigid, t_ked = [], []
    for _ in range(repeats):
        tr = tk = 0.0
        for name in names:
            start = time.perf_counter()
            rigid = solve_rigid_motion(mech, name)
            tr += time.perf_counter() - start
            for flexible in ("all", "cylinders", "links"):
                start = time.perf_counter()
                simulate_ked(mech, name, KedOptions(flexible=flexible), rigid=rigid)
                tk += time.perf_counter() - start
        t_rigid.append(tr)
        t_ked.append(tk)
    print(f"  rigid (7 cases): {statistics.median(t_rigid):.2f} s; KED (21 runs): {statistics.median(t_ked):.2f} s; "
          f"total {statistics.median(t_rigid) + statistics.median(t_ked):.2f} s")
    name = "lifting_tau20"
    start = time.perf_counter()
    rigid = solve_rigid_motion(mech, name)
    tr = time.perf_counter() - start
    start = time.perf_counter()
    res = simulate_ked(mech, name, KedOptions(flexible="all"), rigid=rigid)
    print(f"  20 s lift, all flexible: rigid {tr:.3f} s + KED {time.perf_counter() - start:.3f} s ({res.stats.message})")
    print("  max dynamic tong deviation (mm) vs segments, all flexible, tau = 20 s:")
    print(f"  {'segments':>8} {'split':>9} {'plain':>9}")
    for n_seg in (10, 20, 40, 100, 200):
        row = []
        for split in ("quasi-static", "none"):
            r = simulate_ked(mech, name, KedOptions(flexible="all", n_segments=n_seg, split=split), rigid=rigid)
            row.append(1e3 * float(np.max(np.linalg.norm(r["dynamic_deviation:A"], axis=1))))
        print(f"  {n_seg:>8} {row[0]:>9.4f} {row[1]:>9.4f}")
    full = simulate_ked(mech, name, KedOptions(flexible="all"), rigid=rigid)
    ref = full["deviation:A"]
    scale = float(np.max(np.linalg.norm(full["dynamic_deviation:A"], axis=1)))
    print("  modes kept (all flexible, tau = 20 s): max |tong deviation - all modes| / max dynamic deviation")
    print(f"  {'modes':>6} {'plain':>9} {'static corr.':>12}")
    for m in (1, 2, 3, 5, 10):
        row = []
        for corr in (False, True):
            r = simulate_ked(mech, name, KedOptions(flexible="all", n_modes=m, static_correction=corr), rigid=rigid)
            row.append(float(np.max(np.linalg.norm(r["deviation:A"] - ref, axis=1))) / scale)
        print(f"  {m:>6} {row[0]:>9.3g} {row[1]:>12.3g}")


if __name__ == "__main__":
    raise SystemExit(main())

"""KED integrator benchmark: steps per second and cost per step against the DOF count.

Systems: frame2d cantilevers (3 DOF per node) of 10 to 300 DOFs, tip load applied suddenly.
Two regimes per solver:

* constant  - M and K constant (one eigen-solution / factorisation, then stepping only);
* varying   - K changes every segment (K(t) = K0 (1 + 0.2 t/T)): the modal solver re-solves
              the eigenproblem and re-projects the state at each segment, Newmark refactorises.

Accuracy: the modal solver is exact for the piecewise-constant system, so it is the reference;
Newmark's error (max over the tip history, relative to the peak) is reported with its
sub-step count. Wall time is the median of ``--repeats`` runs.

    .venv/bin/python benchmarks/ked.py [--repeats 3] [--segments 200]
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
    args = parser.parse_args(argv)
    n_seg = args.segments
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
            t_ref, ref = median_time(lambda: integrate(system, t, "undeformed", solver="modal"), args.repeats)
            peak = np.max(np.abs(ref.z[:, tip]))
            rows: list[tuple[str, int, float, KedResponse]] = [("modal", 1, t_ref, ref)]
            for sub in (10,):
                tw, res = median_time(lambda: integrate(system, t, "undeformed", solver="newmark", substeps=sub), args.repeats)
                rows.append(("newmark", sub, tw, res))
            for solver, sub, wall, res in rows:
                err = float(np.max(np.abs(res.z[:, tip] - ref.z[:, tip])) / peak)
                print(
                    f"{n:>5} {regime:>9} {solver:>8} {sub:>8} {wall:>9.4f} {res.stats.steps / wall:>10.0f} "
                    f"{1e6 * wall / n_seg:>11.1f} {res.stats.eigensolves:>5} {res.stats.factorizations:>5} {err:>9.2e}"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

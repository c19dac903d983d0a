"""Time of the forging study (seed 000) in a plain loop and on worker processes (issue 15).

The goal: the study's computing part (what ``summary.json`` reports as ``runtime_s``: the rigid
solves, the 36 KED runs with their self-checks, and the nonlinear second opinion) under 5 s on
this 2-core machine. Each repeat runs the computing part once per ``--workers`` setting, the
settings interleaved (the machine is shared: its load drifts), and prints medians of the wall
time and of the CPU time (this process and its workers), the speed-up against one worker, the
time of each piece of work (from the one-worker passes, run piece by piece) and, with
``--whole``, the whole study with its figures, CSV tables and report.

    .venv/bin/python benchmarks/forging_study.py [--repeats N] [--workers 1,2] [--whole]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flexdyn.allocator import keep_freed_memory
from flexdyn.studies import forging
from flexdyn.studies.parallel import usable_cores


def _cpu() -> float:
    """CPU time of this process and of its ended children (the workers, once joined), s."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    w, c = time.perf_counter(), _cpu()
    out = fn()
    return out, time.perf_counter() - w, _cpu() - c


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def computing_part(workers: int) -> tuple[float, float]:
    """Wall and CPU time of the study's computing part on ``workers`` processes."""
    mech = forging.default_model()
    _, wall, cpu = _timed(lambda: forging.compute(mech, progress=False, workers=workers))
    return wall, cpu


def pieces() -> dict[str, float]:
    """Wall time of each piece of the study's work, run one after the other here."""
    mech = forging.default_model()
    out = {}
    for piece in forging.study_work(mech, quick=False, second_opinion=True):
        _, out[piece.name], _ = _timed(lambda: piece.fn(*piece.args))
    return out


def whole_study(workers: int) -> tuple[float, float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        summary, wall, cpu = _timed(lambda: forging.run_study(Path(tmp) / "f", progress=False, workers=workers))
    return float(summary["runtime_s"]), wall, cpu


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):6.2f} s (min {min(values):.2f}, max {max(values):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", default=f"1,{usable_cores()}", help="comma-separated worker counts")
    parser.add_argument("--whole", action="store_true", help="also time the whole study (figures, tables, report)")
    args = parser.parse_args()
    keep_freed_memory()  # as `flexdyn study forging` does (its workers too): flexdyn.allocator
    settings = [int(w) for w in args.workers.split(",")]
    print(f"forging study, {args.repeats} repeats, settings interleaved; {usable_cores()} usable cores; "
          f"load before {_load()}")
    wall: dict[int, list[float]] = {w: [] for w in settings}
    cpu: dict[int, list[float]] = {w: [] for w in settings}
    whole: dict[int, list[tuple[float, float, float]]] = {w: [] for w in settings}
    times: list[dict[str, float]] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the study reports its self-check estimates
        forging.compute(forging.default_model(), progress=False, workers=1)  # warm: imports, numba caches
        for _ in range(args.repeats):
            for w in settings:
                a, b = computing_part(w)
                wall[w].append(a)
                cpu[w].append(b)
                if args.whole:
                    whole[w].append(whole_study(w))
            times.append(pieces())
    print(f"load after {_load()}")
    base = statistics.median(wall[settings[0]])
    print("computing part (runtime_s of summary.json), median of the repeats:")
    for w in settings:
        med = statistics.median(wall[w])
        print(f"  workers {w}: wall {_median(wall[w])}, CPU {_median(cpu[w])}, speed-up {base / med:.2f}")
        if args.whole:
            runtime = [r[0] for r in whole[w]]
            print(f"    whole study incl. figures: wall {_median([r[1] for r in whole[w]])}, CPU "
                  f"{_median([r[2] for r in whole[w]])}; its runtime_s {_median(runtime)}")
    print("pieces of work, one after the other (median wall):")
    for name in times[0]:
        print(f"  {name:18s} {statistics.median(t[name] for t in times):6.2f} s")
    print(f"  {'sum':18s} {statistics.median(sum(t.values()) for t in times):6.2f} s")
    best = min(statistics.median(wall[w]) for w in settings)
    print(f"goal measure (computing part, wall, best setting) {best:.2f} s against 5 s")


if __name__ == "__main__":
    main()

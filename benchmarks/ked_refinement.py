"""How the KED error of the forging study's undeformed-start lifts falls with the segments (issue 15).

Runs one lifting case of the forging study (``--tau``, default 50 s) from an undeformed start at
40..640 segments and against a fine reference (``--reference`` segments), each without the
self-check, and prints per level: the TRUE error (max over time of the tong's deviation against
the reference, relative to its peak), its observed order between levels, the change to the
level before over 3 (the order-2 rule the self-check used before it took the observed order),
and the first mode's ``omega h`` (a held frequency jumps at every
boundary; the jumps add up coherently near ``omega h = m pi``).

    PYTHONPATH=src .venv/bin/python benchmarks/ked_refinement.py [--tau 50] [--reference 5120]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from typing import Any

import numpy as np

from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import point_deviations, run_ked_checked
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.studies import forging


def study_motion(tau: float) -> tuple[Any, str, Any]:
    """The forging study's mechanism, lifting case and output-grid motion for ``tau``."""
    mech = forging.default_model()
    case = forging.lifting_case(mech, tau, forging.RIGID_INTERVALS)
    mech = dataclasses.replace(mech, cases={**mech.cases, case.name: case})
    coarse = solve_rigid_motion(mech, case.name)
    n_out = max(forging.RIGID_INTERVALS, int(np.ceil(forging.SAMPLES_PER_SECOND * (case.t_end - case.t_start))))
    return mech, case.name, resample_motion(coarse, np.linspace(case.t_start, case.t_end, n_out + 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--tau", type=float, default=50.0)
    parser.add_argument("--reference", type=int, default=5120)
    parser.add_argument("--levels", type=int, nargs="*", default=[40, 80, 160, 320, 640, 1280])
    parser.add_argument("--initial-state", default="undeformed")
    parser.add_argument("--hold", default="midpoint")
    parser.add_argument("--frequencies", default="held", choices=("held", "drifting"))
    parser.add_argument("--switches", default="sudden", choices=("sudden", "corrected"))
    parser.add_argument("--reference-switches", default=None, choices=("sudden", "corrected"))

    args = parser.parse_args()
    mech, case, motion = study_motion(args.tau)
    cache: dict[str, Any] = {}

    def run(n: int, switches: str | None = None) -> tuple[np.ndarray, dict[str, Any], float]:
        t0 = time.perf_counter()
        o = KedOptions(flexible="all", initial_state=args.initial_state, n_segments=n, check="off", reactions=False,
                       fields=False, n_modes=45 if args.initial_state == "undeformed" else None, hold=args.hold, frequencies=args.frequencies,
                       switches=switches or args.switches)
        r = run_ked_checked(mech, case, o, rigid=motion, cache=cache)
        return point_deviations(r)[forging.TONG], r.options, time.perf_counter() - t0

    ref, ref_opts, t_ref = run(args.reference, args.reference_switches)
    peak = float(np.max(np.linalg.norm(ref, axis=1)))
    print(f"tau {args.tau:g} s, {args.initial_state} start, reference {args.reference} segments ({t_ref:.1f} s), "
          f"peak deviation {1e3 * peak:.4f} mm")
    print(f"{'segments':>8} {'true err %':>11} {'order':>6} {'estimate %':>11} {'est/true':>8} {'w1 h':>6}  time s")
    prev_err = prev_dev = None
    for n in args.levels:
        dev, opts, dt = run(n)
        err = float(np.max(np.linalg.norm(dev - ref, axis=1))) / peak
        order = math.log2(prev_err / err) if prev_err else float("nan")
        est = float(np.max(np.linalg.norm(dev - prev_dev, axis=1))) / float(np.max(np.linalg.norm(dev, axis=1))) / 3 \
            if prev_dev is not None else float("nan")
        w1h = 2 * np.pi * 3.0 * args.tau / n
        print(f"{n:8d} {100 * err:11.4f} {order:6.2f} {100 * est:11.4f} {est / err:8.2f} {w1h:6.2f}  {dt:.2f}")
        prev_err, prev_dev = err, dev


if __name__ == "__main__":
    main()

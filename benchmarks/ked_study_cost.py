"""KED's serial cost in the forging study (issue 15): `forging.run_cases` on one process.

Prints the wall and CPU time of the rigid solves and the 36 KED runs with their self-checks
(``workers=1``: no process pool, so the figure is KED's own cost), and the segments the
undeformed-start lifts refine to. ``--order-two-rule`` replaces the self-check's observed order
by the order 2 assumed before (decisions.md, "An honest self-check"): the same segments as before
that change, to compare the engine's cost at equal work.

    PYTHONPATH=src .venv/bin/python benchmarks/ked_study_cost.py [--order-two-rule]
"""

from __future__ import annotations

import argparse
import time
import warnings

from flexdyn.studies import forging


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--order-two-rule", action="store_true")
    args = parser.parse_args()
    if args.order_two_rule:
        import flexdyn.ked.selfcheck as selfcheck

        selfcheck.observed_order = lambda fine, coarse: (2.0, float("nan"))  # type: ignore[assignment]
    mech = forging.default_model()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the study reports its estimates
        forging.run_cases(mech, progress=False, quick=True, workers=1)  # numba loaded
        wall, cpu = time.perf_counter(), time.process_time()
        cases = forging.run_cases(mech, progress=False, workers=1)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    segments = {c.label: c.ked["all_undeformed"].meta["n_segments"] for c in cases if "all_undeformed" in c.ked}
    print(f"run_cases (rigid + 36 KED runs, one process): wall {wall:.2f} s, CPU {cpu:.2f} s; "
          f"undeformed-start segments {segments}")


if __name__ == "__main__":
    main()

"""``flexdyn study NAME [--out DIR] [--quick]``: run one of the built-in case studies.

Studies are the modules of `flexdyn.studies` that define ``STUDY_NAME`` and
``run_study(out_dir, *, quick=False) -> dict``; they are discovered, not listed here.
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
import time
from pathlib import Path
from typing import Any

from flexdyn.cli.run import add_field_arguments, check_field_arguments
from flexdyn.errors import ModelError
from flexdyn.studies import discover_studies


def add_parser(sub: Any) -> None:
    studies = discover_studies()
    p = sub.add_parser("study", help="run a built-in case study (figures, CSV tables, summary.json, report)")
    p.add_argument("name", choices=sorted(studies), help="which study")
    p.add_argument("--out", type=Path, default=None, help="output directory (default: out/<name>)")
    p.add_argument("--quick", action="store_true", help="reduced resolution, for a fast look")
    p.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="worker processes for the study's independent runs (default: one per usable core; "
                        "1: all in this process); the results do not depend on it (forging study)")
    add_field_arguments(p)
    p.set_defaults(handler=run)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {value}")
    return value


def run(args: argparse.Namespace) -> int:
    studies = discover_studies()
    module = studies[args.name]
    out = args.out if args.out is not None else Path("out") / args.name
    start = time.perf_counter()
    extra: dict[str, Any] = {}
    if args.vtk or args.animate:
        check_field_arguments(args)
        if "mesh" not in inspect.signature(module.run_study).parameters:
            raise ModelError(f"--vtk / --animate: study '{args.name}' has no mesh outputs (the forging and percussion studies have)")
        extra["mesh"] = {"vtk": args.vtk, "animate": args.animate, "magnification": args.magnification,
                         "max_instants": args.frames}
    if args.workers is not None:
        if "workers" not in inspect.signature(module.run_study).parameters:
            raise ModelError(f"--workers: study '{args.name}' runs in one process (the forging study has workers)")
        extra["workers"] = args.workers
    summary = module.run_study(out, quick=args.quick, **extra)
    elapsed = time.perf_counter() - start
    print(f"flexdyn study {args.name}: wrote {out} in {elapsed:.1f} s", file=sys.stderr)
    headline = {k: v for k, v in summary.items() if not isinstance(v, (list, dict))}
    if headline:
        print(json.dumps(headline, indent=2, default=str))
    report = out / "report.md"
    if report.exists():
        print(f"report: {report}")
    return 0

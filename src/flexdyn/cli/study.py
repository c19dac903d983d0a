"""``flexdyn study NAME [--out DIR] [--quick]``: run one of the built-in case studies.

Studies are the modules of `flexdyn.studies` that define ``STUDY_NAME`` and
``run_study(out_dir, *, quick=False) -> dict``; they are discovered, not listed here.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from flexdyn.studies import discover_studies


def add_parser(sub: Any) -> None:
    studies = discover_studies()
    p = sub.add_parser("study", help="run a built-in case study (figures, CSV tables, summary.json, report)")
    p.add_argument("name", choices=sorted(studies), help="which study")
    p.add_argument("--out", type=Path, default=None, help="output directory (default: out/<name>)")
    p.add_argument("--quick", action="store_true", help="reduced resolution, for a fast look")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    studies = discover_studies()
    module = studies[args.name]
    out = args.out if args.out is not None else Path("out") / args.name
    start = time.perf_counter()
    summary = module.run_study(out, quick=args.quick)
    elapsed = time.perf_counter() - start
    print(f"flexdyn study {args.name}: wrote {out} in {elapsed:.1f} s", file=sys.stderr)
    headline = {k: v for k, v in summary.items() if not isinstance(v, (list, dict))}
    if headline:
        print(json.dumps(headline, indent=2, default=str))
    report = out / "report.md"
    if report.exists():
        print(f"report: {report}")
    return 0

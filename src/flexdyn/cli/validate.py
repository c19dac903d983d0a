"""``flexdyn validate``: run the built-in validation cases and print a table."""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from flexdyn.validation.registry import Check, all_cases


def add_parser(sub: Any) -> None:
    p = sub.add_parser("validate", help="run the built-in validation cases")
    p.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    p.add_argument("--case", action="append", metavar="NAME", help="run only this case (repeatable)")
    p.add_argument("--list", action="store_true", help="list the case names and exit")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    cases = all_cases()
    if args.list:
        print("\n".join(cases))
        return 0
    selected = args.case or list(cases)
    unknown = [c for c in selected if c not in cases]
    if unknown:
        print(f"flexdyn validate: unknown case(s) {', '.join(unknown)}; known: {', '.join(cases)}", file=sys.stderr)
        return 2
    checks: list[Check] = []
    timings: dict[str, float] = {}
    for name in selected:
        start = time.perf_counter()
        checks.extend(cases[name]())
        timings[name] = time.perf_counter() - start
    if args.json:
        print(json.dumps([c.as_dict() for c in checks], indent=2))
    else:
        print(format_table(checks))
        failed = sum(not c.passed for c in checks)
        print(f"\n{len(checks) - failed} passed, {failed} failed ({len(selected)} cases, {sum(timings.values()):.1f} s)")
    return 0 if all(c.passed for c in checks) else 1


def format_table(checks: list[Check]) -> str:
    header = ("case", "quantity", "computed", "reference", "rel. error", "tolerance", "pass")
    rows = [
        (
            c.case,
            c.quantity,
            f"{c.computed:.6g}",
            f"{c.reference:.6g}",
            f"{c.rel_error:.2e}",
            f"{c.tolerance:.1e}",
            "yes" if c.passed else "NO",
        )
        for c in checks
    ]
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines.extend("  ".join(v.ljust(w) for v, w in zip(r, widths)) for r in rows)
    return "\n".join(lines)

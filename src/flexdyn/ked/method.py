"""The ``ked`` method of ``flexdyn run`` (a plug-in of `flexdyn.cli.run`).

``flexdyn run MODEL --case NAME --method ked [--flexible all|cylinders|links|NAMES]
[--solver modal|newmark] [--initial-state static|undeformed] [--segments N] [--damping ZETA]``
"""

from __future__ import annotations

import argparse
from typing import Any

from flexdyn.ked.simulate import simulate_ked
from flexdyn.model.mechanism import LoadCase, Mechanism
from flexdyn.results import SimulationResult

METHOD = "ked"


def add_arguments(group: Any) -> None:
    """Options of the ked method."""
    group.add_argument(
        "--flexible",
        default="all",
        metavar="WHICH",
        help="flexible parts: all, cylinders, links, or comma-separated member/cylinder names (default all)",
    )
    group.add_argument("--solver", choices=("modal", "newmark"), default="modal", help="KED integrator (default modal)")
    group.add_argument(
        "--initial-state",
        choices=("static", "undeformed"),
        default="static",
        help="elastic state at the start: static equilibrium (default) or undeformed",
    )
    group.add_argument("--segments", type=int, default=None, metavar="N", help="segments with frozen matrices (default 40)")
    group.add_argument("--damping", type=float, default=0.0, metavar="ZETA", help="modal damping ratio (default 0)")
    group.add_argument("--substeps", type=int, default=None, metavar="N", help="Newmark steps per segment (newmark solver; default 50)")


def run(mechanism: Mechanism, case: LoadCase, args: argparse.Namespace) -> SimulationResult:
    """Run KED with the options of ``args``."""
    options: dict[str, Any] = {"damping_ratio": float(getattr(args, "damping", 0.0))}
    solver = getattr(args, "solver", "modal")
    if solver == "newmark":
        options["substeps"] = int(getattr(args, "substeps", None) or 50)
    return simulate_ked(
        mechanism,
        case,
        flexible=getattr(args, "flexible", "all"),
        solver=solver,
        initial_state=getattr(args, "initial_state", "static"),
        n_segments=getattr(args, "segments", None),
        progress=not getattr(args, "quiet", False),
        **options,
    )

"""``flexdyn run MODEL --case NAME --method rigid --out DIR``: simulate one load case.

Writes into DIR (atomically: a failed run leaves any previous DIR untouched):

``results.csv``         time, every named point's position, cylinder lengths, forces and
                        pressures, driven joints' angles and torques
``signals.csv``         every signal of the result (adds pin forces, energies, powers)
``summary.json``        the run in numbers (extremes, power balance, solver counters)
``end_effector_path.png`` and ``cylinder_forces.png``; ``deviation.png`` when the result has
                        the end effector's ``deviation:`` signal (flexible methods)
``end_state.csv``       flexible methods: the elastic state at the last instant, in the
                        initial-state file format (docs/model-format.md), for ``--state-file``

Every model kind runs through `flexdyn.simulate` (`flexdyn.api`); this module only turns the
command line into the method's options dataclass (`method_options`), calls it and writes files.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.api import KedOptions, NonlinearOptions, RigidOptions, load, options_for, simulate
from flexdyn.errors import ModelError
from flexdyn.post.field_outputs import DEFAULT_INSTANTS
from flexdyn.io import atomic_output_dir, atomic_write_csv, atomic_write_json
from flexdyn.model.state_file import write_state_csv
from flexdyn.model.mechanism import Mechanism
from flexdyn.post.mechanism_plots import write_run_plots
from flexdyn.post.nonlinear_plots import write_history_plots
from flexdyn.post.summary import generic_summary, summary
from flexdyn.results import SimulationResult
from flexdyn.studies.steel_pan import parse_pan

METHODS = ("rigid", "ked", "nonlinear")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("run", help="simulate a load case of a model")
    p.add_argument("model", type=Path, help="model file (TOML): a planar mechanism, a serial arm ([arm]) or a nonlinear system ([system])")
    p.add_argument("--case", metavar="NAME", help="load case (required if the model has several)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory (replaced atomically)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--method", choices=METHODS, default="rigid", help="simulation method (default rigid)")
    add_method_arguments(p)
    add_field_arguments(p)
    p.set_defaults(handler=run)


def add_method_arguments(p: Any) -> None:
    """The options of the ked and nonlinear methods on parser ``p`` (also ``flexdyn sweep``'s).
    Every default is None: the options dataclasses (`KedOptions`, `NonlinearOptions`) hold the
    defaults the help texts quote."""
    ked = p.add_argument_group("method ked (--flexible, --initial-state and --damping also nonlinear)")
    ked.add_argument("--flexible", default=None, metavar="WHICH",
                     help="flexible parts: all, cylinders, links, or comma-separated member/cylinder names (default all)")
    ked.add_argument("--solver", choices=("modal", "newmark"), default=None, help="KED integrator (default modal)")
    ked.add_argument("--initial-state", choices=("static", "undeformed"), default=None,
                     help="elastic state at the start, ked and nonlinear: static equilibrium at rest under gravity "
                          "and the loads (default) or undeformed")
    ked.add_argument("--segments", type=int, default=None, metavar="N",
                     help="segments with frozen matrices (default: from the bodies' rotations, refined until the self-check passes)")
    ked.add_argument("--max-rotation", type=float, default=None, metavar="RAD",
                     help="default segments: largest rotation of any body per segment, rad (default 0.1)")
    ked.add_argument("--modes", type=int, default=None, metavar="N", help="modes kept by the modal solver (default: those below the cut-off)")
    ked.add_argument("--mode-cutoff", type=float, default=None, metavar="X",
                     help="keep the modes below X times the fastest body rate (default 50); 0 keeps all")
    ked.add_argument("--ked-tolerance", type=float, default=None, metavar="TOL",
                     help="self-check: estimated error allowed, relative to the peak deviation (default 0.01)")
    ked.add_argument("--check", choices=("auto", "error", "warn", "off"), default=None,
                     help="self-check above the tolerance: fail, warn (success false in summary.json), or skip; "
                          "auto (default): fail with the default segments, warn with --segments")
    ked.add_argument("--frame", choices=("co-rotated", "global"), default=None,
                     help="elastic coordinates: each body's own frame (default) or global axes (the seed's)")
    ked.add_argument("--no-geometric-stiffness", action="store_true", default=None,
                     help="leave out the geometric stiffness of the kineto-static forces (the seed's structure)")
    ked.add_argument("--damping", type=float, default=None, metavar="ZETA",
                     help="modal damping ratio, ked and nonlinear (the first mode's; default: the file's [damping], else 0)")
    ked.add_argument("--rayleigh-alpha", type=float, default=None, metavar="1/S",
                     help="Rayleigh mass-proportional damping, 1/s (ked and nonlinear; default: the file's [damping])")
    ked.add_argument("--rayleigh-beta", type=float, default=None, metavar="S",
                     help="Rayleigh stiffness-proportional damping, s (ked and nonlinear; default: the file's [damping])")
    ked.add_argument("--cylinder-damping", type=float, default=None, metavar="N_S_PER_M",
                     help="dashpot on every flexible cylinder, N s/m (ked and nonlinear; default: the file's [damping])")
    ked.add_argument("--substeps", type=int, default=None, metavar="N", help="Newmark steps per segment (newmark solver; default 50)")
    nl = p.add_argument_group("method nonlinear")
    nl.add_argument("--nl-substeps", type=int, default=None, metavar="N",
                    help="nonlinear steps per output step of a mechanism's case (default 10)")
    nl.add_argument("--rho-inf", type=float, default=None, metavar="R",
                    help="generalized-alpha spectral radius at infinity (default 0.9, or the model file's)")
    nl.add_argument("--nl-initial-state", choices=("static", "undeformed", "quasi-static"), default=None,
                    help="elastic state at the start (default: --initial-state): static, undeformed, or for "
                         "mechanisms quasi-static (equilibrium including the inertia forces of the rigid motion at "
                         "the start); serial arms and [system] files default to the file's start, else undeformed")
    nl.add_argument("--state-file", default=None, metavar="FILE.csv",
                    help="planar [system] files (nonlinear) and mechanisms (ked, nonlinear): start from the nodal "
                         "displacements and velocities in FILE.csv (docs/model-format.md, initial state file)")


def method_keywords(args: argparse.Namespace, kind: str) -> dict[str, Any]:
    """The fields of ``args.method``'s options dataclass set on the command line, for a ``kind``
    of model (flags left at None keep the dataclass's default)."""
    given: dict[str, Any] = {}
    if args.method == "ked":
        given = {"flexible": args.flexible, "solver": args.solver, "initial_state": args.initial_state,
                 "n_segments": args.segments, "damping_ratio": args.damping, "substeps": args.substeps,
                 "max_rotation": args.max_rotation, "n_modes": args.modes, "tolerance": args.ked_tolerance,
                 "check": args.check, "frame": args.frame,
                 "geometric": False if args.no_geometric_stiffness else None,
                 "rayleigh_alpha": args.rayleigh_alpha, "rayleigh_beta": args.rayleigh_beta,
                 "cylinder_damping": args.cylinder_damping, "state_file": args.state_file}
        if args.mode_cutoff is not None:  # 0 keeps every mode (None in KedOptions)
            given["mode_cutoff"] = None if args.mode_cutoff == 0 else args.mode_cutoff
    elif args.method == "nonlinear":
        given = {"substeps": args.nl_substeps, "rho_inf": args.rho_inf,
                 "initial_state": args.nl_initial_state or args.initial_state, "state_file": args.state_file}
        if kind == "mechanism":  # the KED flags the nonlinear method shares on mechanisms
            given.update(flexible=args.flexible, damping_ratio=args.damping, rayleigh_alpha=args.rayleigh_alpha,
                         rayleigh_beta=args.rayleigh_beta, cylinder_damping=args.cylinder_damping)
    return {k: v for k, v in given.items() if v is not None or k == "mode_cutoff"}


def method_options(args: argparse.Namespace, kind: str) -> RigidOptions | KedOptions | NonlinearOptions:
    """The options dataclass of ``args.method`` for a ``kind`` of model, from the command line."""
    return options_for(args.method, **method_keywords(args, kind))


def add_field_arguments(p: Any) -> None:
    """``--vtk``, ``--animate``, ``--magnification``, ``--frames`` (also the studies')."""
    g = p.add_argument_group("mesh outputs (flexible methods)")
    g.add_argument("--vtk", action="store_true", help="write a ParaView time series (vtk/mesh.pvd, one VTU per stored instant; needs meshio)")
    g.add_argument("--animate", action="store_true", help="write animation.gif (and .mp4 where ffmpeg exists) of the deformed mesh")
    g.add_argument("--magnification", type=float, default=None, metavar="X",
                   help="factor on the elastic displacement in the animation (default: a round factor making it about 5 %% of the size)")
    g.add_argument("--frames", type=int, default=DEFAULT_INSTANTS, metavar="N",
                   help=f"at most N stored instants (GIF frames, VTU files), evenly thinned; default {DEFAULT_INSTANTS}, at least 20")


def check_field_arguments(args: argparse.Namespace) -> None:
    """Refuse bad mesh-output options before any work (meshio missing, rigid method, too few frames)."""
    wanted = getattr(args, "vtk", False) or getattr(args, "animate", False)
    if getattr(args, "vtk", False):
        from flexdyn.post.vtk import require_meshio

        require_meshio()
    if wanted and getattr(args, "method", None) == "rigid":
        raise ModelError("--vtk / --animate show the deformed mesh of a flexible run: use --method ked or nonlinear, not rigid")
    frames = getattr(args, "frames", DEFAULT_INSTANTS)
    if wanted and frames < 20:
        raise ModelError(f"--frames = {frames}: need at least 20 stored instants")
    mag = getattr(args, "magnification", None)
    if mag is not None and not mag > 0:
        raise ModelError(f"--magnification = {mag}: must be a positive factor")


def field_outputs(result: SimulationResult, directory: Path, args: argparse.Namespace, title: str) -> dict[str, Any]:
    """The ``--vtk`` / ``--animate`` outputs of ``result`` in ``directory`` (`flexdyn.post.field_outputs`)."""
    from flexdyn.post.field_outputs import write_field_outputs

    written = write_field_outputs(result, directory, vtk=getattr(args, "vtk", False), animate=getattr(args, "animate", False),
                                  magnification=getattr(args, "magnification", None), max_instants=getattr(args, "frames", DEFAULT_INSTANTS),
                                  title=title)
    if "animation" in written:
        a = written["animation"]
        print(f"flexdyn run: animation.gif: {a['frames']} frames, elastic displacement x {a['magnification']:g}"
              + (f", {a['mp4']}" if a["mp4"] else " (no ffmpeg: no MP4)"))
    if "vtk" in written:
        print(f"flexdyn run: ParaView series {written['vtk']} ({written['stored_instants']} instants)")
    return written


def run(args: argparse.Namespace) -> int:
    check_field_arguments(args)
    model = load(args.model)
    if model.kind == "serial_arm" and "pan" in model.data:  # the percussion study's table: checked here too
        parse_pan(model.data["pan"], source=str(args.model))
    result = simulate(model, args.case, args.method, progress=not args.quiet, options=method_options(args, model.kind))
    with atomic_output_dir(args.out) as work:
        if model.kind == "mechanism":
            write_outputs(result, model.description, work, plots=not args.no_plots)
        else:
            result.to_csv(work / "results.csv")
            atomic_write_json(work / "summary.json", generic_summary(result))
            if not args.no_plots:
                write_history_plots(result, work)
        field_outputs(result, work, args, f"{model.name} / {result.meta['case']} ({args.method})")
        if result.end_state is not None:  # the last instant, to continue from with --state-file
            write_state_csv(work / "end_state.csv", dict(result.end_state))
    verdict = "" if result.stats.success else " (NOT converged: see the warning and summary.json)"
    print(f"flexdyn run: {model.name} / {result.meta['case']} ({args.method}): {len(result.time)} steps in "
          f"{result.stats.wall_time_s:.2f} s -> {args.out}{verdict}")
    return 0




def results_table(result: SimulationResult) -> tuple[list[str], list[np.ndarray]]:
    """Columns of results.csv: time, point positions, cylinder lengths/forces/pressures, drives."""
    header = ["time [s]"]
    columns: list[np.ndarray] = [result.time]
    for name in result.names("point"):
        xy = np.asarray(result[f"point:{name}"])
        header += [f"{name}_x [m]", f"{name}_y [m]"]
        columns += [xy[:, 0], xy[:, 1]]
    for kind, unit in (("cylinder_length", "m"), ("cylinder_force", "N"), ("cylinder_pressure", "Pa")):
        for name in result.names(kind):
            header.append(f"{kind}:{name} [{unit}]")
            columns.append(np.asarray(result[f"{kind}:{name}"]))
    for name in result.names("joint_angle"):
        header += [f"joint_angle:{name} [rad]", f"joint_torque:{name} [N m]"]
        columns += [np.asarray(result[f"joint_angle:{name}"]), np.asarray(result[f"joint_torque:{name}"])]
    return header, columns


def write_outputs(result: SimulationResult, mechanism: Mechanism, directory: Path, *, plots: bool = True) -> None:
    """Write results.csv, signals.csv, summary.json and the plots into ``directory``."""
    header, columns = results_table(result)
    atomic_write_csv(directory / "results.csv", header, columns)
    result.to_csv(directory / "signals.csv")
    atomic_write_json(directory / "summary.json", summary(result, mechanism))
    if plots:
        write_run_plots(result, directory)


if __name__ == "__main__":  # pragma: no cover
    from flexdyn.cli.main import main

    sys.exit(main(["run", *sys.argv[1:]]))

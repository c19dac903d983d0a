"""Options of the KED method (`flexdyn.simulate(model, method="ked", **options)`,
`flexdyn.ked.simulate.simulate_ked(mechanism, case, options)`): the one place of their defaults,
validated when made."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Literal

from flexdyn.errors import ModelError
from flexdyn.ked.integrate import SOLVERS
from flexdyn.ked.resolution import MAX_ROTATION, MODE_CUTOFF
from flexdyn.ked.selfcheck import DEFAULT_TOLERANCE
from flexdyn.options import check_choice, check_flexible, check_number

__all__ = ["KedOptions", "NEWMARK_SUBSTEPS"]

#: Newmark steps per segment when ``substeps`` is not given: the forging lift's dynamic tong
#: deviation then agrees with the modal solver's piecewise-exact one (validation case ked-newmark)
NEWMARK_SUBSTEPS = 50


@dataclass(frozen=True, slots=True, kw_only=True)
class KedOptions:
    """Settings of a KED run.

    Parameters
    ----------
    flexible
        Flexible parts: ``"all"``, ``"cylinders"``, ``"links"`` or names of beam members and
        cylinders (the rest is rigid).
    solver
        KED integrator: ``"modal"`` (piecewise-exact Duhamel) or ``"newmark"``.
    initial_state
        ``"static"`` (at rest in static equilibrium at the start) or ``"undeformed"``.
    n_segments
        Segments with frozen matrices (None: from the bodies' rotations, refined until the
        self-check passes; `flexdyn.ked.simulate.run_ked_checked`).
    split, load, hold
        ``"quasi-static"``/``"none"``; ``"linear"``/``"constant"``; ``"midpoint"``/``"start"``
        (see `flexdyn.ked.simulate`).
    frequencies
        Modal solver with ``hold="midpoint"``: ``"drifting"`` (each mode's frequency follows a
        quadratic through the segment's start, middle and end, the shapes held at the middle;
        `flexdyn.ked.modal_samples.drifting_samples`) or ``"held"`` (frequencies held at the
        middle like the shapes: the frequency jumps at every boundary).
    switches
        Modal solver: ``"corrected"`` (the held segment's first-order error from the structure's
        change, added at its middle; no aliasing of the switches, `flexdyn.ked.modal`) or
        ``"sudden"`` (the seed's: the state projected onto the next segment's modes only).
    n_frequencies
        Natural frequencies reported as ``frequency:<k>`` (0 to 6).
    damping_ratio, rayleigh_alpha, rayleigh_beta, cylinder_damping
        The damping (`flexdyn.model.damping`): modal ratio (1, in [0, 1)), Rayleigh ``alpha``
        (1/s) and ``beta`` (s), and a dashpot on every flexible cylinder (N s/m). None: the
        mechanism file's ``[damping]`` (else none); a value given replaces the file's.
    n_modes
        Modal solver: modes kept (None: all).
    static_correction
        Modal solver: add the static response of the truncated modes.
    substeps
        Newmark solver: steps per segment (None: `NEWMARK_SUBSTEPS`).
    frame
        ``"co-rotated"`` (each body's elastic DOFs in its frame; stable for any number of modes)
        or ``"global"`` (the seed's), `flexdyn.ked.corotation`.
    geometric, centrifugal
        Geometric stiffness of the rigid kineto-static forces, and the centrifugal softening that
        goes with it in the co-rotated frame (`flexdyn.ked.geometric`); ``geometric=False`` is the
        seed's structure.
    max_rotation
        Default segments: largest rotation of any body per segment, rad
        (`flexdyn.ked.resolution`).
    mode_cutoff
        Modal solver without ``n_modes``: keep the modes below this multiple of the fastest body
        rate (None: all).
    tolerance, check
        Self-check (`flexdyn.ked.selfcheck`): estimated error allowed, relative to the peak
        deviation; ``"error"`` fails the run above it, ``"warn"`` marks it unsuccessful, ``"off"``
        skips the check, ``"auto"``: error with the default segments, warn with given ones.
    reactions
        Recover the joint forces, drive torques and rigid cylinders' forces (rigid plus elastic
        inertia, `flexdyn.ked.reactions`).
    fields
        Recover the section forces: the ``stress_vm_max`` signals and the mesh fields
        (``result.fields``, for ``--vtk``/``--animate``).
    state_file
        Start from the elastic state and velocity in this CSV (`flexdyn.ked.given_state`;
        docs/model-format.md) instead of ``initial_state``; None: the case's ``state_file``, if any.
    """

    flexible: str | tuple[str, ...] = "all"
    solver: str = "modal"
    initial_state: Literal["static", "undeformed"] = "static"
    n_segments: int | None = None
    split: Literal["quasi-static", "none"] = "quasi-static"
    load: Literal["linear", "constant"] = "linear"
    hold: Literal["midpoint", "start"] = "midpoint"
    frequencies: Literal["drifting", "held"] = "held"
    switches: Literal["sudden", "corrected"] = "corrected"
    n_frequencies: int = 6
    damping_ratio: float | None = None
    rayleigh_alpha: float | None = None
    rayleigh_beta: float | None = None
    cylinder_damping: float | None = None
    n_modes: int | None = None
    static_correction: bool = False
    substeps: int | None = None
    frame: Literal["co-rotated", "global"] = "co-rotated"
    geometric: bool = True
    centrifugal: bool = True
    max_rotation: float = MAX_ROTATION
    mode_cutoff: float | None = MODE_CUTOFF
    tolerance: float = DEFAULT_TOLERANCE
    check: Literal["auto", "error", "warn", "off"] = "auto"
    reactions: bool = True
    fields: bool = True
    state_file: str | None = None

    def __post_init__(self) -> None:
        check_flexible("ked", self)
        check_choice("ked", "solver", self.solver, SOLVERS)
        check_choice("ked", "initial_state", self.initial_state, ("static", "undeformed"))
        check_choice("ked", "split", self.split, ("quasi-static", "none"))
        check_choice("ked", "load", self.load, ("linear", "constant"))
        check_choice("ked", "hold", self.hold, ("midpoint", "start"))
        check_choice("ked", "frequencies", self.frequencies, ("drifting", "held"))
        check_choice("ked", "switches", self.switches, ("sudden", "corrected"))
        check_number("ked", "n_segments", self.n_segments, "segments", minimum=1, integer=True, optional=True)
        check_number("ked", "n_frequencies", self.n_frequencies, "frequencies", minimum=0, maximum=6, integer=True)
        check_number("ked", "damping_ratio", self.damping_ratio, "(ratio)", minimum=0.0, optional=True)
        check_number("ked", "rayleigh_alpha", self.rayleigh_alpha, "1/s", minimum=0.0, optional=True)
        check_number("ked", "rayleigh_beta", self.rayleigh_beta, "s", minimum=0.0, optional=True)
        check_number("ked", "cylinder_damping", self.cylinder_damping, "N s/m", minimum=0.0, optional=True)
        if self.damping_ratio is not None and self.damping_ratio >= 1.0:
            raise ModelError(f"ked: option damping_ratio = {self.damping_ratio!r} must lie in [0, 1) (under-critical)")
        check_number("ked", "n_modes", self.n_modes, "modes", minimum=1, integer=True, optional=True)
        check_number("ked", "substeps", self.substeps, "steps per segment", minimum=1, integer=True, optional=True)
        if not isinstance(self.static_correction, bool):
            raise ModelError(f"ked: option static_correction = {self.static_correction!r} must be true or false")
        if self.solver != "modal" and (self.n_modes is not None or self.static_correction):
            raise ModelError(f"ked: options n_modes and static_correction apply to the modal solver, not {self.solver!r}")
        if self.solver != "newmark" and self.substeps is not None:
            raise ModelError(f"ked: option substeps = {self.substeps!r} applies to the newmark solver, not {self.solver!r}")

        check_choice("ked", "frame", self.frame, ("co-rotated", "global"))
        check_choice("ked", "check", self.check, ("auto", "error", "warn", "off"))
        if self.state_file is not None and not isinstance(self.state_file, (str, os.PathLike)):
            raise ModelError(f"ked: option state_file = {self.state_file!r} must be a path")
        for flag in ("geometric", "centrifugal", "reactions", "fields"):
            if not isinstance(getattr(self, flag), bool):
                raise ModelError(f"ked: option {flag} = {getattr(self, flag)!r} must be true or false")
        check_number("ked", "max_rotation", self.max_rotation, "rad", minimum=1e-6)
        check_number("ked", "mode_cutoff", self.mode_cutoff, "(multiple of the fastest body rate)", minimum=1.0, optional=True)
        check_number("ked", "tolerance", self.tolerance, "(relative to the peak deviation)", minimum=1e-9)
        if self.tolerance >= 1.0:
            raise ModelError(f"ked: option tolerance = {self.tolerance!r} must lie in (0, 1) (relative to the peak deviation)")

    def solver_options(self) -> dict[str, Any]:
        """Keywords of the chosen integrator (`flexdyn.ked.integrate.SOLVERS`)."""
        out: dict[str, Any] = {}
        if self.solver == "newmark":
            out["substeps"] = int(self.substeps or NEWMARK_SUBSTEPS)
        if self.n_modes is not None:
            out["n_modes"] = int(self.n_modes)
        if self.static_correction:
            out["static_correction"] = True
        if self.solver == "modal" and self.switches != "sudden":
            out["switches"] = self.switches
        return out

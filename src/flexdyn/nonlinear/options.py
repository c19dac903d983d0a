"""Options of the nonlinear method (`flexdyn.simulate(model, method="nonlinear", **options)`).

The one place of the generalized-alpha integrators' settings and their defaults, for 2D and 3D
models, planar mechanisms, serial arms and ``[system]`` files alike. Options left at None take the
model file's value (``rho_inf``, ``dt``, the start state), else the default documented here.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Mapping
from typing import Any

from flexdyn.errors import ModelError
from flexdyn.options import check_choice, check_flexible, check_number, options_from

__all__ = ["NonlinearOptions", "DEFAULT_RHO_INF", "INITIAL_STATES"]

#: generalized-alpha spectral radius at infinity: damps the stiff axial and shear modes and
#: leaves the low bending modes essentially undamped
DEFAULT_RHO_INF = 0.9

#: ``static``: at rest in static equilibrium under gravity and the loads at the start (the
#: default of planar mechanisms, as in KED, and of serial arms); ``quasi-static``: planar
#: mechanisms, equilibrium also with the inertia forces of the rigid motion at the start;
#: ``undeformed``: the reference pose at rest
INITIAL_STATES = ("quasi-static", "static", "undeformed")
LAMBDA_TOL_3D = 1e-4  # the 3D Newton's multiplier test (relative); the 2D Newton has none


@dataclass(frozen=True, slots=True, kw_only=True)
class NonlinearOptions:
    """Settings of a nonlinear run.

    Parameters
    ----------
    dt
        Nominal time step, s (None: the model's: a mechanism case's ``dt / substeps``, a
        ``[simulation]``/``[cases.NAME]`` table's ``dt``, a serial arm's ``[flexible]
        time_step``).
    substeps
        Planar mechanisms: nonlinear steps per output step of the case (when ``dt`` is None).
    rho_inf
        Spectral radius at infinite frequency, in [0, 1] (1: no numerical damping); None: the
        model file's, else `DEFAULT_RHO_INF`.
    initial_state
        One of `INITIAL_STATES`, None: the model kind's default (mechanisms ``static``, the
        same start as KED; serial arms their ``[flexible] start``; ``[system]`` files
        ``undeformed``).
    state_file
        ``[system]`` models (2D and 3D) and serial arms: a CSV of nodal displacements and
        velocities to start from (`flexdyn.model.state_file`; docs/model-format.md). Excludes
        ``initial_state``.
    flexible
        Planar mechanisms: flexible parts as in KED (``"all"``, ``"cylinders"``, ``"links"`` or
        names); the others are rigid.
    damping_ratio, rayleigh_alpha, rayleigh_beta, cylinder_damping
        Planar mechanisms: the damping of `flexdyn.model.damping`, as KED reads it: modal ratio
        (1, in [0, 1); applied as stiffness-proportional damping matched at the first mode at
        the start), Rayleigh ``alpha`` (1/s) and ``beta`` (s), a dashpot on every flexible
        cylinder (N s/m). None: the mechanism file's ``[damping]`` (else none).
    newton_tol
        Newton stops when every DOF increment is below ``newton_tol`` times its scale (the
        longest beam for translations, 1 rad for rotations).
    lambda_tol
        3D engine: ... and every multiplier increment below ``lambda_tol`` times the largest
        (None: `LAMBDA_TOL_3D`; a 2D model refuses any value, the default's too: its Newton has
        no such test).
    max_iterations
        Newton iterations per step before the step is halved (None: 12 in 2D, 20 in 3D, where
        the rotation updates converge more slowly at the first step of a halving).
    max_halvings
        Step halvings before a `SolverError`.
    reuse_steps
        Steps a factorised iteration matrix is kept for (1: refresh every step); 2D and 3D.
    output_every
        Record every n-th step (None: the model file's ``output_every``, or 1; mechanisms
        record their case's grid).
    """

    dt: float | None = None
    substeps: int = 10
    rho_inf: float | None = None
    initial_state: str | None = None
    state_file: str | None = None
    flexible: str | tuple[str, ...] = "all"
    damping_ratio: float | None = None
    rayleigh_alpha: float | None = None
    rayleigh_beta: float | None = None
    cylinder_damping: float | None = None
    newton_tol: float = 1e-8
    lambda_tol: float | None = None
    max_iterations: int | None = None
    max_halvings: int = 8
    reuse_steps: int = 4
    output_every: int | None = None

    def __post_init__(self) -> None:
        check_number("nonlinear", "dt", self.dt, "s", minimum=0.0, strict_minimum=True, optional=True)
        check_number("nonlinear", "substeps", self.substeps, "steps per output step", minimum=1, integer=True)
        check_number("nonlinear", "rho_inf", self.rho_inf, "(spectral radius)", minimum=0.0, maximum=1.0, optional=True)
        check_choice("nonlinear", "initial_state", self.initial_state, INITIAL_STATES, optional=True)
        if self.state_file is not None and self.initial_state is not None:
            raise ModelError(f"nonlinear: give initial_state ({self.initial_state!r}) or state_file "
                             f"({self.state_file!r}), not both")
        check_flexible("nonlinear", self)
        check_number("nonlinear", "damping_ratio", self.damping_ratio, "(ratio)", minimum=0.0, optional=True)
        check_number("nonlinear", "rayleigh_alpha", self.rayleigh_alpha, "1/s", minimum=0.0, optional=True)
        check_number("nonlinear", "rayleigh_beta", self.rayleigh_beta, "s", minimum=0.0, optional=True)
        check_number("nonlinear", "cylinder_damping", self.cylinder_damping, "N s/m", minimum=0.0, optional=True)
        if self.damping_ratio is not None and self.damping_ratio >= 1.0:
            raise ModelError(f"nonlinear: option damping_ratio = {self.damping_ratio!r} must lie in [0, 1) "
                             "(under-critical)")
        check_number("nonlinear", "newton_tol", self.newton_tol, "(relative)", minimum=0.0, strict_minimum=True)
        check_number("nonlinear", "lambda_tol", self.lambda_tol, "(relative)", minimum=0.0, strict_minimum=True,
                     optional=True)
        check_number("nonlinear", "max_iterations", self.max_iterations, "iterations", minimum=1, integer=True,
                     optional=True)
        check_number("nonlinear", "max_halvings", self.max_halvings, "halvings", minimum=0, integer=True)
        check_number("nonlinear", "reuse_steps", self.reuse_steps, "steps", minimum=1, integer=True)
        check_number("nonlinear", "output_every", self.output_every, "steps", minimum=1, integer=True, optional=True)

    @classmethod
    def of(cls, options: NonlinearOptions | None = None, given: Mapping[str, Any] | None = None) -> NonlinearOptions:
        """``options`` (default `NonlinearOptions()`) with the keyword options ``given`` applied,
        checked (an unknown keyword gets "did you mean")."""
        return options_from(cls, dict(given or {}), method="nonlinear", base=options)

    def rho(self, model_value: float | None = None) -> float:
        """The spectral radius: this option, else the model file's, else `DEFAULT_RHO_INF`."""
        if self.rho_inf is not None:
            return float(self.rho_inf)
        return DEFAULT_RHO_INF if model_value is None else float(model_value)

    def start(self, allowed: tuple[str, ...], default: str, what: str) -> str:
        """The initial state for a model kind that knows ``allowed`` states (``default`` if unset;
        ``"given"`` with a ``state_file``, for the kinds that allow it)."""
        if self.state_file is not None:
            if "given" not in allowed:
                raise ModelError(f"nonlinear: option state_file = {self.state_file!r} does not apply to {what}; "
                                 "state files start [system] models (2D and 3D) and serial arms")
            return "given"
        if self.initial_state is None:
            return default
        if self.initial_state not in allowed:
            raise ModelError(f"nonlinear: option initial_state = {self.initial_state!r} does not apply to {what}; "
                             f"use one of {', '.join(map(repr, allowed))}")
        return self.initial_state

    def integrator_arguments(self, dim: int) -> dict[str, Any]:
        """Newton and step-control keywords of the 2D (`simulate_problem`) or 3D
        (`integrate_system`) integrator."""
        out: dict[str, Any] = {
            "newton_tol": self.newton_tol,
            "max_iterations": self.max_iterations if self.max_iterations is not None else (12 if dim == 2 else 20),
            "max_halvings": self.max_halvings,
        }
        out["reuse_steps"] = self.reuse_steps  # both integrators reuse the factorised matrix alike
        if dim == 3:
            out["lambda_tol"] = LAMBDA_TOL_3D if self.lambda_tol is None else self.lambda_tol
        elif self.lambda_tol is not None:
            # the 2D Newton stops on the DOF increments alone; a tolerance it cannot honour is refused
            raise ModelError(f"nonlinear: option lambda_tol = {self.lambda_tol!r} (relative) applies to 3D models "
                             "only (the 2D engine converges on the DOF increments, newton_tol); leave it unset "
                             "for planar mechanisms and 2D [system] models")
        return out

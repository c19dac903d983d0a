"""One entry point for the KED integrators: `integrate`, with a registry of solvers by name."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError
from flexdyn.ked.base import Hold, KedResponse, KedSolver, LoadRule, ProgressCallback
from flexdyn.ked.linalg import static_solver
from flexdyn.ked.modal import ModalDuhamel
from flexdyn.ked.newmark import Newmark
from flexdyn.ked.system import KedSystem

FloatArray = NDArray[np.float64]
InitialState = Literal["static", "undeformed"]

#: solver name -> class; add a subclass of `KedSolver` here to offer a new integrator
SOLVERS: dict[str, type[KedSolver]] = {ModalDuhamel.name: ModalDuhamel, Newmark.name: Newmark}

__all__ = ["integrate", "initial_state", "SOLVERS"]


def initial_state(system: KedSystem, t0: float, kind: InitialState) -> tuple[FloatArray, FloatArray]:
    """Initial elastic state at ``t0`` (s).

    ``"static"``: static equilibrium under the load at ``t0``, ``z0 = K(t0)^-1 P(t0)``, at rest
    (the physical start of a machine holding its load). ``"undeformed"``: ``z0 = 0`` at rest (what
    a naive model does: the load is then suddenly applied to the springs and they ring).
    """
    n = int(system.n_dof)
    if kind == "undeformed":
        return np.zeros(n), np.zeros(n)
    if kind == "static":
        mats = system.matrices(t0)
        solve = static_solver(mats, where=mats.label or f"t = {t0:.6g} s")
        return solve(mats.P), np.zeros(n)
    raise ModelError(f"KED: initial state {kind!r} must be 'static' or 'undeformed' (or arrays z0, zdot0)")


def integrate(
    system: KedSystem,
    times: ArrayLike,
    z0: ArrayLike | InitialState = "static",
    zdot0: ArrayLike | None = None,
    *,
    solver: str = "modal",
    t_eval: ArrayLike | None = None,
    hold: Hold = "start",
    load: LoadRule = "constant",
    progress: ProgressCallback | None = None,
    rows: ArrayLike | None = None,
    **options: Any,
) -> KedResponse:
    """Integrate ``M(t_k) z'' + C z' + K(t_k) z = P(t_k)`` over the segments ``times``.

    Parameters
    ----------
    system
        A `flexdyn.ked.system.KedSystem` (``n_dof`` and ``matrices(t)``).
    times
        Segment boundaries ``t_0 < t_1 < ... < t_N``, s. The system is held constant on each
        segment, sampled at its start (``hold="start"``, the seed's method) or its midpoint
        (``hold="midpoint"``, second-order in the segment length for smoothly varying systems).
    z0, zdot0
        Initial elastic displacement (m, rad) and velocity, (n_dof,); or ``z0 = "static"``
        (default: static equilibrium at ``t_0``) or ``"undeformed"``, both at rest.
    solver
        ``"modal"`` (`flexdyn.ked.modal.ModalDuhamel`) or ``"newmark"``
        (`flexdyn.ked.newmark.Newmark`).
    load
        ``"constant"``: the load is held like the matrices (the seed's method; a load that rises
        in steps kicks every mode a little at each step). ``"linear"``: the load varies linearly
        between its values at the segment ends (first-order hold, integrated exactly: a ramp
        is then reproduced without spurious vibration). The matrices are held either way.
    t_eval
        Output times, s, sorted, inside ``[t_0, t_N]``; default: the segment boundaries. The
        modal solver evaluates its exact in-segment solution there.
    progress
        Called as ``progress(done, total)`` after each segment.
    rows
        Increasing DOF indices: return only their displacements (``z`` (n_t, len(rows)), no
        velocities or accelerations: what a self-check needs), and the full state at the last
        output time (`KedResponse.end`) either way.
    **options
        Solver options: modal ``n_modes``, ``damping_ratio``, ``static_correction``; newmark
        ``substeps``, ``beta``, ``gamma``, ``damping_ratio``, ``n_frequencies``. Unknown options
        raise TypeError.

    Returns
    -------
    KedResponse
    """
    try:
        cls = SOLVERS[solver]
    except KeyError:
        raise ModelError(f"KED: unknown solver {solver!r}; known: {', '.join(SOLVERS)}") from None
    integrator = cls(**options)
    t = np.asarray(times, dtype=float)
    if isinstance(z0, str):
        if zdot0 is not None:
            raise ModelError(f"KED: zdot0 given together with initial state {z0!r}; give arrays for both instead")
        z_init, v_init = initial_state(system, float(t[0]), z0)  # type: ignore[arg-type]
    else:
        z_init = np.asarray(z0, dtype=float)
        v_init = np.zeros_like(z_init) if zdot0 is None else np.asarray(zdot0, dtype=float)
    return integrator.solve(system, t, z_init, v_init, t_eval=t_eval, hold=hold, load=load, progress=progress, rows=rows)

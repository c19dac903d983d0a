"""What the Exudyn benchmarks share: Exudyn's solver settings for a like-with-like run, and the
(wall, CPU) timer used for both codes."""

from __future__ import annotations

import time
from typing import Any, Callable


def exudyn_settings(exu: Any, *, t_end: float, dt: float, rho_inf: float, modified_newton: bool,
                    abs_tol: float, sparse: bool = False) -> Any:
    """Generalized-alpha settings matching flexdyn's (same step, spectral radius and Newton
    variant); nothing written to disk, sensors sampled every step. ``abs_tol``: an absolute
    residual floor (Exudyn's relative test never passes on a round-off residual at rest)."""
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = int(round(t_end / dt))
    ss.timeIntegration.endTime = t_end
    ss.timeIntegration.generalizedAlpha.spectralRadius = rho_inf
    ss.timeIntegration.newton.useModifiedNewton = modified_newton
    ss.timeIntegration.newton.absoluteTolerance = abs_tol
    ss.timeIntegration.verboseMode = 0
    ss.show.computationTime = False
    ss.show.statistics = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = dt
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse if sparse else exu.LinearSolverType.EXUdense
    return ss


def timed(fn: Callable[[], Any]) -> tuple[tuple[float, float], Any]:
    """(wall, CPU) seconds and the result; both codes run in this process, single-threaded."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return (time.perf_counter() - t0, time.process_time() - c0), out

"""The template every KED integrator follows, and the one response type they return.

An integrator (scipy.integrate style) is a subclass of `KedSolver` that carries its
coefficients as data and implements two hooks:

``_start(mats, z0, zdot0)``
    take the initial state under the first segment's matrices;
``_segment(k, mats, dt, taus)``
    advance the state over segment ``k`` of length ``dt`` under ``mats`` and return the
    displacement, velocity and acceleration at the offsets ``taus`` (s, ``0 <= tau <= dt``) into
    the segment, each of shape (len(taus), n_dof).

`KedSolver.solve` loops over the segments, samples the system at the hold time of each segment
(its start, as the seed does, or its midpoint), and writes the samples into a `KedResponse`.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError, SolverError
from flexdyn.ked.system import KedSystem, SegmentMatrices
from flexdyn.ked.threads import single_blas_thread
from flexdyn.results import SolverStats

FloatArray = NDArray[np.float64]
Hold = Literal["start", "midpoint"]
LoadRule = Literal["constant", "linear"]
ProgressCallback = Callable[[int, int], None]

__all__ = ["KedResponse", "KedSolver", "Hold", "LoadRule"]

#: systems up to this many DOFs run their dense linear algebra on one BLAS thread
SINGLE_THREAD_LIMIT = 1000


@dataclass(frozen=True, slots=True, kw_only=True)
class KedResponse:
    """Elastic response of a KED integration.

    Attributes
    ----------
    solver
        Name of the integrator (``"modal"``, ``"newmark"``).
    times
        Output times, s, shape (n_t,).
    z, zdot, zddot
        Elastic displacement (m, rad), velocity (m/s, rad/s) and acceleration (m/s^2, rad/s^2)
        at the output times, each (n_t, n_dof). Where only some DOFs were asked for (``rows``),
        ``z`` holds those columns (n_t, len(rows)) and ``zdot``, ``zddot`` are empty (n_t, 0).
    segment_times
        Segment boundaries, s, shape (n_seg + 1,).
    omega
        Natural angular frequencies of each segment's frozen structure, rad/s, shape
        (n_seg, n_freq); ``n_freq`` is the number of modes kept by the modal solver, the
        ``n_frequencies`` requested from the others (0: none computed).
    stats
        Counters: ``steps`` (time steps taken: segments for the modal solver, sub-steps for
        Newmark), ``eigensolves``, ``factorizations``, wall time.
    options
        The solver options used.
    end
        The full displacement and velocity (n_dof,) at the last output time: where a following
        integration starts.
    rows
        The DOFs ``z`` holds, or None for all of them.
    """

    solver: str
    times: FloatArray
    z: FloatArray
    zdot: FloatArray
    zddot: FloatArray
    segment_times: FloatArray
    omega: FloatArray
    stats: SolverStats
    options: dict[str, Any] = field(default_factory=dict)
    end: tuple[FloatArray, FloatArray] = (np.zeros(0), np.zeros(0))
    rows: NDArray[np.int64] | None = None

    @property
    def frequencies_hz(self) -> FloatArray:
        """Natural frequencies per segment, Hz, (n_seg, n_freq)."""
        return self.omega / (2.0 * np.pi)

    @property
    def n_dof(self) -> int:
        return int(self.z.shape[1] if self.rows is None else self.end[0].shape[0])


def _check_times(times: ArrayLike) -> FloatArray:
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) < 2:
        raise ModelError(f"KED: segment times must be a 1-D array of at least 2 values (s), got shape {t.shape}")
    if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise ModelError("KED: segment times must be finite and strictly increasing (s)")
    return t


def _check_rows(rows: ArrayLike, n: int) -> NDArray[np.int64]:
    picked = np.asarray(rows)
    if picked.ndim != 1 or not np.issubdtype(picked.dtype, np.integer) or np.any(picked < 0) or np.any(picked >= n) \
            or np.any(np.diff(picked) <= 0):
        raise ModelError(f"KED: rows must be increasing DOF indices in [0, {n}), got {np.asarray(rows).tolist()!r}")
    return np.ascontiguousarray(picked, dtype=np.int64)


class KedSolver:
    """Base class of the KED integrators. Subclasses set `name` and the two hooks."""

    name: ClassVar[str] = ""
    #: option name -> default value; unknown options raise TypeError
    option_defaults: ClassVar[dict[str, Any]] = {}

    def __init__(self, **options: Any) -> None:
        unknown = sorted(set(options) - set(self.option_defaults))
        if unknown:
            raise TypeError(
                f"KED solver '{self.name}': unknown option(s) {', '.join(unknown)}; "
                f"known: {', '.join(sorted(self.option_defaults)) or 'none'}"
            )
        self.options: dict[str, Any] = {**self.option_defaults, **options}
        self.stats = SolverStats()
        self.n_dof = 0
        self.n_freq = 0
        self._t_now = 0.0
        #: the full displacement and velocity at the last output time (`KedResponse.end`)
        self._end: tuple[FloatArray, FloatArray] = (np.zeros(0), np.zeros(0))

    def _time_of(self) -> float:
        """Start time of the segment being integrated, s (for error messages)."""
        return self._t_now

    def diagnostics(self) -> dict[str, Any]:
        """Extra numbers of the integration for the response's options (energy ledger...)."""
        return {}

    # -- hooks ---------------------------------------------------------------------------------
    def _start(self, mats: SegmentMatrices, z0: FloatArray, zdot0: FloatArray) -> None:
        raise NotImplementedError

    def _segment(
        self, k: int, mats: SegmentMatrices, dt: float, taus: FloatArray, P_end: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Return (z, zdot, zddot) at ``taus`` and the segment's omega (n_freq,).

        ``P_end`` is ``None`` for a load held constant at ``mats.P``; otherwise the load varies
        linearly from ``mats.P`` at the segment start to ``P_end`` at its end.
        """
        raise NotImplementedError

    # -- template ------------------------------------------------------------------------------
    def solve(
        self,
        system: KedSystem,
        times: ArrayLike,
        z0: ArrayLike,
        zdot0: ArrayLike,
        *,
        t_eval: ArrayLike | None = None,
        hold: Hold = "start",
        load: LoadRule = "constant",
        progress: ProgressCallback | None = None,
        rows: ArrayLike | None = None,
    ) -> KedResponse:
        """Integrate ``system`` over the segments ``times`` from ``z0``, ``zdot0`` (see
        `flexdyn.ked.integrate.integrate`); ``rows``: the DOFs whose displacements to return (no
        velocities and accelerations then; the full state at the last output time always)."""
        start_clock = _time.perf_counter()
        seg_t = _check_times(times)
        n_seg = len(seg_t) - 1
        if hold not in ("start", "midpoint"):
            raise ModelError(f"KED: hold = {hold!r} must be 'start' or 'midpoint'")
        if load not in ("constant", "linear"):
            raise ModelError(f"KED: load = {load!r} must be 'constant' or 'linear'")
        out_t = seg_t.copy() if t_eval is None else np.asarray(t_eval, dtype=float)
        if out_t.ndim != 1 or len(out_t) == 0:
            raise ModelError("KED: t_eval must be a non-empty 1-D array (s)")
        if np.any(np.diff(out_t) < 0) or out_t[0] < seg_t[0] or out_t[-1] > seg_t[-1]:
            raise ModelError(
                f"KED: t_eval must be sorted and lie in [{seg_t[0]:.6g}, {seg_t[-1]:.6g}] s, "
                f"got [{out_t.min():.6g}, {out_t.max():.6g}] s"
            )
        n = int(system.n_dof)
        self.n_dof = n
        z_init = np.asarray(z0, dtype=float).reshape(-1)
        v_init = np.asarray(zdot0, dtype=float).reshape(-1)
        if z_init.shape != (n,) or v_init.shape != (n,):
            raise ModelError(f"KED: z0 and zdot0 must have shape ({n},), got {z_init.shape} and {v_init.shape}")
        self._initial = (z_init, v_init)
        picked = None if rows is None else _check_rows(rows, n)
        seg_of_sample = np.clip(np.searchsorted(seg_t, out_t, side="right") - 1, 0, n_seg - 1)
        bounds = np.searchsorted(seg_of_sample, np.arange(n_seg + 1), side="left")

        Z = np.empty((len(out_t), n if picked is None else len(picked)))
        V = np.empty((len(out_t), n if picked is None else 0))
        A = np.empty_like(V)
        omegas: list[FloatArray] = []
        with single_blas_thread(n <= SINGLE_THREAD_LIMIT):
            self._loop(system, seg_t, out_t, bounds, hold, load, progress, Z, V, A, omegas, picked)
        end = (np.asarray(self._end[0], dtype=float), np.asarray(self._end[1], dtype=float))
        bad_rows = ~np.all(np.isfinite(Z), axis=1) | ~np.all(np.isfinite(V), axis=1)
        if bad_rows.any() or not np.all(np.isfinite(end)):
            bad = int(np.argmax(bad_rows)) if bad_rows.any() else len(out_t) - 1  # else: the end state
            raise SolverError(f"KED solver '{self.name}' produced non-finite values", time=float(out_t[bad]))
        self.stats.wall_time_s = _time.perf_counter() - start_clock
        omega_arr = np.vstack(omegas) if self.n_freq else np.zeros((n_seg, 0))
        return KedResponse(
            solver=self.name,
            times=out_t,
            z=Z,
            zdot=V,
            zddot=A,
            segment_times=seg_t,
            omega=omega_arr,
            stats=self.stats,
            options={**self.options, "hold": hold, "load": load, **self.diagnostics()},
            end=end,
            rows=picked,
        )

    def _held_segments(self, system: KedSystem, seg_t: FloatArray, hold: Hold, load: LoadRule
                       ) -> Iterator[tuple[int, float, float, SegmentMatrices, FloatArray | None]]:
        """Each segment's ``(k, t_a, t_b, mats, P_end)``: the matrices held on it (at its start or
        middle) with the load at its start, and (``load="linear"``) the load at its end."""
        n = self.n_dof
        next_mats: SegmentMatrices | None = None
        for k in range(len(seg_t) - 1):
            t_a, t_b = float(seg_t[k]), float(seg_t[k + 1])
            P_end: FloatArray | None = None
            if load == "linear":
                # matrices held at the hold time, load linear between its values at the ends
                start_mats = next_mats if next_mats is not None else system.matrices(t_a)
                next_mats = system.matrices(t_b)
                P_end = next_mats.P
                held = start_mats if hold == "start" else system.matrices(0.5 * (t_a + t_b))
                # the held structure with the start's load: both already checked
                mats = SegmentMatrices.unchecked(M=held.M, K=held.K, P=start_mats.P, T=held.T, modes=held.modes,
                                                 label=held.label, damping=held.damping, omega_ends=held.omega_ends)
            else:
                mats = system.matrices(t_a if hold == "start" else 0.5 * (t_a + t_b))
            if mats.n_dof != n:
                raise SolverError(
                    f"system returned {mats.n_dof} DOFs for segment {k}, expected {n}: the DOF count "
                    "must stay constant along the motion",
                    time=t_a if hold == "start" else 0.5 * (t_a + t_b),
                    step=k,
                )
            yield k, t_a, t_b, mats, P_end

    def _loop(
        self,
        system: KedSystem,
        seg_t: FloatArray,
        out_t: FloatArray,
        bounds: NDArray[np.intp],
        hold: Hold,
        load: LoadRule,
        progress: ProgressCallback | None,
        Z: FloatArray,
        V: FloatArray,
        A: FloatArray,
        omegas: list[FloatArray],
        rows: NDArray[np.int64] | None = None,
    ) -> None:
        self._step_segments(self._held_segments(system, seg_t, hold, load), len(seg_t) - 1, out_t, bounds, progress,
                            Z, V, A, omegas, rows)

    def _step_segments(self, segments: Iterable[tuple[int, float, float, SegmentMatrices, FloatArray | None]],
                       n_seg: int, out_t: FloatArray, bounds: NDArray[np.intp], progress: ProgressCallback | None,
                       Z: FloatArray, V: FloatArray, A: FloatArray, omegas: list[FloatArray],
                       rows: NDArray[np.int64] | None = None) -> None:
        """Advance segment by segment through the hooks, writing the samples into Z, V, A (only
        Z's ``rows`` where given) and the last sample's full state into ``self._end``."""
        z_init, v_init = self._initial
        last = len(out_t) - 1
        for k, t_a, t_b, mats, P_end in segments:
            self._t_now = t_a
            if k == 0:
                self._start(mats, z_init, v_init)
            lo, hi = int(bounds[k]), int(bounds[k + 1])
            taus = out_t[lo:hi] - t_a
            zs, vs, acc, omega = self._segment(k, mats, t_b - t_a, taus, P_end)
            if rows is None:
                Z[lo:hi], V[lo:hi], A[lo:hi] = zs, vs, acc
            else:
                Z[lo:hi] = zs[:, rows]
            if lo <= last < hi:
                self._end = (np.array(zs[last - lo]), np.array(vs[last - lo]))
            omegas.append(omega)
            if progress is not None:
                progress(k + 1, n_seg)

"""Modal superposition with piecewise-exact Duhamel steps (seed 000, DESIGN.md 3.5).

On a segment the structure is frozen: ``M z'' + C z' + K z = P`` with constant ``M``, ``K``,
``P`` and modal damping. With the mass-normalised modes ``phi_n`` (``phi^T M phi = I``,
``phi^T K phi = diag(omega^2)``) each modal coordinate ``eta_n`` obeys

    eta'' + 2 zeta omega eta' + omega^2 eta = p,        p = phi_n^T P,

whose solution after a time ``tau`` into the segment is exact for any ``omega tau``:

    eta(tau)  = e (c + zeta omega s) eta0 + e s eta0' + D p
    eta'(tau) = -omega^2 e s eta0 + e (c - zeta omega s) eta0' + e s p

with ``omega_d = omega sqrt(1 - zeta^2)``, ``e = exp(-zeta omega tau)``, ``c = cos(omega_d tau)``,
``s = sin(omega_d tau) / omega_d`` and ``D = (1 - e (c + zeta omega s)) / omega^2`` (the step
response). For ``zeta = 0`` this is the recursion of DESIGN.md 3.5 (the seed's Eq. 18, with its
velocity line corrected: ``eta0' cos - omega eta0 sin + (p/omega) sin``). ``s`` is evaluated as
``tau sinc(omega_d tau / pi)`` and ``D`` by its Taylor series when ``omega tau < 0.5``, so the
update stays exact to round-off as ``omega tau -> 0`` (very stiff or nearly free modes, tiny
segments), including ``omega = 0``.

At each segment start where the modes changed, the state is projected onto the new modes,
``eta0 = phi^T M q0`` and ``eta0' = phi^T M q0'``, and mapped back by ``q = phi eta``. With all
modes kept, ``phi phi^T M = I`` and the projection loses nothing: the solver then integrates the
piecewise-constant system exactly (to round-off). Where the matrices are unchanged, the modal
coordinates simply carry over.

Truncation and the static correction (mode-acceleration method)
---------------------------------------------------------------
Keeping the ``m`` lowest modes drops the others entirely. With ``static_correction=True`` the
dropped modes are instead taken to respond quasi-statically to the segment's load:

    q(t) = sum_{n <= m} phi_n eta_n(t) + (K^-1 - sum_{n <= m} phi_n phi_n^T / omega_n^2) P.

The added term is M-orthogonal to the kept modes, so the projection at the next segment start
discards it and it is rebuilt from the new load. It is exact for the static part of the dropped
modes (a slow load, gravity, the sag of a payload) and adds nothing to the velocity and the
acceleration; what remains missing is only the dropped modes' own vibration. It costs one
Cholesky factorisation of ``K`` per changed segment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError, SolverError
from flexdyn.ked.base import Hold, KedSolver, LoadRule, ProgressCallback
from flexdyn.ked.energy import EnergyLedger, modal_energy as _modal_energy
from flexdyn.ked.linalg import modes, static_solver
from flexdyn.ked.modal_run import MOMENT_SERIES, moment_series, run_segments
from flexdyn.ked.modal_samples import drifting_samples, modal_samples
from flexdyn.ked.system import KedSystem, Matrix, SegmentMatrices, same_segment_matrices

FloatArray = NDArray[np.float64]

__all__ = ["duhamel_coefficients", "ramp_coefficients", "ModalDuhamel"]

#: below this omega*tau the step response D is summed as a Taylor series
_SERIES_LIMIT = 0.5
_SERIES_TERMS = 20
#: largest change of a mode's frequency over a segment, relative to its middle value, for which
#: it drifts (`ModalDuhamel._drifting_frequencies`); above, it is held
DRIFT_LIMIT = 0.25


@dataclass(slots=True)
class _KernelState:
    """The modal state the compiled kernel carries from chunk to chunk (`modal_run.run_segments`)."""

    q: FloatArray
    v: FloatArray
    eta: FloatArray
    etadot: FloatArray
    phi: FloatArray
    omega: FloatArray
    carry: FloatArray


_TABLES: dict[tuple[bytes, tuple[int, ...], int], FloatArray] = {}


def _series_table(zeta: FloatArray, order: int) -> FloatArray:
    """Coefficients ``eps_j / (j + order)!`` of the series below, shape (terms, *zeta.shape)."""
    key = (zeta.tobytes(), zeta.shape, order)
    table = _TABLES.get(key)
    if table is None:
        rows = []
        eps_prev, eps = np.zeros_like(zeta), np.ones_like(zeta)
        for j in range(_SERIES_TERMS):
            rows.append(eps / math.factorial(j + order))
            eps_prev, eps = eps, -2.0 * zeta * eps - eps_prev
        table = np.array(rows)
        if len(_TABLES) > 64:
            _TABLES.clear()
        _TABLES[key] = table
    return table


def _series(omega: FloatArray, zeta: FloatArray, tau: FloatArray, order: int) -> FloatArray:
    """Repeated integrals of the impulse response by their Taylor series:
    ``order = 2``: ``D(tau) = tau^2 sum_j eps_j (omega tau)^j / (j+2)!`` (step response);
    ``order = 3``: ``E(tau) = tau^3 sum_j eps_j (omega tau)^j / (j+3)!`` (ramp response), with
    ``eps_0 = 1, eps_1 = -2 zeta, eps_{j+2} = -2 zeta eps_{j+1} - eps_j`` (the scaled derivatives
    of the impulse response at 0). ``|eps_j| <= j + 1`` for ``zeta <= 1``, so 20 terms at
    ``omega tau < 0.5`` leave a remainder below 1e-20 relative. Evaluated by Horner's rule;
    all inputs have the same shape."""
    x = omega * tau
    flat_z = zeta.reshape(-1)
    uniform = bool(np.all(flat_z == flat_z[0])) if flat_z.size else True
    table = _series_table(flat_z[:1] if uniform else zeta, order)
    total = np.broadcast_to(table[-1], x.shape).copy()
    for j in range(_SERIES_TERMS - 2, -1, -1):
        total = total * x + table[j]
    return tau**order * total


def _transition(
    omega: FloatArray, zeta: FloatArray, tau: FloatArray, ramp: bool
) -> tuple[FloatArray, ...]:
    """Coefficients of `duhamel_coefficients` plus, if ``ramp``, the ramp response E."""
    wd = omega * np.sqrt(1.0 - zeta * zeta)
    e = np.exp(-zeta * omega * tau)
    c = np.cos(wd * tau)
    s = tau * np.sinc(wd * tau / np.pi)
    h = e * s  # impulse response
    a_zz = e * (c + zeta * omega * s)
    a_vv = e * (c - zeta * omega * s)
    w2 = omega * omega
    a_vz = -w2 * h
    at_start = tau == 0.0
    small = (omega * tau < _SERIES_LIMIT) & ~at_start
    any_small = bool(np.any(small))
    with np.errstate(divide="ignore", invalid="ignore"):
        d = (1.0 - a_zz) / w2
        d[at_start] = 0.0
        if any_small:
            d[small] = _series(omega[small], zeta[small], tau[small], 2)
        if not ramp:
            return a_zz, h, d, a_vz, a_vv, h
        e_r = (tau - h - 2.0 * zeta * omega * d) / w2
        e_r[at_start] = 0.0
        if any_small:
            e_r[small] = _series(omega[small], zeta[small], tau[small], 3)
    return a_zz, h, d, a_vz, a_vv, h, e_r


def _moment(x: FloatArray) -> FloatArray:
    """``integral_{-1/2}^{1/2} u sin(x u) du = 2 (sin(x/2) - (x/2) cos(x/2)) / x^2`` (odd in x),
    by its Taylor series where ``|x| / 2`` is below `flexdyn.ked.modal_run.MOMENT_SERIES` (the
    compiled path's formula: the closed form's cancellation would cost digits there)."""
    y = 0.5 * np.asarray(x, dtype=float)
    out = np.empty_like(y)
    small = np.abs(y) < MOMENT_SERIES
    ys = y[~small]
    out[~small] = (np.sin(ys) - ys * np.cos(ys)) / (2.0 * ys * ys)
    out[small] = moment_series(y[small])
    return out


def duhamel_coefficients(omega: ArrayLike, zeta: ArrayLike, tau: ArrayLike) -> tuple[FloatArray, ...]:
    """Exact transition coefficients of ``eta'' + 2 zeta omega eta' + omega^2 eta = p``.

    Parameters
    ----------
    omega
        Natural angular frequency, rad/s, ``>= 0``.
    zeta
        Damping ratio, ``0 <= zeta < 1``.
    tau
        Time into the segment, s, ``>= 0``.
    All three broadcast against each other.

    Returns
    -------
    a_zz, a_zv, a_zp, a_vz, a_vv, a_vp
        ``eta(tau) = a_zz eta0 + a_zv eta0' + a_zp p`` and
        ``eta'(tau) = a_vz eta0 + a_vv eta0' + a_vp p``: ``a_zv = a_vp`` is the impulse response
        (s), ``a_zp`` the step response (s^2), ``a_vz`` in 1/s^2... as the units imply.
    """
    w, zt, t = _prepare(omega, zeta, tau)
    return tuple(c.reshape(w.shape) for c in _transition(w.reshape(-1), zt.reshape(-1), t.reshape(-1), ramp=False))


def ramp_coefficients(omega: ArrayLike, zeta: ArrayLike, tau: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Response to a modal load rising as ``r tau`` from zero, from rest.

    Returns ``(E, D)`` with ``eta(tau) = E r`` and ``eta'(tau) = D r``, where
    ``E = (tau - h - 2 zeta omega D) / omega^2`` (``h`` the impulse response, ``D`` the step
    response of `duhamel_coefficients`), summed as a series for ``omega tau < 0.5``.
    """
    w, zt, t = _prepare(omega, zeta, tau)
    out = _transition(w.reshape(-1), zt.reshape(-1), t.reshape(-1), ramp=True)
    return out[6].reshape(w.shape), out[2].reshape(w.shape)


def _prepare(omega: ArrayLike, zeta: ArrayLike, tau: ArrayLike) -> list[FloatArray]:
    arrays = np.broadcast_arrays(np.asarray(omega, float), np.asarray(zeta, float), np.asarray(tau, float))
    return [np.array(a, dtype=float) for a in arrays]


class ModalDuhamel(KedSolver):
    """Modal superposition, piecewise-exact per segment (see the module docstring).

    Options
    -------
    n_modes : int or None
        Modes kept (the lowest); ``None`` keeps all.
    damping_ratio : float or (n_modes,) array
        Modal damping ratio zeta, ``0 <= zeta < 1``.
    static_correction : bool
        Add the quasi-static response of the dropped modes (mode-acceleration method).
    energy_scale : float
        J, an energy the structure may hold without booked work (divergence watch,
        `flexdyn.ked.energy`).
    """

    name: ClassVar[str] = "modal"
    option_defaults: ClassVar[dict[str, Any]] = {"n_modes": None, "damping_ratio": 0.0, "static_correction": False, "energy_scale": 0.0,
                                                 "switches": "sudden"}

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        n_modes = self.options["n_modes"]
        if n_modes is not None and (not isinstance(n_modes, (int, np.integer)) or n_modes < 1):
            raise ModelError(f"KED modal solver: n_modes = {n_modes!r} must be a positive integer or None")
        zeta = np.atleast_1d(np.asarray(self.options["damping_ratio"], dtype=float))
        if not np.all((zeta >= 0.0) & (zeta < 1.0)):
            raise ModelError(f"KED modal solver: damping_ratio = {self.options['damping_ratio']!r} must lie in [0, 1)")
        self._zeta_in = zeta
        self._M: Matrix | None = None
        self._K: Matrix | None = None
        self._T: Matrix | None = None
        self._omega: FloatArray = np.zeros(0)
        self._phi: FloatArray = np.zeros((0, 0))
        self._Mphi: FloatArray = np.zeros((0, 0))
        self._omega_end: FloatArray = np.zeros(0)
        self._dt_last = 0.0
        self._G: FloatArray | None = None

    def _start(self, mats: SegmentMatrices, z0: FloatArray, zdot0: FloatArray) -> None:
        n = mats.n_dof
        r = mats.n_reduced
        m = r if self.options["n_modes"] is None else int(self.options["n_modes"])
        if m > r:
            raise ModelError(f"KED modal solver: n_modes = {m} exceeds the {r} independent DOFs of the system")
        if self._zeta_in.size not in (1, m):
            raise ModelError(f"KED modal solver: damping_ratio has {self._zeta_in.size} values for {m} modes")
        self.n_freq = m
        self._zeta = np.broadcast_to(self._zeta_in, (m,)).copy()
        self._q = z0.copy()
        self._v = zdot0.copy()
        self._eta: FloatArray | None = None
        self._etadot: FloatArray | None = None
        self._corr = np.zeros(n)
        self._corr_rate = np.zeros(n)
        self.energy = EnergyLedger(time_of=self._time_of, scale=float(self.options["energy_scale"]))

    def _segment(
        self, k: int, mats: SegmentMatrices, dt: float, taus: FloatArray, P_end: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        changed = self._M is None or not same_segment_matrices(mats, self._M, self._K, self._T)
        energy_before: float | None = None
        old_modes = (self._phi, self._omega) if self._eta is not None else None
        if changed:
            if self._eta is not None and self._etadot is not None:  # map the last end state back
                self._q = self._phi @ self._eta + self._corr
                self._v = self._phi @ self._etadot + self._corr_rate
                energy_before = _modal_energy(self._omega_end, self._eta, self._etadot)
            where = mats.label or f"segment {k}"
            if mats.modes is not None:
                self._omega = np.asarray(mats.modes[0][: self.n_freq], dtype=float)
                self._phi = np.asarray(mats.modes[1][:, : self.n_freq], dtype=float)
            elif mats.T is None:
                self._omega, self._phi = modes(mats.M, mats.K, self.n_freq, where=where)
            else:
                Mr, Kr, T = mats.reduced()
                assert T is not None
                self._omega, phi_r = modes(Mr, Kr, self.n_freq, where=where)
                self._phi = T @ phi_r  # constrained modes in the full coordinates
            if mats.modes is None:
                self.stats.eigensolves += 1
            if mats.damping is not None:  # per-mode ratios of these modes (Rayleigh, dashpots)
                self._zeta = self._checked_damping(mats, k, self._omega)
            self._Mphi = np.asarray(mats.M @ self._phi)
            self._G = self._drift_matrix(old_modes, dt) if self.options["switches"] == "corrected" else None
            self._eta = self._Mphi.T @ self._q
            self._etadot = self._Mphi.T @ self._v
            if self._correct(mats):
                self._solve_K = static_solver(mats, where=where)
                self.stats.factorizations += 1
            self._M, self._K, self._T = mats.M, mats.K, mats.T
        else:  # the same held structure as the segment before: it did not change in between
            self._G = None
        assert self._eta is not None and self._etadot is not None
        omega, phi, zeta = self._omega, self._phi, self._zeta
        # the frequencies at this segment's ends (even where the held matrices repeat)
        drift = self._drifting_frequencies(mats)
        omega_start, self._omega_end = (omega, omega) if drift is None else drift
        energy_start = _modal_energy(omega_start, self._eta, self._etadot)
        if energy_before is not None:
            self.energy.switched(energy_start - energy_before, energy_start)
        p = phi.T @ mats.P
        dP = None if P_end is None else (P_end - mats.P) / dt  # load rate, N/s
        r = np.zeros_like(p) if dP is None else phi.T @ dP
        corr_rate = np.zeros(mats.n_dof)
        if self._correct(mats):
            self._corr = self._truncated_static(mats.P, p, omega, phi)
            if dP is not None:
                corr_rate = self._truncated_static(dP, r, omega, phi)
        ramp = dP is not None
        eta0, etadot0 = self._eta, self._etadot
        # the samples inside the segment and its end state, in one compiled pass
        # (flexdyn.ked.modal_samples; the end is the last of the offsets)
        at = np.append(taus, dt)
        r_or_none = r if ramp else None
        if drift is not None:  # the frequencies drift along the segment
            eta_all, etadot_all, etaddot_all = drifting_samples(drift[0], omega, drift[1], zeta, dt, at, eta0, etadot0, p, r_or_none)
        elif self._G is not None and not np.any(zeta):
            eta_all, etadot_all, etaddot_all = self._corrected_samples(omega, zeta, at, dt, eta0, etadot0, p, r)
        else:
            eta_all, etadot_all, etaddot_all = modal_samples(omega, zeta, at, eta0, etadot0, p, r_or_none)
        eta_end, etadot_end = eta_all[-1], etadot_all[-1]
        eta, etadot, etaddot = eta_all[:-1], etadot_all[:-1], etaddot_all[:-1]
        self._eta, self._etadot = eta_end, etadot_end
        self._dt_last = dt
        self.energy.loaded(_modal_energy(self._omega_end, eta_end, etadot_end) - energy_start, energy_start)
        corr_at = self._corr
        if dP is not None:
            # the correction rises with the load; carry its end value into the next segment
            self._corr = self._corr + corr_rate * dt
        self._corr_rate = corr_rate
        self.stats.steps += 1
        if len(taus):
            zs = eta @ phi.T + corr_at + taus[:, None] * corr_rate
            vs = etadot @ phi.T + corr_rate
            acc = etaddot @ phi.T
        else:
            zs = vs = acc = np.zeros((0, mats.n_dof))
        return zs, vs, acc, omega

    # -- the compiled path (flexdyn.ked.modal_run) ----------------------------------------------
    def _loop(self, system: KedSystem, seg_t: FloatArray, out_t: FloatArray, bounds: NDArray[np.intp], hold: Hold,
              load: LoadRule, progress: ProgressCallback | None, Z: FloatArray, V: FloatArray, A: FloatArray,
              omegas: list[FloatArray], rows: NDArray[np.int64] | None = None) -> None:
        """Every segment in the compiled kernel where they all carry their modes (no drifting
        frequencies, no static correction, dense matrices); else the per-segment path."""
        segments = list(self._held_segments(system, seg_t, hold, load))
        z_init, v_init = self._initial
        self._start(segments[0][3], z_init, v_init)
        if not all(self._compiled_fits(s[3]) for s in segments):
            self._step_segments(segments, len(segments), out_t, bounds, progress, Z, V, A, omegas, rows)
            return
        n, m = self.n_dof, self.n_freq
        state = _KernelState(q=self._q.copy(), v=self._v.copy(), eta=np.zeros(m), etadot=np.zeros(m),
                             phi=np.zeros((n, m)), omega=np.zeros(m), carry=np.zeros(2))
        zeta = self._zeta
        self._end = (np.zeros(n), np.zeros(n))
        prev: SegmentMatrices | None = None
        # chunks of segments whose stacked matrices stay near 8 MB
        chunk = max(1, min(256, 1_000_000 // (n * n)))
        for c0 in range(0, len(segments), chunk):
            part = segments[c0 : c0 + chunk]
            changed = np.empty(len(part), dtype=np.bool_)
            zetas = np.empty((len(part), m))
            for i, (k, _, _, mats, _) in enumerate(part):
                changed[i] = prev is None or not same_segment_matrices(mats, prev.M, prev.K, prev.T)
                if changed[i]:
                    prev = mats
                    if mats.damping is not None:
                        zeta = self._checked_damping(mats, k, mats.modes[0])  # type: ignore[index]
                zetas[i] = zeta
            self._run_chunk(part, changed, zetas, out_t, bounds, state, Z, V, A, omegas, rows)
            if progress is not None:
                for k, *_ in part:
                    progress(k + 1, len(segments))
        self._q, self._v, self._eta, self._etadot = state.q, state.v, state.eta, state.etadot
        self._phi, self._omega, self._omega_end, self._zeta = state.phi, state.omega, state.omega.copy(), zeta
        self._dt_last = float(state.carry[1])
        self.stats.steps += len(segments)

    def _compiled_fits(self, mats: SegmentMatrices) -> bool:
        return (mats.modes is not None and mats.omega_ends is None and not self._correct(mats)
                and isinstance(mats.M, np.ndarray) and mats.modes[1].shape[1] >= self.n_freq)

    def _run_chunk(self, part: list[tuple[int, float, float, SegmentMatrices, FloatArray | None]], changed: NDArray[np.bool_],
                   zetas: FloatArray, out_t: FloatArray, bounds: NDArray[np.intp], state: "_KernelState",
                   Z: FloatArray, V: FloatArray, A: FloatArray, omegas: list[FloatArray],
                   rows: NDArray[np.int64] | None) -> None:
        m = self.n_freq
        ks = [k for k, *_ in part]
        omega = np.stack([np.asarray(mats.modes[0][:m], dtype=float) for *_, mats, _ in part])  # type: ignore[index]
        phi = np.stack([np.asarray(mats.modes[1][:, :m], dtype=float) for *_, mats, _ in part])  # type: ignore[index]
        # the displacements of the DOFs asked for only (rows), without rates: a self-check level
        out_phi = phi if rows is None else np.ascontiguousarray(phi[:, rows, :])
        masses = [mats.M for *_, mats, _ in part]
        # one mass matrix shared by the instants (a co-rotated frame's constant M): no stack of copies
        mphi = masses[0] @ phi if all(M is masses[0] for M in masses) else np.stack(masses) @ phi
        P = np.stack([np.asarray(mats.P, dtype=float) for *_, mats, _ in part])
        t_a = np.array([s[1] for s in part])
        dt = np.array([s[2] for s in part]) - t_a
        ramp = part[0][4] is not None
        dP = (np.stack([s[4] for s in part]) - P) / dt[:, None] if ramp else P  # type: ignore[misc]
        lo, hi = int(bounds[ks[0]]), int(bounds[ks[-1] + 1])
        local_bounds = np.asarray(bounds[ks[0] : ks[-1] + 2], dtype=np.int64) - lo
        seg_of = np.repeat(np.arange(len(part)), np.diff(local_bounds))
        taus = out_t[lo:hi] - t_a[seg_of]
        e_before, e_start, e_end = np.empty(len(part)), np.empty(len(part)), np.empty(len(part))
        last = len(out_t) - 1 - lo if lo <= len(out_t) - 1 < hi else -1
        run_segments(omega, phi, mphi, zetas, P, dP, ramp, dt, changed, self.options["switches"] == "corrected",
                     taus, local_bounds, state.q, state.v, state.eta, state.etadot, state.phi, state.omega, state.carry,
                     out_phi, rows is None, last, self._end[0], self._end[1],
                     Z[lo:hi], V[lo:hi] if rows is None else V, A[lo:hi] if rows is None else A, e_before, e_start, e_end)
        omegas.append(omega)
        for i, k in enumerate(ks):  # the divergence watch, booked in the segments' order
            self._t_now = float(t_a[i])
            if not np.isnan(e_before[i]):
                self.energy.switched(e_start[i] - e_before[i], e_start[i])
            self.energy.loaded(e_end[i] - e_start[i], e_start[i])

    def _checked_damping(self, mats: SegmentMatrices, k: int, omega: FloatArray) -> FloatArray:
        """The per-mode damping ratios ``mats`` carries (its modes' frequencies ``omega``, rad/s),
        checked under-critical."""
        assert mats.damping is not None
        zeta_k = np.asarray(mats.damping, dtype=float)[: self.n_freq]
        if np.any(zeta_k >= 1.0) or not np.all(np.isfinite(zeta_k)):
            i = int(np.argmax(~np.isfinite(zeta_k) | (zeta_k >= 1.0)))
            where = mats.label or f"segment {k}"
            raise SolverError(
                f"KED modal solver: mode {i + 1} ({omega[i] / (2 * np.pi):.4g} Hz) at {where} has damping ratio "
                f"{zeta_k[i]:.3g} >= 1 (over-critical: Rayleigh alpha/(2 omega) + beta omega/2 plus the dashpots); "
                "the Duhamel steps need under-critical modes: lower the damping or keep fewer modes (n_modes)",
                step=k,
            )
        return zeta_k

    def _drift_matrix(self, old_modes: tuple[FloatArray, FloatArray] | None, dt: float) -> FloatArray | None:
        """``G = d(Phi^T K Phi)/dt`` in the held modes (``Lambda' + [C, Lambda]``, ``C`` the modes'
        rotation rate from the switch matrix), or None where the modes are not comparable."""
        if old_modes is None or self._dt_last <= 0.0:
            return None
        phi_old, w_old = old_modes
        if phi_old.shape != self._phi.shape:
            return None
        S = self._Mphi.T @ phi_old
        d = np.sign(np.diag(S))
        d[d == 0] = 1.0
        St = S * d[None, :]
        if np.max(np.abs(St - np.eye(len(St)))) > 0.5:
            return None
        h = 0.5 * (self._dt_last + dt)
        C = (St.T - St) / (2.0 * h)
        w2 = self._omega**2
        return np.diag((w2 - w_old**2) / h) + C * (w2[None, :] - w2[:, None])

    def _corrected_samples(self, omega: FloatArray, zeta: FloatArray, at: FloatArray, dt: float, eta0: FloatArray,
                           etadot0: FloatArray, p: FloatArray, r: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The samples with the first-order effect of the structure's change over the segment
        (the interaction picture of ``sigma G``, ``sigma`` from the middle) added at the middle."""
        assert self._G is not None
        half = 0.5 * dt
        first = at <= half
        t1 = np.append(at[first], half)
        e1, v1, a1 = modal_samples(omega, zeta, t1, eta0, etadot0, p, r)
        # only the free vibration rotates with the modes' phases: the quasi-static response to
        # the segment's load, (p + r tau) / omega^2, is set apart
        eta_p, etadot_p = (p + r * half) / omega**2, r / omega**2
        a = (v1[-1] - etadot_p) + 1j * omega * (e1[-1] - eta_p)
        dm = (omega[None, :] - omega[:, None]) * dt
        dp = (omega[None, :] + omega[:, None]) * dt
        Gw = self._G / omega[None, :]
        a = a - 0.5 * dt * dt * ((Gw * _moment(dm)) @ a + (Gw * _moment(dp)) @ np.conj(a))
        e2, v2, a2 = modal_samples(omega, zeta, at[~first] - half, a.imag / omega + eta_p, a.real + etadot_p, p + r * half, r)
        return (np.concatenate([e1[:-1], e2]), np.concatenate([v1[:-1], v2]), np.concatenate([a1[:-1], a2]))

    def _drifting_frequencies(self, mats: SegmentMatrices) -> tuple[FloatArray, FloatArray] | None:
        """The kept modes' frequencies at the segment's start and end (`SegmentMatrices.omega_ends`),
        or None to hold them. A mode whose frequency changes by more than `DRIFT_LIMIT` of its
        middle value over the segment (a crossing with a neighbour, or segments far too long for
        the structure's change) is held instead: its start and end values are set to the middle."""
        if mats.omega_ends is None or mats.modes is None:
            return None
        m = self.n_freq
        w = self._omega
        wa = np.asarray(mats.omega_ends[0][:m], dtype=float)
        wb = np.asarray(mats.omega_ends[1][:m], dtype=float)
        held = ~((w > 0) & (np.abs(wa - w) < DRIFT_LIMIT * w) & (np.abs(wb - w) < DRIFT_LIMIT * w))
        return np.where(held, w, wa), np.where(held, w, wb)

    def diagnostics(self) -> dict[str, Any]:
        return self.energy.as_dict()

    def _correct(self, mats: SegmentMatrices) -> bool:
        return bool(self.options["static_correction"]) and self.n_freq < mats.n_reduced

    def _truncated_static(self, P: FloatArray, p: FloatArray, omega: FloatArray, phi: FloatArray) -> FloatArray:
        """``(K^-1 - phi diag(1/omega^2) phi^T) P``: static response of the dropped modes."""
        with np.errstate(divide="ignore", invalid="ignore"):
            quasi = np.where(omega > 0, p / (omega * omega), 0.0)
        return np.asarray(self._solve_K(P) - phi @ quasi)

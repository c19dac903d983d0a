"""The modal solver's segment loop, compiled (numba): a run of segments in one call.

`flexdyn.ked.modal.ModalDuhamel` advances one segment per Python call: the switch onto the next
held modes, the corrected switch's drift matrix and moments, the exact in-segment samples and
their projection onto the full coordinates, some thirty numpy calls on (modes x modes) and
(samples x DOFs) arrays. On the forging study that per-segment overhead was a third of the
whole computing time (7.9 s of 23.7 s under the profiler, 16760 segments of 45 modes). This
kernel does the same arithmetic for a chunk of segments whose modes are given (the common case:
`flexdyn.ked.simulate` computes them batched), with the same formulas in the same order:

* the switch (``eta0 = (M phi)^T q``, ``q = phi_prev eta``) where the held matrices changed;
* the corrected switch's ``G = Lambda' + [C, Lambda]`` (`ModalDuhamel._drift_matrix`) and its
  first-order interaction-picture term at the segment's middle (`ModalDuhamel._corrected_samples`);
* the samples (`flexdyn.ked.modal_samples._samples`);
* the modal energies before and after each switch and at each segment's end, which
  `flexdyn.ked.energy.EnergyLedger` books afterwards (the divergence watch).

The moments ``integral_{-1/2}^{1/2} u sin(x u) du`` of the corrected switch are summed from each
mode's ``sin`` and ``cos`` of ``omega dt / 2`` by the addition formulas (no transcendental per
mode pair), and by their Taylor series where the argument is small (below `MOMENT_SERIES`: the
formulas' cancellation there would cost digits). tests/test_ked_modal_run.py compares the
kernel with the per-segment path to round-off.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from flexdyn.ked.modal_samples import _samples

FloatArray = NDArray[np.float64]

__all__ = ["run_segments", "moment_series", "MOMENT_SERIES"]

#: below this half-argument y the moment (sin y - y cos y) / (2 y^2) is summed as its series
#: y/6 - y^3/60 + y^5/1680 - y^7/90720 + y^9/7983360 - y^11/1037836800: at y = 0.25 the first
#: term left out is 2e-17 of the sum; above it the addition formulas lose at most
#: 2e-16 / (y^3 / 3) = 4e-14 relative to cancellation
MOMENT_SERIES = 0.25
#: the modes of two consecutive segments are compared (corrected switch) only while their
#: overlap matrix stays within this of the identity (`ModalDuhamel._drift_matrix`)
_OVERLAP_LIMIT = 0.5


@numba.vectorize(cache=True)
def moment_series(y: float) -> float:  # pragma: no cover (compiled)
    """``(sin y - y cos y) / (2 y^2)`` by its Taylor series, for ``|y| < MOMENT_SERIES``."""
    y2 = y * y
    return y * (1.0 / 6.0 + y2 * (-1.0 / 60.0 + y2 * (1.0 / 1680.0 + y2 * (-1.0 / 90720.0 + y2 * (
        1.0 / 7983360.0 - y2 / 1037836800.0)))))


@numba.njit(cache=True, nogil=True)
def _moment(y: float, s: float, c: float) -> float:  # pragma: no cover (compiled)
    """``(sin y - y cos y) / (2 y^2)`` with ``s = sin y``, ``c = cos y``: the moment
    ``integral_{-1/2}^{1/2} u sin(2 y u) du`` (`flexdyn.ked.modal._moment` at ``x = 2 y``)."""
    if abs(y) < MOMENT_SERIES:
        return moment_series(y)
    return (s - y * c) / (2.0 * y * y)


@numba.njit(cache=True, nogil=True)
def _drift(mphi: FloatArray, phi_old: FloatArray, w: FloatArray, w_old: FloatArray, h: float,
           G: FloatArray) -> bool:  # pragma: no cover (compiled)
    """``G`` of `ModalDuhamel._drift_matrix` (into ``G``); False where the modes are not comparable."""
    S = mphi.T @ phi_old
    m = S.shape[0]
    d = np.empty(m)
    for j in range(m):
        d[j] = -1.0 if S[j, j] < 0.0 else 1.0
    for i in range(m):
        for j in range(m):
            dev = S[i, j] * d[j] - (1.0 if i == j else 0.0)
            if abs(dev) > _OVERLAP_LIMIT:
                return False
    for i in range(m):
        for j in range(m):
            # C = (St^T - St) / (2 h), G = diag((w^2 - w_old^2) / h) + C (w_j^2 - w_i^2)
            c_ij = (S[j, i] * d[i] - S[i, j] * d[j]) / (2.0 * h)
            G[i, j] = c_ij * (w[j] * w[j] - w[i] * w[i])
        G[i, i] += (w[i] * w[i] - w_old[i] * w_old[i]) / h
    return True


@numba.njit(cache=True, nogil=True)
def _times(A: FloatArray, x: FloatArray, out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out = A @ x`` by loops: (n x m) by m, tiny next to a segment's other work, and one
    compiled form instead of a BLAS binding per operand layout (compile time)."""
    for i in range(A.shape[0]):
        total = 0.0
        for j in range(A.shape[1]):
            total += A[i, j] * x[j]
        out[i] = total


@numba.njit(cache=True, nogil=True)
def _times_transposed(A: FloatArray, x: FloatArray, out: FloatArray) -> None:  # pragma: no cover (compiled)
    """``out = A.T @ x`` by loops (see `_times`)."""
    for j in range(A.shape[1]):
        out[j] = 0.0
    for i in range(A.shape[0]):
        xi = x[i]
        for j in range(A.shape[1]):
            out[j] += A[i, j] * xi


@numba.njit(cache=True, nogil=True)
def _energy(w: FloatArray, eta: FloatArray, etadot: FloatArray) -> float:  # pragma: no cover (compiled)
    total = 0.0
    for i in range(w.shape[0]):
        total += etadot[i] * etadot[i] + (w[i] * eta[i]) ** 2
    return 0.5 * total


@numba.njit(cache=True, nogil=True)
def _corrected(w: FloatArray, zeta: FloatArray, at: FloatArray, dt: float, eta0: FloatArray, etadot0: FloatArray,
               p: FloatArray, r: FloatArray, G: FloatArray,
               eta: FloatArray, etadot: FloatArray, etaddot: FloatArray, rates_from: int) -> None:  # pragma: no cover (compiled)
    """`ModalDuhamel._corrected_samples` into ``eta``, ``etadot``, ``etaddot`` (len(at), m); the
    rates from sample ``rates_from`` on (`flexdyn.ked.modal_samples._samples`)."""
    m = w.shape[0]
    half = 0.5 * dt
    n1 = 0
    while n1 < at.shape[0] and at[n1] <= half:
        n1 += 1
    t1 = np.empty(n1 + 1)
    t1[:n1] = at[:n1]
    t1[n1] = half
    e1 = np.empty((n1 + 1, m))
    v1 = np.empty((n1 + 1, m))
    a1 = np.empty((n1 + 1, m))
    # the ramp flag as a run-time bool (a literal True would compile _samples a second time)
    ramp = r.shape[0] == m
    _samples(w, zeta, t1, eta0, etadot0, p, r, ramp, e1, v1, a1, min(rates_from, n1))  # the middle's rates always
    for k in range(n1):
        for i in range(m):
            eta[k, i], etadot[k, i], etaddot[k, i] = e1[k, i], v1[k, i], a1[k, i]
    # the free vibration's complex amplitude a = (eta' - eta_p') + i omega (eta - eta_p)
    a_re = np.empty(m)
    a_im = np.empty(m)
    p_half = np.empty(m)
    eta_p = np.empty(m)
    etadot_p = np.empty(m)
    sn = np.empty(m)
    cs = np.empty(m)
    for i in range(m):
        w2 = w[i] * w[i]
        p_half[i] = p[i] + r[i] * half
        eta_p[i] = p_half[i] / w2
        etadot_p[i] = r[i] / w2
        a_re[i] = v1[n1, i] - etadot_p[i]
        a_im[i] = w[i] * (e1[n1, i] - eta_p[i])
        sn[i] = math.sin(0.5 * w[i] * dt)
        cs[i] = math.cos(0.5 * w[i] * dt)
    # a -= dt^2 / 2 ((G / omega_j) o M(dm)) a + ((G / omega_j) o M(dp)) conj(a), with
    # dm_ij = (omega_j - omega_i) dt, dp_ij = (omega_j + omega_i) dt
    scale = 0.5 * dt * dt
    b_re = np.zeros(m)
    b_im = np.zeros(m)
    # M(dm) is odd in the pair (dm_ji = -dm_ij, exactly: the same products and one subtraction
    # reversed) and M(dp) even: each pair's moments serve both of its entries
    for i in range(m):
        yi = 0.5 * w[i] * dt
        for j in range(i, m):
            yj = 0.5 * w[j] * dt
            m_dm = _moment(yj - yi, sn[j] * cs[i] - cs[j] * sn[i], cs[j] * cs[i] + sn[j] * sn[i])
            m_dp = _moment(yj + yi, sn[j] * cs[i] + cs[j] * sn[i], cs[j] * cs[i] - sn[j] * sn[i])
            g = G[i, j] / w[j]
            b_re[i] += g * (m_dm + m_dp) * a_re[j]
            b_im[i] += g * (m_dm - m_dp) * a_im[j]
            if j != i:
                g = G[j, i] / w[i]
                b_re[j] += g * (m_dp - m_dm) * a_re[i]
                b_im[j] -= g * (m_dm + m_dp) * a_im[i]
    eta_h = np.empty(m)
    etadot_h = np.empty(m)
    for i in range(m):
        re = a_re[i] - scale * b_re[i]
        im = a_im[i] - scale * b_im[i]
        eta_h[i] = im / w[i] + eta_p[i]
        etadot_h[i] = re + etadot_p[i]
    n2 = at.shape[0] - n1
    t2 = np.empty(n2)
    for k in range(n2):
        t2[k] = at[n1 + k] - half
    _samples(w, zeta, t2, eta_h, etadot_h, p_half, r, ramp, eta[n1:], etadot[n1:], etaddot[n1:], max(0, rates_from - n1))


@numba.njit(cache=True, nogil=True)
def run_segments(omega: FloatArray, phi: FloatArray, mphi: FloatArray, zeta: FloatArray, P: FloatArray,
                 dP: FloatArray, ramp: bool, dt: FloatArray, changed: NDArray[np.bool_], corrected: bool,
                 taus: FloatArray, bounds: NDArray[np.int64],
                 q: FloatArray, v: FloatArray, eta: FloatArray, etadot: FloatArray, phi_prev: FloatArray,
                 omega_prev: FloatArray, carry: FloatArray,
                 out_phi: FloatArray, rates: bool, last: int, z_last: FloatArray, v_last: FloatArray,
                 Z: FloatArray, V: FloatArray, A: FloatArray,
                 e_before: FloatArray, e_start: FloatArray, e_end: FloatArray) -> None:  # pragma: no cover (compiled)
    """Advance the modal state over a chunk of S segments (see the module docstring).

    Per segment k: ``omega[k]`` (m,) rad/s, ``phi[k]`` and ``mphi[k] = M phi`` (n, m), ``zeta[k]``
    (m,), the load ``P[k]`` (n,) N at its start and its rate ``dP[k]`` N/s (``ramp``), its length
    ``dt[k]`` s, whether its held matrices differ from the segment before (``changed[k]``), and
    its output offsets ``taus[bounds[k]:bounds[k+1]]`` (s). The state carried from chunk to chunk,
    updated in place: ``q``, ``v`` (n,) (the full state where no modes are held yet), ``eta``,
    ``etadot`` (m,), ``phi_prev`` (n, m), ``omega_prev`` (m,), ``carry = [modes held (0/1), last
    segment's length]``. Outputs: ``Z`` (samples, n_out) from the rows ``out_phi[k]`` (n_out, m)
    of the modes (``phi`` itself for every DOF), with ``rates`` also ``V``, ``A`` (samples, n);
    the full ``z_last``, ``v_last`` (n,) of local sample ``last`` (-1: not in this chunk); and
    the modal energies ``e_before[k]`` (before the switch; NaN where none), ``e_start[k]``,
    ``e_end[k]`` (J/kg-units of the mass-normalised modes)."""
    S = omega.shape[0]
    m = omega.shape[1]
    G = np.empty((m, m))
    p = np.empty(m)
    r = np.zeros(m)
    for k in range(S):
        w = omega[k]
        ph = phi[k]
        zt = zeta[k]
        h = dt[k]
        use_g = False
        e_before[k] = np.nan
        if changed[k]:
            if carry[0] > 0.0:
                _times(phi_prev, eta, q)
                _times(phi_prev, etadot, v)
                e_before[k] = _energy(omega_prev, eta, etadot)
                if corrected and carry[1] > 0.0:
                    use_g = _drift(mphi[k], phi_prev, w, omega_prev, 0.5 * (carry[1] + h), G)
            _times_transposed(mphi[k], q, eta)
            _times_transposed(mphi[k], v, etadot)
            phi_prev[:, :] = ph
            omega_prev[:] = w
            carry[0] = 1.0
        e_start[k] = _energy(w, eta, etadot)
        _times_transposed(ph, P[k], p)
        if ramp:
            _times_transposed(ph, dP[k], r)
        lo, hi = bounds[k], bounds[k + 1]
        n_at = hi - lo + 1
        at = np.empty(n_at)
        at[: n_at - 1] = taus[lo:hi]
        at[n_at - 1] = h
        es = np.empty((n_at, m))
        vs = np.empty((n_at, m))
        as_ = np.empty((n_at, m))
        damped = False
        for i in range(m):
            if zt[i] != 0.0:
                damped = True
        # without the rates in the outputs, only the last two samples' (the last output sample's
        # and the segment end's, the state carried on) are needed
        rates_from = 0 if rates else max(0, n_at - 2)
        if use_g and not damped:
            _corrected(w, zt, at, h, eta, etadot, p, r, G, es, vs, as_, rates_from)
        else:
            _samples(w, zt, at, eta, etadot, p, r, ramp, es, vs, as_, rates_from)
        eta[:] = es[n_at - 1]
        etadot[:] = vs[n_at - 1]
        e_end[k] = _energy(w, eta, etadot)
        carry[1] = h
        if hi > lo:  # straight into the outputs (no temporaries)
            np.dot(es[: n_at - 1], out_phi[k].T, Z[lo:hi])
            if rates:
                np.dot(vs[: n_at - 1], ph.T, V[lo:hi])
                np.dot(as_[: n_at - 1], ph.T, A[lo:hi])
            if lo <= last < hi:  # the full state at the last sample: where the next piece starts
                _times(ph, es[last - lo], z_last)
                _times(ph, vs[last - lo], v_last)

"""The modal Duhamel response at the output samples inside a segment, compiled (numba).

`flexdyn.ked.modal.ModalDuhamel` evaluates each kept mode's exact response at every output
sample of a segment. In numpy that is some twenty passes over (samples x modes) arrays (the
transition coefficients, then the state); this kernel does it in one pass per mode, with the
same formulas (`flexdyn.ked.modal._transition`): the closed form for ``omega tau >= 0.5`` and the
Taylor series of the step and ramp responses below, so that it stays exact to round-off as
``omega tau -> 0`` (tests/test_ked_integrators.py compares it with `duhamel_coefficients`).
The forging study evaluates some 10^7 mode-samples; the kernel takes them from ~45 % of the
KED integration's time to a few per cent (docs/performance.md).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["modal_samples", "drifting_samples"]

_SERIES_LIMIT = 0.5  # as flexdyn.ked.modal._SERIES_LIMIT
_SERIES_TERMS = 20


#: uniformly spaced samples advance each mode's phase and decay by one rotation and one product
#: per sample, re-anchored on the closed form every `_ANCHOR` samples: the recurrence's round-off
#: grows by ~1e-16 a step, so it stays below 1e-14 between anchors
_ANCHOR = 32
#: offsets whose spacing departs from uniform by more than this (relative) take the closed form
_UNIFORM = 1e-9


@numba.njit(cache=True, nogil=True)
def _uniform_step(taus: FloatArray) -> float:  # pragma: no cover (compiled)
    """The spacing of ``taus`` if uniform (to `_UNIFORM` of it), else 0."""
    n = taus.shape[0]
    if n < 3:
        return 0.0
    step = (taus[n - 1] - taus[0]) / (n - 1)
    if step <= 0.0:
        return 0.0
    for k in range(1, n):
        if abs(taus[k] - taus[0] - k * step) > _UNIFORM * step:
            return 0.0
    return step


@numba.njit(cache=True, nogil=True)
def _samples(omega: FloatArray, zeta: FloatArray, taus: FloatArray, eta0: FloatArray, etadot0: FloatArray,
             p: FloatArray, r: FloatArray, ramp: bool,
             eta: FloatArray, etadot: FloatArray, etaddot: FloatArray, rates_from: int = 0) -> None:  # pragma: no cover (compiled)
    """The samples of `modal_samples` into ``eta``, ``etadot``, ``etaddot``; the rates only from
    sample ``rates_from`` on (the rows before are left as they are: a caller that needs the
    displacements alone, and the state at its last samples)."""
    m = omega.shape[0]
    n = taus.shape[0]
    t2 = np.empty(_SERIES_TERMS)
    t3 = np.empty(_SERIES_TERMS)
    step = _uniform_step(taus)
    for i in range(m):
        w = omega[i]
        z = zeta[i]
        wd = w * math.sqrt(1.0 - z * z)
        w2 = w * w
        have_table = False
        e_ = c = sn = 0.0
        if step > 0.0:  # one sample's rotation and decay
            c_step, s_step, e_step = math.cos(wd * step), math.sin(wd * step), math.exp(-z * w * step)
        for k in range(n):
            tau = taus[k]
            if tau == 0.0:
                e_, c, sn = 1.0, 1.0, 0.0
                s = 0.0
            else:
                if step > 0.0 and k % _ANCHOR != 0:
                    c, sn = c * c_step - sn * s_step, sn * c_step + c * s_step
                    e_ *= e_step
                else:
                    e_ = math.exp(-z * w * tau)
                    x = wd * tau
                    c = math.cos(x)
                    sn = math.sin(x)
                s = sn / wd if wd != 0.0 else tau
            h = e_ * s
            a_zz = e_ * (c + z * w * s)
            x = w * tau
            if tau == 0.0:
                d = 0.0
                e_r = 0.0
            elif x < _SERIES_LIMIT:
                if not have_table:
                    # series coefficients eps_j / (j + 2)!, eps_j / (j + 3)! (flexdyn.ked.modal._series)
                    eps_prev, eps = 0.0, 1.0
                    f2, f3 = 2.0, 6.0
                    for j in range(_SERIES_TERMS):
                        t2[j] = eps / f2
                        t3[j] = eps / f3
                        eps_prev, eps = eps, -2.0 * z * eps - eps_prev
                        f2 *= j + 3.0
                        f3 *= j + 4.0
                    have_table = True
                d = t2[_SERIES_TERMS - 1]
                e_r = t3[_SERIES_TERMS - 1]
                for j in range(_SERIES_TERMS - 2, -1, -1):
                    d = d * x + t2[j]
                    e_r = e_r * x + t3[j]
                d *= tau * tau
                e_r *= tau * tau * tau
            else:
                d = (1.0 - a_zz) / w2
                e_r = (tau - h - 2.0 * z * w * d) / w2
            y = a_zz * eta0[i] + h * etadot0[i] + d * p[i]
            if ramp:
                y += e_r * r[i]
            eta[k, i] = y
            if k < rates_from:
                continue
            a_vv = e_ * (c - z * w * s)
            a_vz = -w2 * h
            yd = a_vz * eta0[i] + a_vv * etadot0[i] + h * p[i]
            load = p[i]
            if ramp:
                yd += d * r[i]
                load += r[i] * tau
            etadot[k, i] = yd
            etaddot[k, i] = load - 2.0 * z * w * yd - w2 * y


def modal_samples(omega: FloatArray, zeta: FloatArray, taus: FloatArray, eta0: FloatArray, etadot0: FloatArray,
                  p: FloatArray, r: FloatArray | None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(eta, eta', eta'')`` at the offsets ``taus`` (s, >= 0) into a segment, each
    (len(taus), n_modes), of ``eta'' + 2 zeta omega eta' + omega^2 eta = p + r tau`` from
    ``(eta0, etadot0)`` (``r`` None: a constant modal load ``p``)."""
    shape = (len(taus), len(omega))
    eta, etadot, etaddot = np.empty(shape), np.empty(shape), np.empty(shape)
    ramp = r is not None
    f64 = np.float64
    _samples(np.ascontiguousarray(omega, dtype=f64), np.ascontiguousarray(zeta, dtype=f64),
             np.ascontiguousarray(taus, dtype=f64), np.ascontiguousarray(eta0, dtype=f64),
             np.ascontiguousarray(etadot0, dtype=f64), np.ascontiguousarray(p, dtype=f64),
             np.ascontiguousarray(r if ramp else p, dtype=f64), ramp, eta, etadot, etaddot)
    return eta, etadot, etaddot


@numba.njit(cache=True, nogil=True)
def _drifting(omega_a: FloatArray, omega_m: FloatArray, omega_b: FloatArray, zeta: FloatArray, dt: float,
              taus: FloatArray, eta0: FloatArray, etadot0: FloatArray,
              eta: FloatArray, etadot: FloatArray, etaddot: FloatArray) -> None:  # pragma: no cover (compiled)
    m = omega_m.shape[0]
    n = taus.shape[0]
    for i in range(m):
        wa, wm, wb, z = omega_a[i], omega_m[i], omega_b[i], zeta[i]
        # omega(s) = wa + c1 s + c2 s^2 through the start, middle and end values
        c2 = 2.0 * (wa - 2.0 * wm + wb) / (dt * dt)
        c1 = (wb - wa) / dt - c2 * dt
        slope = (wb - wa) / dt  # omega' at the middle
        # u'' + 2 zeta u' + (1 + delta) u = 0 in the phase theta, held at the middle
        delta = 0.75 * slope * slope / wm**4 - c2 / wm**3 - z * slope / (wm * wm)
        nu2 = 1.0 + delta
        nud = math.sqrt(nu2 - z * z)
        u0 = math.sqrt(wa) * eta0[i]
        v0 = (etadot0[i] + c1 * eta0[i] / (2.0 * wa)) / math.sqrt(wa)
        for k in range(n):
            tau = taus[k]
            w = wa + c1 * tau + c2 * tau * tau
            wdot = c1 + 2.0 * c2 * tau
            theta = tau * (wa + tau * (0.5 * c1 + tau * c2 / 3.0))
            e_ = math.exp(-z * theta)
            c = math.cos(nud * theta)
            s = math.sin(nud * theta) / nud
            u = e_ * ((c + z * s) * u0 + s * v0)
            du = e_ * (-nu2 * s * u0 + (c - z * s) * v0)
            y = u / math.sqrt(w)
            yd = math.sqrt(w) * du - wdot / (2.0 * w) * y
            eta[k, i] += y
            etadot[k, i] += yd
            # the exact derivative of yd (u'' from its equation)
            ddu = -2.0 * z * du - nu2 * u
            etaddot[k, i] += (wdot / (2.0 * math.sqrt(w)) * du + w * math.sqrt(w) * ddu
                              - (c2 / w - 0.5 * wdot * wdot / (w * w)) * y - wdot / (2.0 * w) * yd)


def drifting_samples(omega_a: FloatArray, omega_m: FloatArray, omega_b: FloatArray, zeta: FloatArray, dt: float,
                     taus: FloatArray, eta0: FloatArray, etadot0: FloatArray, p: FloatArray, r: FloatArray | None
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """`modal_samples` with each mode's frequency drifting along the segment (length ``dt``, s):
    ``omega(tau)`` the quadratic through ``omega_a``, ``omega_m``, ``omega_b`` (rad/s, at the
    start, the middle and the end). The free response from ``(eta0, etadot0)`` is the
    Liouville-Green solution of ``eta'' + 2 zeta omega eta' + omega^2 eta = 0``:
    ``eta = omega^-1/2 u(theta)``, ``theta = integral omega``, ``u'' + 2 zeta u' + (1 + delta) u = 0``
    with ``delta = 3 omega'^2 / (4 omega^4) - omega'' / (2 omega^3) - zeta omega' / omega^2`` held at
    the middle (exact for a constant omega; error O(dt^4) for a smooth one, uniformly in
    ``omega dt``: the frequency no longer jumps at the boundaries, flexdyn.ked.modal). The
    forced response to ``p + r tau`` is the held one at ``omega_m`` (`modal_samples` from rest)."""
    zero = np.zeros(len(omega_m))
    eta, etadot, etaddot = modal_samples(omega_m, zeta, taus, zero, zero, p, r)
    f64 = np.float64
    _drifting(np.ascontiguousarray(omega_a, dtype=f64), np.ascontiguousarray(omega_m, dtype=f64),
              np.ascontiguousarray(omega_b, dtype=f64), np.ascontiguousarray(zeta, dtype=f64), float(dt),
              np.ascontiguousarray(taus, dtype=f64), np.ascontiguousarray(eta0, dtype=f64),
              np.ascontiguousarray(etadot0, dtype=f64), eta, etadot, etaddot)
    return eta, etadot, etaddot

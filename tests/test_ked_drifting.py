"""The drifting-frequency hold of the modal solver (flexdyn.ked.modal_samples.drifting_samples)
against the closed-form reference of a slowly varying oscillator ``x'' + omega(t)^2 x = 0``.

The reference is an ODE solution at rtol 1e-12 (DOP853), far below every error checked here. The
frequency follows the forging lift's first mode (2.985 -> 2.355 -> 2.985 Hz over 50 s), which
rings over ~130 periods: the held midpoint frequency jumps at every boundary and its error
piles up where ``omega h`` passes a multiple of pi (docs/decisions.md, "Why the undeformed
starts converge slowly")."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from flexdyn.ked import SegmentMatrices, integrate
from flexdyn.ked.modal_samples import drifting_samples, modal_samples

T_END = 50.0


def omega_of(t: np.ndarray | float) -> np.ndarray:
    return np.asarray(2 * np.pi * (2.67 + 0.315 * np.cos(2 * np.pi * np.asarray(t) / T_END)))


class DriftingOscillator:
    """One DOF, M = 1, K = omega(t)^2, with its modes and the frequencies at the segment ends."""

    def __init__(self, times: np.ndarray, drifting: bool) -> None:
        self.times, self.drifting = times, drifting
        self.n_dof = 1

    def matrices(self, t: float) -> SegmentMatrices:
        k = min(int(np.searchsorted(self.times, t, side="right")) - 1, len(self.times) - 2)
        a, b = self.times[k], self.times[k + 1]
        w = float(omega_of(t))
        ends = (np.array([float(omega_of(a))]), np.array([float(omega_of(b))])) if self.drifting else None
        return SegmentMatrices(M=np.eye(1), K=np.array([[w * w]]), P=np.zeros(1), modes=(np.array([w]), np.eye(1)),
                               omega_ends=ends)


def reference(t_eval: np.ndarray) -> np.ndarray:
    sol = solve_ivp(lambda t, y: [y[1], -float(omega_of(t)) ** 2 * y[0]], (0.0, T_END), [1.0, 0.0], method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=True)
    return np.asarray(sol.sol(t_eval)[0])


def error(n: int, drifting: bool, t_eval: np.ndarray, ref: np.ndarray) -> float:
    times = np.linspace(0.0, T_END, n + 1)
    r = integrate(DriftingOscillator(times, drifting), times, np.ones(1), np.zeros(1), t_eval=t_eval, hold="midpoint")
    return float(np.max(np.abs(r.z[:, 0] - ref)))


def test_drifting_frequency_is_fourth_order_where_the_held_one_resonates() -> None:
    """Measured: drifting 0.036 %, 0.0023 %, 0.00016 % at 20, 40, 80 segments (order 4.0, 3.9);
    held 4.8 % at 40 and 1.07 % at 300 (omega h = pi at the start: the jumps add up). Checked:
    order >= 3.5 on both doublings (the quadratic frequency's phase error is O(h^4); 3.5 leaves
    room for the not-yet-asymptotic first pair), drifting at 40 below 1e-4 of the amplitude and
    at least 100x below the held one."""
    t_eval = np.linspace(0.0, T_END, 3001)
    ref = reference(t_eval)
    e20, e40, e80 = (error(n, True, t_eval, ref) for n in (20, 40, 80))
    assert np.log2(e20 / e40) >= 3.5 and np.log2(e40 / e80) >= 3.5, (e20, e40, e80)
    assert e40 < 1e-4
    held40 = error(40, False, t_eval, ref)
    assert held40 > 100 * e40, (held40, e40)


def test_constant_frequency_drifting_equals_held_to_round_off() -> None:
    """With the same frequency at start, middle and end the drifting solution is the held one
    (damped and undamped, with a ramp load), to 1e-12 of the response scale."""
    rng = np.random.default_rng(5)
    omega = np.array([0.7, 3.0, 40.0])
    zeta = np.array([0.0, 0.05, 0.3])
    taus = np.linspace(0.0, 0.4, 9)
    eta0, etadot0, p, r = (rng.standard_normal(3) for _ in range(4))
    got = drifting_samples(omega, omega, omega, zeta, 0.4, taus, eta0, etadot0, p, r)
    want = modal_samples(omega, zeta, taus, eta0, etadot0, p, r)
    for g, w in zip(got, want):
        assert np.all(np.abs(g - w) <= 1e-12 * (np.max(np.abs(w), axis=0) + 1.0))


def test_drifting_velocity_is_the_derivative_of_the_displacement() -> None:
    """The drifting samples' velocity and acceleration against central differences of the
    displacement (step 1e-5 s: truncation ~1e-10 relative), damped, with a ramp load."""
    omega_a, omega_m, omega_b = np.array([3.0, 20.0]), np.array([3.3, 21.0]), np.array([3.5, 23.0])
    zeta = np.array([0.02, 0.1])
    dt, h = 0.5, 1e-5
    taus = np.array([0.1, 0.25, 0.4])
    args = (np.array([1.0, -0.5]), np.array([0.3, 2.0]), np.array([0.2, 0.0]), np.array([0.1, 1.0]))
    eta, etadot, etaddot = drifting_samples(omega_a, omega_m, omega_b, zeta, dt, taus, *args[:2], args[2], args[3])
    plus = drifting_samples(omega_a, omega_m, omega_b, zeta, dt, taus + h, *args[:2], args[2], args[3])
    minus = drifting_samples(omega_a, omega_m, omega_b, zeta, dt, taus - h, *args[:2], args[2], args[3])
    assert np.allclose(etadot, (plus[0] - minus[0]) / (2 * h), rtol=1e-6, atol=1e-8)
    assert np.allclose(etaddot, (plus[1] - minus[1]) / (2 * h), rtol=1e-5, atol=1e-6)

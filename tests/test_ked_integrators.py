"""KED time integration: closed forms, an independent exact reference, convergence orders,
energy, projection across changing modes, truncation and the static correction."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from flexdyn.errors import ModelError
from flexdyn.ked import (
    ConstantSystem,
    FunctionSystem,
    SegmentMatrices,
    SegmentSequence,
    duhamel_coefficients,
    integrate,
)

EPS = np.finfo(float).eps


def spd(n: int, rng: np.random.Generator, cond: float = 30.0) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.geomspace(1.0, cond, n)) @ Q.T


def chain(n: int, k: float = 1.0e4, m: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-free spring-mass chain: n masses m (kg), springs k (N/m)."""
    K = np.zeros((n, n))
    for i in range(n):
        K[i, i] += k
        if i + 1 < n:
            K[i, i] += k
            K[i, i + 1] = K[i + 1, i] = -k
    return np.eye(n) * m, K


def exact_piecewise(segments: list[SegmentMatrices], times: np.ndarray, q0, v0, C_of=None):
    """Independent exact reference: matrix exponential of the first-order form per segment."""
    n = len(q0)
    x = np.concatenate([q0, v0])
    out = [x.copy()]
    for k, seg in enumerate(segments):
        M, K, P = np.asarray(seg.M), np.asarray(seg.K), seg.P
        C = np.zeros((n, n)) if C_of is None else C_of(M, K)
        Minv = np.linalg.inv(M)
        A = np.zeros((2 * n + 1, 2 * n + 1))
        A[:n, n : 2 * n] = np.eye(n)
        A[n : 2 * n, :n] = -Minv @ K
        A[n : 2 * n, n : 2 * n] = -Minv @ C
        A[n : 2 * n, 2 * n] = Minv @ P
        E = sla.expm(A * (times[k + 1] - times[k]))
        x = (E @ np.append(x, 1.0))[: 2 * n]
        out.append(x.copy())
    X = np.array(out)
    return X[:, :n], X[:, n:]


def modal_damping_matrix(zeta: float):
    def build(M, K):
        lam, phi = sla.eigh(K, M)
        mphi = M @ phi
        return (mphi * (2 * zeta * np.sqrt(lam))) @ mphi.T

    return build


# --- single DOF closed forms -------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.3])
def test_sdof_step_load_closed_form_to_round_off(zeta: float) -> None:
    m, k, P = 3.0, 1.2e5, 5.0e3
    w = np.sqrt(k / m)
    t = np.linspace(0.0, 20 * 2 * np.pi / w, 401)
    t_eval = np.linspace(t[0], t[-1], 4001)
    r = integrate(ConstantSystem(M=[[m]], K=[[k]], load=[P]), t, "undeformed", t_eval=t_eval, damping_ratio=zeta)
    wd = w * np.sqrt(1 - zeta**2)
    e = np.exp(-zeta * w * t_eval)
    ref = P / k * (1 - e * (np.cos(wd * t_eval) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t_eval)))
    ref_v = P / k * e * (w**2 / wd) * np.sin(wd * t_eval)
    # Tolerance: each of the 400 exact steps adds a few eps of round-off (relative to P/k, and
    # to the velocity scale P/(k) w); a linear accumulation bound is 400 * 10 eps.
    tol = 400 * 10 * EPS
    assert np.max(np.abs(r.z[:, 0] - ref)) <= tol * P / k
    assert np.max(np.abs(r.zdot[:, 0] - ref_v)) <= tol * P / k * w
    # the acceleration follows from the equation of motion
    acc = (P - k * r.z[:, 0] - 2 * zeta * w * m * r.zdot[:, 0]) / m
    assert np.allclose(r.zddot[:, 0], acc, rtol=0, atol=1e-9 * P / m)
    assert r.stats.eigensolves == 1 and r.stats.steps == 400


def test_duhamel_coefficients_small_omega_tau_limits() -> None:
    # omega = 0: free particle under constant load, z = z0 + v0 tau + p tau^2 / 2
    tau = np.array([0.0, 1e-3, 0.7, 3.0])
    a_zz, a_zv, a_zp, a_vz, a_vv, a_vp = duhamel_coefficients(0.0, 0.0, tau)
    assert np.array_equal(a_zz, np.ones(4)) and np.allclose(a_zv, tau, rtol=1e-15)
    assert np.allclose(a_zp, tau**2 / 2, rtol=1e-15) and np.allclose(a_vp, tau, rtol=1e-15)
    # the series branch (omega tau < 0.5) and the closed form agree across the switch to
    # round-off: evaluate both sides of omega tau = 0.5 and compare with the closed form made
    # accurate by long double... instead compare with a central difference of the impulse response
    for zeta in (0.0, 0.2, 0.9):
        w = 2.0
        taus = np.array([0.2499999, 0.25, 0.2500001])  # omega tau around 0.5
        d = duhamel_coefficients(w, zeta, taus)[2]
        # D is smooth: second differences over 1e-7 s must be tiny (no jump at the branch switch)
        assert abs(d[0] - 2 * d[1] + d[2]) < 1e-12 * d[1]
        # and D satisfies its defining identity D = (1 - a_zz) / omega^2 to round-off there
        a_zz = duhamel_coefficients(w, zeta, 0.26)[0]
        d_closed = (1 - a_zz) / w**2
        assert abs(duhamel_coefficients(w, zeta, 0.26)[2] - d_closed) < 1e-14
        d_series_side = duhamel_coefficients(w, zeta, 0.24)[2]
        a_zz_s = duhamel_coefficients(w, zeta, 0.24)[0]
        assert abs(d_series_side - (1 - a_zz_s) / w**2) < 1e-14


def test_tiny_omega_dt_is_exact_and_matches_stiff_limit() -> None:
    # a nearly free mode with omega*dt = 1e-5 and a stiff one with omega*dt = 5 in one system
    M = np.diag([1.0, 1.0])
    K = np.diag([1e-8, 2.5e3])
    P = np.array([1.0, 1.0])
    t = np.linspace(0, 1.0, 11)
    r = integrate(ConstantSystem(M=M, K=K, load=P), t, "undeformed")
    w = np.sqrt(np.diag(K))
    # 1 - cos(x) = 2 sin^2(x/2) written without cancellation (the naive form loses 8 digits)
    ref = P * 2 * np.sin(np.outer(t, w) / 2) ** 2 / w**2
    assert np.allclose(r.z, ref, rtol=1e-12, atol=1e-15)
    assert np.allclose(r.z[:, 0], t**2 / 2, rtol=1e-9)  # the free-particle limit


# --- the independent exact reference -------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.0, 0.1])
def test_modal_matches_matrix_exponential_with_changing_modes(zeta: float) -> None:
    """With all modes kept, re-projection loses nothing: the modal solver integrates the
    piecewise-constant system exactly, so it must equal the matrix exponential of the
    first-order form, segment by segment, while M, K and P all change."""
    rng = np.random.default_rng(7)
    n, n_seg = 5, 25
    times = np.linspace(0.0, 2.0, n_seg + 1)
    base_M, base_K = spd(n, rng, 5.0), spd(n, rng, 50.0) * 400.0
    segs = []
    for k in range(n_seg):
        s = k / n_seg
        segs.append(
            SegmentMatrices(
                M=base_M * (1 + 0.5 * s) + 0.1 * s * np.eye(n),
                K=base_K * (1 + s**2) + 50 * s * spd(n, rng),
                P=rng.standard_normal(n) * 10,
            )
        )
    system = SegmentSequence(times=times, segments=segs)
    q0, v0 = rng.standard_normal(n) * 0.01, rng.standard_normal(n) * 0.1
    r = integrate(system, times, q0, v0, damping_ratio=zeta)
    C_of = modal_damping_matrix(zeta) if zeta else None
    Q, V = exact_piecewise(segs, times, q0, v0, C_of)
    # Tolerance: expm and eigh each carry ~cond * eps per segment; cond(K) ~ 1e3 here, 25
    # segments: 25 * 1e3 * eps ~ 6e-12 relative; allow 1e-10.
    assert np.max(np.abs(r.z - Q)) <= 1e-10 * np.max(np.abs(Q))
    assert np.max(np.abs(r.zdot - V)) <= 1e-10 * np.max(np.abs(V))
    assert r.stats.eigensolves == n_seg
    assert r.omega.shape == (n_seg, n)


def test_newmark_converges_at_second_order_to_the_exact_modal_solution() -> None:
    rng = np.random.default_rng(3)
    n, n_seg = 4, 8
    times = np.linspace(0.0, 1.0, n_seg + 1)
    M0, K0 = spd(n, rng, 3.0), spd(n, rng, 10.0) * 200.0
    segs = [SegmentMatrices(M=M0 * (1 + 0.1 * k), K=K0 * (1 + 0.2 * k), P=rng.standard_normal(n)) for k in range(n_seg)]
    system = SegmentSequence(times=times, segments=segs)
    q0, v0 = np.zeros(n), rng.standard_normal(n) * 0.1
    exact = integrate(system, times, q0, v0, solver="modal")
    errors, hs = [], []
    for sub in (32, 64, 128, 256):  # asymptotic range: omega_max h < 0.25
        nm = integrate(system, times, q0, v0, solver="newmark", substeps=sub)
        errors.append(np.max(np.abs(nm.z - exact.z)))
        hs.append((times[1] - times[0]) / sub)
        assert nm.stats.steps == sub * n_seg
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert abs(slope - 2.0) <= 0.1, (slope, errors)


def test_newmark_with_modal_damping_matches_modal_solver() -> None:
    M, K = chain(6)
    P = np.linspace(1, 2, 6) * 100.0
    t = np.linspace(0, 0.5, 51)
    a = integrate(ConstantSystem(M=M, K=K, load=P), t, "undeformed", damping_ratio=0.05)
    errs = []
    for sub in (20, 40):
        b = integrate(ConstantSystem(M=M, K=K, load=P), t, "undeformed", solver="newmark", substeps=sub, damping_ratio=0.05)
        errs.append(np.max(np.abs(a.z - b.z)))
    # second order: halving h quarters the error (within 10 %)
    assert 3.6 <= errs[0] / errs[1] <= 4.4
    assert errs[1] < 1e-3 * np.max(np.abs(a.z))


# --- energy -----------------------------------------------------------------------------------


@pytest.mark.parametrize("solver", ["modal", "newmark"])
def test_energy_is_conserved_with_constant_matrices(solver: str) -> None:
    rng = np.random.default_rng(11)
    n = 8
    M, K = spd(n, rng, 4.0), spd(n, rng, 100.0) * 1e3
    P = rng.standard_normal(n) * 50
    t = np.linspace(0, 3.0, 601)
    r = integrate(ConstantSystem(M=M, K=K, load=P), t, rng.standard_normal(n) * 0.01, rng.standard_normal(n), solver=solver)
    E = 0.5 * np.einsum("ti,ij,tj->t", r.zdot, M, r.zdot) + 0.5 * np.einsum("ti,ij,tj->t", r.z, K, r.z) - r.z @ P
    scale = 0.5 * r.zdot[0] @ M @ r.zdot[0] + 0.5 * r.z[0] @ K @ r.z[0] + abs(r.z[0] @ P)
    # Tolerance: round-off only (both are exact invariants); bound 600 steps * n * 10 eps.
    assert np.max(np.abs(E - E[0])) <= 600 * n * 10 * EPS * scale


def test_stiffness_switch_keeps_state_continuous_and_energy_jumps_by_the_stiffness_work() -> None:
    """A 2-DOF system whose stiffness switches at t = 0.5 s (the modes rotate): q and q' must be
    continuous, energy is conserved on both sides, and it jumps by q^T (K2 - K1) q / 2."""
    M = np.diag([2.0, 1.0])
    K1 = np.array([[3e3, -1e3], [-1e3, 1e3]])
    K2 = np.array([[1.5e3, 8e2], [8e2, 4e3]])
    P = np.array([10.0, -5.0])
    times = np.array([0.0, 0.5, 1.0])
    system = SegmentSequence(times=times, segments=[SegmentMatrices(M=M, K=K1, P=P), SegmentMatrices(M=M, K=K2, P=P)])
    # samples on the Newmark step nodes (h = 0.5/200 s), plus one 1e-9 s before the switch
    before_t = 0.5 * np.arange(200) / 200
    after_t = 0.5 + 0.5 * np.arange(201) / 200
    t_eval = np.concatenate([before_t, [0.5 - 1e-9], after_t])
    for solver, opts in (("modal", {}), ("newmark", {"substeps": 200})):
        r = integrate(system, times, np.array([0.01, -0.02]), np.array([0.3, 0.1]), solver=solver, t_eval=t_eval, **opts)
        before, after = slice(0, 200), slice(201, 402)

        def energy(K, sl):
            return 0.5 * np.einsum("ti,ij,tj->t", r.zdot[sl], M, r.zdot[sl]) + 0.5 * np.einsum("ti,ij,tj->t", r.z[sl], K, r.z[sl]) - r.z[sl] @ P

        E1, E2 = energy(K1, before), energy(K2, after)
        q_s = r.z[201]
        # continuity across the switch (1e-9 s apart): |dq| <= |q'| 1e-9 + round-off
        assert np.max(np.abs(r.z[200] - r.z[201])) <= 1e-9 * np.max(np.abs(r.zdot)) * 2 + 1e-14
        assert np.max(np.abs(r.zdot[200] - r.zdot[201])) <= 1e-9 * np.max(np.abs(r.zddot)) * 2 + 1e-12
        jump = 0.5 * q_s @ (K2 - K1) @ q_s
        scale = abs(E1[0])
        # round-off of 200 exact (modal) or energy-exact (Newmark, at its nodes) steps
        tol = 200 * 2 * 10 * EPS
        assert np.ptp(E1) <= tol * scale and np.ptp(E2) <= tol * scale, (solver, np.ptp(E1) / scale, np.ptp(E2) / scale)
        assert abs((E2[0] - E1[0]) - jump) <= tol * scale


# --- initial states, static correction, truncation --------------------------------------------


@pytest.mark.parametrize("solver", ["modal", "newmark"])
def test_static_initial_state_stays_put_under_constant_load(solver: str) -> None:
    M, K = chain(10)
    P = -9.81 * np.diag(M)
    r = integrate(ConstantSystem(M=M, K=K, load=P), np.linspace(0, 1, 21), "static", solver=solver)
    static = np.linalg.solve(K, P)
    assert np.max(np.abs(r.z - static)) <= 1e-12 * np.max(np.abs(static))
    assert np.max(np.abs(r.zdot)) <= 1e-12 * np.max(np.abs(static)) * 1e3


def test_static_correction_restores_the_static_part_of_dropped_modes() -> None:
    M, K = chain(20)
    P = -9.81 * np.diag(M)
    r = integrate(ConstantSystem(M=M, K=K, load=P), np.linspace(0, 1, 11), "static", n_modes=3, static_correction=True)
    static = np.linalg.solve(K, P)
    assert np.max(np.abs(r.z - static)) <= 1e-12 * np.max(np.abs(static))
    plain = integrate(ConstantSystem(M=M, K=K, load=P), np.linspace(0, 1, 11), "static", n_modes=3)
    assert np.max(np.abs(plain.z - static)) > 1e-4 * np.max(np.abs(static))  # truncation visibly loses it


def test_modes_kept_convergence_and_the_benefit_of_the_static_correction() -> None:
    """Smooth load on the last mass of a 30-DOF chain, rising over a time long against the high
    periods: the error against all modes falls as modes are added, and much faster with the
    static correction (the dropped modes then only miss their tiny dynamic part)."""
    M, K = chain(30)
    T = 2.0

    def load(t: float) -> np.ndarray:
        P = np.zeros(30)
        P[-1] = 1e3 * np.sin(np.pi * t / T) ** 2
        P[14] = 5e2 * np.sin(np.pi * t / T)
        return P

    system = ConstantSystem(M=M, K=K, load=load)
    t = np.linspace(0, T, 401)
    full = integrate(system, t, "undeformed", hold="midpoint")
    scale = np.max(np.abs(full.z))
    plain_err, corr_err = [], []
    for m in (2, 4, 8, 16):
        plain_err.append(np.max(np.abs(integrate(system, t, "undeformed", hold="midpoint", n_modes=m).z - full.z)) / scale)
        corr_err.append(
            np.max(np.abs(integrate(system, t, "undeformed", hold="midpoint", n_modes=m, static_correction=True).z - full.z)) / scale
        )
    assert all(a > b for a, b in zip(plain_err, plain_err[1:]))
    assert all(a > b for a, b in zip(corr_err, corr_err[1:]))
    assert all(c < 0.2 * p for c, p in zip(corr_err, plain_err))
    assert corr_err[-1] < 1e-3


def test_output_inside_segments_equals_finer_segments_for_a_constant_system() -> None:
    M, K = chain(5)
    P = np.arange(1.0, 6.0) * 10
    coarse = np.linspace(0, 1, 6)
    fine = np.linspace(0, 1, 51)
    a = integrate(ConstantSystem(M=M, K=K, load=P), coarse, "undeformed", t_eval=fine)
    b = integrate(ConstantSystem(M=M, K=K, load=P), fine, "undeformed")
    assert np.allclose(a.z, b.z, rtol=0, atol=1e-13 * np.max(np.abs(b.z)))
    assert np.allclose(a.zdot, b.zdot, rtol=0, atol=1e-12 * np.max(np.abs(b.zdot)))


@pytest.mark.parametrize("load_rule", ["constant", "linear"])
def test_quasi_static_limit_with_varying_stiffness(load_rule: str) -> None:
    M = np.diag([10.0, 5.0])

    def mats(t: float) -> SegmentMatrices:
        s = t / 50.0
        K = np.array([[4e4 * (1 + s), -1e4], [-1e4, 1e4 * (1 + 2 * s)]])
        return SegmentMatrices(M=M, K=K, P=np.array([0.0, 2e3 * s]))

    system = FunctionSystem(n_dof=2, func=mats)
    t = np.linspace(0, 50, 2501)
    r = integrate(system, t, "static", hold="midpoint", load=load_rule)
    qs = np.array([np.linalg.solve(mats(x).K, mats(x).P) for x in t])
    rate = np.max(np.abs(np.gradient(qs, t, axis=0)))
    omega = np.sqrt(sla.eigh(mats(0).K, M, eigvals_only=True))
    dt = t[1] - t[0]
    assert omega[-1] * dt < 2.0
    # Tolerance: the adiabatic lag of an undamped system started at rest in equilibrium is at
    # most rate/omega_min (x2 margin); the staircase of held values adds kicks of size
    # rate*dt per segment whose phasor sum is bounded by rate*dt / (2 sin(omega dt / 2)), about
    # rate/omega_min for omega dt < 2.
    tol = 2 * rate / omega[0] + rate * dt / (2 * np.sin(omega[0] * dt / 2))
    err = np.max(np.abs(r.z - qs))
    assert err <= tol, (err, tol)
    # and the limit itself: the lag is small against the static deflection
    assert err <= 0.05 * np.max(np.abs(qs))


def test_bad_arguments_are_named() -> None:
    system = ConstantSystem(M=[[1.0]], K=[[1.0]], load=[1.0])
    with pytest.raises(TypeError, match="unknown option"):
        integrate(system, [0, 1], "static", n_mode=1)
    with pytest.raises(ModelError, match="unknown solver"):
        integrate(system, [0, 1], "static", solver="rk4")
    with pytest.raises(ModelError, match="strictly increasing"):
        integrate(system, [0, 1, 1], "static")
    with pytest.raises(ModelError, match="damping_ratio"):
        integrate(system, [0, 1], "static", damping_ratio=1.2)
    with pytest.raises(ModelError, match="shape"):
        SegmentMatrices(M=np.eye(2), K=np.eye(3), P=np.zeros(2))
    with pytest.raises(ModelError, match="initial state"):
        integrate(system, [0, 1], "sagged")


@pytest.mark.parametrize("uniform", [False, True])
def test_compiled_samples_equal_the_transition_coefficients(uniform: bool) -> None:
    """The compiled sample kernel (flexdyn.ked.modal_samples) against the numpy coefficients of
    `duhamel_coefficients` / `ramp_coefficients`, on both sides of the series limit
    (omega tau = 0.5), damped and undamped, with a ramp load: equal to round-off (1e-12 of the
    response scale; the two sum the same terms in a different order)."""
    from flexdyn.ked.modal import duhamel_coefficients, ramp_coefficients
    from flexdyn.ked.modal_samples import modal_samples

    rng = np.random.default_rng(3)
    omega = np.array([0.0, 1e-3, 2.0, 40.0, 900.0])
    zeta = np.array([0.0, 0.3, 0.05, 0.0, 0.9])
    taus = np.concatenate([[0.0], np.geomspace(1e-6, 0.2, 40)])
    if uniform:  # the recurrence from sample to sample (re-anchored every 32: 200 spans six anchors)
        taus = np.linspace(0.0, 0.2, 200)
    eta0, etadot0, p, r = (rng.standard_normal(len(omega)) for _ in range(4))
    eta, etadot, etaddot = modal_samples(omega, zeta, taus, eta0, etadot0, p, r)
    a_zz, a_zv, a_zp, a_vz, a_vv, a_vp = duhamel_coefficients(omega[None, :], zeta[None, :], taus[:, None])
    e_r, d_r = ramp_coefficients(omega[None, :], zeta[None, :], taus[:, None])
    ref = a_zz * eta0 + a_zv * etadot0 + a_zp * p + e_r * r
    ref_v = a_vz * eta0 + a_vv * etadot0 + a_vp * p + d_r * r
    ref_a = p + r * taus[:, None] - 2 * zeta * omega * ref_v - omega**2 * ref
    for got, want in ((eta, ref), (etadot, ref_v), (etaddot, ref_a)):
        scale = np.max(np.abs(want), axis=0) + 1.0
        assert np.all(np.abs(got - want) <= 1e-12 * scale)
    eta_c, _, _ = modal_samples(omega, zeta, taus, eta0, etadot0, p, None)  # constant load
    assert np.all(np.abs(eta_c - (a_zz * eta0 + a_zv * etadot0 + a_zp * p)) <= 1e-12 * (np.max(np.abs(ref), axis=0) + 1.0))

"""Validation cases of the KED time integrators (flexdyn.ked).

Every tolerance is derived in a comment: round-off bounds for the exact modal-Duhamel steps,
the period error of Newmark's average acceleration ``(omega h)^2 / 12`` for the cross-checks,
and the adiabatic and staircase bounds for the quasi-static limit.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from flexdyn.fem.assembly import assemble
from flexdyn.fem.frame2d import element_matrices
from flexdyn.ked import ConstantSystem, integrate
from flexdyn.validation.registry import Check, case

FloatArray = NDArray[np.float64]
EPS = float(np.finfo(float).eps)

# a steel cantilever of square hollow section (chosen for the cases), SI
CANTILEVER = {"L": 2.0, "E": 2.06e11, "A": 2.0e-3, "I": 3.0e-6, "rho": 7850.0}
BETA_L = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613, 10.99554073487547])


def cantilever(n_el: int = 10) -> tuple[FloatArray, FloatArray, int]:
    """Clamped-free frame2d cantilever along x: dense reduced M (kg), K (N/m), tip-v DOF index."""
    c = CANTILEVER
    x = np.linspace(0.0, c["L"], n_el + 1)
    xy = np.column_stack([x, np.zeros_like(x)])
    K_e, M_e = element_matrices(xy[:-1], xy[1:], c["E"], c["A"], c["I"], c["rho"])
    dofs = np.array([[3 * i, 3 * i + 1, 3 * i + 2, 3 * i + 3, 3 * i + 4, 3 * i + 5] for i in range(n_el)])
    n = 3 * (n_el + 1)
    K = assemble(n, dofs, K_e).toarray()[3:, 3:]
    M = assemble(n, dofs, M_e).toarray()[3:, 3:]
    return M, K, n - 3 - 2  # v of the last node in the reduced numbering


@case("ked-sdof-step")
def sdof_step() -> list[Check]:
    """Single DOF (1000 kg, 1e6 N/m) under a step load of 1 kN from rest, 20 periods, 200
    segments: the modal solver must match ``z = P/k (1 - e^{-zeta w t}(cos w_d t + ...))`` to
    round-off, undamped and with zeta = 0.05; Newmark within its period error."""
    m, k, P = 1000.0, 1.0e6, 1.0e3
    w = np.sqrt(k / m)
    T = 20 * 2 * np.pi / w
    n_seg = 200
    t = np.linspace(0.0, T, n_seg + 1)
    t_eval = np.linspace(0.0, T, 2001)
    system = ConstantSystem(M=[[m]], K=[[k]], load=[P])
    checks = []
    for zeta in (0.0, 0.05):
        wd = w * np.sqrt(1 - zeta**2)
        e = np.exp(-zeta * w * t_eval)
        ref = P / k * (1 - e * (np.cos(wd * t_eval) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t_eval)))
        r = integrate(system, t, "undeformed", t_eval=t_eval, damping_ratio=zeta)
        err = float(np.max(np.abs(r.z[:, 0] - ref)) / (P / k))
        # round-off: a few eps per exact step, accumulated linearly over 200 steps -> 200*10*eps
        checks.append(Check(case="ked-sdof-step", quantity=f"modal max |z - closed form| / (P/k), zeta={zeta}", computed=err, reference=0.0, tolerance=n_seg * 10 * EPS, scale=1.0))
    # Newmark (average acceleration), 20 sub-steps per segment: the phase error after time T is
    # w T (w h)^2 / 12, which bounds |z - ref| / (P/k) (amplitude P/k, no amplitude error).
    sub = 20
    h = T / n_seg / sub
    r = integrate(system, t, "undeformed", solver="newmark", substeps=sub)
    ref = P / k * (1 - np.cos(w * t))
    err = float(np.max(np.abs(r.z[:, 0] - ref)) / (P / k))
    bound = w * T * (w * h) ** 2 / 12
    checks.append(Check(case="ked-sdof-step", quantity="newmark max |z - closed form| / (P/k) vs w T (w h)^2/12", computed=err, reference=0.0, tolerance=1.1 * bound, scale=1.0))
    return checks


def _tip_closed_form(M: FloatArray, K: FloatArray, P: FloatArray, tip: int, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    lam, phi = sla.eigh(K, M)
    w = np.sqrt(lam)
    a = phi[tip] * (phi.T @ P) / lam  # static participation of each mode at the tip, m
    return (1 - np.cos(np.outer(t, w))) @ a, w, a


@case("ked-cantilever-suddenly-loaded")
def cantilever_suddenly_loaded() -> list[Check]:
    """Steel cantilever (L = 2 m, 10 frame2d elements) under a tip load of 1 kN applied at t = 0,
    two periods of the first mode. The tip response is compared with (a) the FE modal closed form
    ``sum_n phi_n,tip phi_n^T P / w_n^2 (1 - cos w_n t)`` (modal solver: round-off; Newmark:
    period error), and (b) the Euler-Bernoulli continuum, ``sum_n 4 P L^3 / (EI (beta_n L)^4)
    (1 - cos w_n t)`` over 4 modes plus the static remainder of the others."""
    c = CANTILEVER
    M, K, tip = cantilever(10)
    P = np.zeros(len(M))
    P[tip] = -1.0e3
    system = ConstantSystem(M=M, K=K, load=P)
    EI, rhoA, L = c["E"] * c["I"], c["rho"] * c["A"], c["L"]
    w_cont = BETA_L**2 * np.sqrt(EI / (rhoA * L**4))
    T = 2 * 2 * np.pi / w_cont[0]
    n_seg = 100
    t = np.linspace(0.0, T, n_seg + 1)
    t_eval = np.linspace(0.0, T, 801)
    static = P[tip] * L**3 / (3 * EI)
    ref_fe, w_fe, a_fe = _tip_closed_form(M, K, P, tip, t_eval)
    checks = []
    r = integrate(system, t, "undeformed", t_eval=t_eval)
    err = float(np.max(np.abs(r.z[:, tip] - ref_fe)) / abs(static))
    # round-off: cond(K) ~ 1e8 enters the eigenvectors, but the response is a sum of bounded
    # modal terms; allow 1e3 * n_seg * eps relative to the static tip deflection
    checks.append(Check(case="ked-cantilever-suddenly-loaded", quantity="modal tip |z - FE modal closed form| / static", computed=err, reference=0.0, tolerance=1e3 * n_seg * EPS, scale=1.0))

    # (b) continuum: the first 4 modes dynamic, the others static (their oscillation is bounded
    # by their static remainder R); the FE frequency errors dw_n shift the phase by dw_n T.
    a_cont = 4 * P[tip] * L**3 / (EI * BETA_L**4)
    remainder = static - a_cont.sum()
    ref_cont = (1 - np.cos(np.outer(t_eval, w_cont))) @ a_cont + remainder
    # the FE spectrum also holds axial modes (the first near 4000 rad/s): match each bending
    # frequency with its nearest FE frequency
    nearest = np.array([w_fe[np.argmin(np.abs(w_fe - wc))] for wc in w_cont])
    dw = np.abs(nearest - w_cont)
    tol_cont = (np.sum(np.abs(a_cont) * dw * T) + 2 * abs(remainder)) / abs(static)
    err = float(np.max(np.abs(r.z[:, tip] - ref_cont)) / abs(static))
    checks.append(Check(case="ked-cantilever-suddenly-loaded", quantity="modal tip |z - Euler-Bernoulli modal sum| / static", computed=err, reference=0.0, tolerance=tol_cont, scale=1.0))
    checks.append(Check(case="ked-cantilever-suddenly-loaded", quantity="FE first frequency, rad/s", computed=float(w_fe[0]), reference=float(w_cont[0]), tolerance=1e-5))
    peak = float(np.min(r.z[:, tip]) / static)
    # dynamic amplification of a suddenly applied load: 2 for a single mode; the higher modes
    # (remainder ~ 3 % of the static deflection) shift it by at most their share
    checks.append(Check(case="ked-cantilever-suddenly-loaded", quantity="peak tip deflection / static (dynamic amplification)", computed=peak, reference=2.0, tolerance=abs(2 * remainder / static) + 0.01))

    # Newmark with 40 sub-steps per segment: per mode the phase error is w T (w h)^2 / 12, capped
    # at the full swing 2 |a_n| for modes with w h ~ 1.
    sub = 40
    h = T / n_seg / sub
    rn = integrate(system, t, "undeformed", solver="newmark", substeps=sub)
    ref_b = _tip_closed_form(M, K, P, tip, t)[0]
    bound = np.sum(np.abs(a_fe) * np.minimum(2.0, w_fe * T * (w_fe * h) ** 2 / 12)) / abs(static)
    err = float(np.max(np.abs(rn.z[:, tip] - ref_b)) / abs(static))
    checks.append(Check(case="ked-cantilever-suddenly-loaded", quantity="newmark tip |z - FE modal closed form| / static", computed=err, reference=0.0, tolerance=1.1 * bound, scale=1.0))
    return checks


@case("ked-quasi-static-limit")
def quasi_static_limit() -> list[Check]:
    """The cantilever's tip load ramps from 0 to 1 kN over 100 first-mode periods, starting from
    static equilibrium: the response must stay within the derived dynamic bounds of K^-1 P(t),
    for the seed's held (staircase) load and for the linear (first-order hold) load."""
    M, K, tip = cantilever(8)
    n = len(M)
    lam, phi = sla.eigh(K, M)
    w = np.sqrt(lam)
    P_end = np.zeros(n)
    P_end[tip] = -1.0e3
    T = 100 * 2 * np.pi / w[0]
    system = ConstantSystem(M=M, K=K, load=lambda s: P_end * (s / T))
    n_seg = 400
    dt = T / n_seg
    t = np.linspace(0.0, T, n_seg + 1)
    qs = np.outer(t / T, np.linalg.solve(K, P_end))[:, tip]
    static_end = abs(qs[-1])
    r_n = phi.T @ P_end / T  # modal load rates, N/s
    tip_amp = np.abs(phi[tip])
    # adiabatic lag of each mode started in equilibrium: |eta - eta_qs| <= r / w^3 (x2 margin)
    lag = 2 * np.sum(tip_amp * np.abs(r_n) / w**3)
    # staircase: kicks r dt / w^2 per segment, phasor sum <= kick / |2 sin(w dt / 2)|, plus the
    # half-step lag r dt / (2 w^2) of the held value
    with np.errstate(divide="ignore"):
        stair = np.sum(tip_amp * np.abs(r_n) * dt / w**2 * (1 / np.abs(2 * np.sin(w * dt / 2)) + 0.5))
    checks = []
    rules: tuple[tuple[Literal["constant", "linear"], float], ...] = (("constant", lag + stair), ("linear", lag))
    for load, tol in rules:
        r = integrate(system, t, "static", load=load)
        err = float(np.max(np.abs(r.z[:, tip] - qs)) / static_end)
        checks.append(Check(case="ked-quasi-static-limit", quantity=f"max |z_tip - (K^-1 P)_tip| / final static, load={load}", computed=err, reference=0.0, tolerance=tol / static_end, scale=1.0))
    return checks


@case("ked-energy")
def energy() -> list[Check]:
    """Constant M, K, no damping: the cantilever released from a static tip deflection with the
    load kept on and an initial velocity. ``E = v^T M v / 2 + z^T K z / 2 - P^T z`` must be
    conserved to round-off by both the modal-Duhamel steps (exact) and Newmark's average
    acceleration (an exact quadratic invariant of the trapezoidal rule)."""
    M, K, tip = cantilever(10)
    n = len(M)
    rng = np.random.default_rng(5)
    P = np.zeros(n)
    P[tip] = -500.0
    z0 = np.linalg.solve(K, 2 * P)
    v0 = rng.standard_normal(n) * 1e-3
    lam = sla.eigh(K, M, eigvals_only=True)
    T = 5 * 2 * np.pi / np.sqrt(lam[0])
    n_seg = 500
    t = np.linspace(0.0, T, n_seg + 1)
    checks = []
    runs: tuple[tuple[str, dict[str, Any]], ...] = (("modal", {}), ("newmark", {"substeps": 2}))
    for solver, opts in runs:
        r = integrate(ConstantSystem(M=M, K=K, load=P), t, z0, v0, solver=solver, **opts)
        E = 0.5 * np.einsum("ti,ij,tj->t", r.zdot, M, r.zdot) + 0.5 * np.einsum("ti,ij,tj->t", r.z, K, r.z) - r.z @ P
        scale = 0.5 * v0 @ M @ v0 + 0.5 * z0 @ K @ z0 + abs(P @ z0)
        drift = float(np.max(np.abs(E - E[0])) / scale)
        # round-off: ~n eps per step in the quadratic forms, accumulated over the steps taken
        tol = r.stats.steps * n * 10 * EPS
        checks.append(Check(case="ked-energy", quantity=f"{solver} max |E - E0| / E scale", computed=drift, reference=0.0, tolerance=tol, scale=1.0))
    return checks


@case("ked-modal-vs-newmark")
def modal_vs_newmark() -> list[Check]:
    """KED of examples/hydraulic_boom.toml (lifting, everything flexible, 40 segments): the
    modal-Duhamel and Newmark solvers integrate the same frozen structures and loads, so they
    differ only by Newmark's time discretization. Its period error ``(w h)^2 / 12`` per radian,
    accumulated over the run's duration T, bounds the difference of the tip's dynamic deviation,
    relative to its amplitude, by ``w1 T (w1 h)^2 / 12`` (w1: highest first-mode frequency along
    the motion). Both run with 2 % modal damping: the drive starts and stops with an acceleration
    step that also rings the stiff axial modes of the arm (hundreds of Hz), which an undamped
    Newmark run resolves only for h << 1 ms; damped, they die out in both solvers within a few
    milliseconds and the comparison is about the low modes, where the bound applies. Halving h
    must quarter the difference."""
    from pathlib import Path

    from flexdyn.ked.options import KedOptions
    from flexdyn.ked.simulate import simulate_ked
    from flexdyn.model.mechanism_loader import load_mechanism
    from flexdyn.rigid import solve_rigid_motion

    path = Path(__file__).resolve().parents[3] / "examples" / "hydraulic_boom.toml"
    mech = load_mechanism(path)
    rigid = solve_rigid_motion(mech, "lifting")
    point = rigid.case.end_effector
    zeta = 0.02
    # the two solvers integrate the same 40 frozen segments: their difference is the subject, not
    # the segments' own error against the moving structure, so the self-check is off
    ref = simulate_ked(mech, "lifting", KedOptions(flexible="all", n_segments=40, damping_ratio=zeta, check="off"),
                       rigid=rigid)
    dyn = ref[f"dynamic_deviation:{point}"]
    amplitude = float(np.max(np.abs(dyn)))
    seg_dt = float(rigid.time[-1] - rigid.time[0]) / int(ref.meta["n_segments"])
    w1 = 2 * np.pi * float(np.max(ref["frequency:1"]))
    T = float(rigid.time[-1] - rigid.time[0])
    errors = []
    for sub in (30, 60):
        nm = simulate_ked(mech, "lifting", KedOptions(flexible="all", n_segments=40, solver="newmark", substeps=sub,
                                                           damping_ratio=zeta, check="off"), rigid=rigid)
        errors.append(float(np.max(np.abs(nm[f"dynamic_deviation:{point}"] - dyn)) / amplitude))
    h = seg_dt / 60
    bound = w1 * T * (w1 * h) ** 2 / 12
    return [
        Check(case="ked-modal-vs-newmark", quantity=f"max |dev_newmark - dev_modal| / amplitude at {point}, h = {h * 1e3:.2g} ms", computed=errors[1], reference=0.0, tolerance=bound, scale=1.0),
        # second order: error ratio 4 when h halves; +-15 % for the pre-asymptotic higher modes
        Check(case="ked-modal-vs-newmark", quantity="Newmark error ratio h / (h/2) (order 2: 4)", computed=errors[0] / errors[1], reference=4.0, tolerance=0.15),
    ]

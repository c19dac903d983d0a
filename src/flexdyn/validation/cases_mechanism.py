"""Validation of planar mechanism kinematics and rigid-body inverse dynamics.

Cases
-----
``fourbar-kinematics``
    Crank-rocker four-bar with a non-uniform crank motion; coupler and rocker angles, angular
    velocities and accelerations against Freudenstein's closed form (positions) and the
    differentiated loop equation solved by Cramer's rule (rates).
``slider-crank-kinematics``
    Offset slider-crank; piston position, velocity and acceleration against the closed form
    ``x = r cos(phi) + sqrt(L^2 - (r sin(phi) - e)^2)`` and its derivatives.
``inverse-dynamics-power``
    Driver (and external-force) power against d/dt(kinetic + potential energy), pointwise by
    fourth-order differences of the energy and over the whole motion (work against energy
    change).
``static-equilibrium-virtual-work``
    Cylinder force of a boom at rest against virtual work, ``F = -dV/dl`` (tension positive),
    with dV/dl by central differences of V over poses assembled at l +- delta.

The models are built in code as parsed-TOML dictionaries, so the loader is exercised too.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.kinematics.planar import KinematicsOptions, compile_system, iterate_motion, point_trajectory
from flexdyn.model.mechanism import Mechanism
from flexdyn.model.mechanism_loader import mechanism_from_dict
from flexdyn.rigid.dynamics import build_mass_model, energies
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.validation.registry import Check, case

FloatArray = NDArray[np.float64]
NEWTON_TOL = KinematicsOptions().position_tolerance  # relative to the mechanism size
EPS = float(np.finfo(float).eps)

# -- four-bar ----------------------------------------------------------------------------------
FB = {"a": 0.10, "b": 0.35, "c": 0.30, "d": 0.35}  # crank, coupler, rocker, ground (m)
FB_CRANK = "1.0 + 5*t + 0.8*sin(3*t)"  # crank angle, rad: non-uniform, so alpha2 != 0


def _circle_intersection(p: tuple[float, float], r1: float, q: tuple[float, float], r2: float) -> tuple[float, float]:
    dx, dy = q[0] - p[0], q[1] - p[1]
    d = math.hypot(dx, dy)
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    mx, my = p[0] + a * dx / d, p[1] + a * dy / d
    return mx - h * dy / d, my + h * dx / d


def fourbar_dict(crank_expression: str = FB_CRANK, t_end: float = 2.0, dt: float = 0.01) -> dict[str, Any]:
    """The four-bar validation model as parsed TOML.

    The file pose has the crank at 0.8 rad while the driver starts at 1.0 rad, so the initial
    assembly (Newton from the file pose) is part of what is validated.
    """
    a, b, c, d = FB["a"], FB["b"], FB["c"], FB["d"]
    th0 = 0.8
    B = (a * math.cos(th0), a * math.sin(th0))
    C = _circle_intersection(B, b, (d, 0.0), c)
    return {
        "mechanism": {"name": "fourbar-validation"},
        "points": {"A": [0.0, 0.0], "B": list(B), "C": list(C), "D": [d, 0.0]},
        "bodies": {
            "crank": {"points": ["A", "B"], "mass": 1.0, "inertia": 1e-3},
            "coupler": {"points": ["B", "C"], "mass": 2.0, "inertia": 2e-2},
            "rocker": {"points": ["C", "D"], "mass": 1.5, "inertia": 1.1e-2},
        },
        "joints": {
            "A": {"point": "A", "bodies": ["crank"], "reference": "B"},
            "B": {"point": "B", "bodies": ["crank", "coupler"]},
            "C": {"point": "C", "bodies": ["coupler", "rocker"]},
            "D": {"point": "D", "bodies": ["rocker"]},
        },
        "cases": {
            "run": {
                "t_end": t_end,
                "dt": dt,
                "end_effector": "C",
                "drive": {"A": {"kind": "expression", "expression": crank_expression}},
            }
        },
    }


def freudenstein(th2: FloatArray, w2: FloatArray, a2: FloatArray, branch: float) -> dict[str, FloatArray]:
    """Closed-form coupler (3) and rocker (4) angles, rates and accelerations of the four-bar
    ``a e^{i th2} + b e^{i th3} - c e^{i th4} - d = 0``.

    Positions: Freudenstein's equation in half-angle form; ``branch`` = +-1 picks the assembly.
    Rates: the loop equation differentiated once and twice, solved by Cramer's rule.
    """
    a, b, c, d = FB["a"], FB["b"], FB["c"], FB["d"]
    K1, K2, K3 = d / a, d / c, (a * a - b * b + c * c + d * d) / (2 * a * c)
    A = np.cos(th2) - K1 - K2 * np.cos(th2) + K3
    B = -2 * np.sin(th2)
    C = K1 - (K2 + 1) * np.cos(th2) + K3
    th4 = 2 * np.arctan2(-B + branch * np.sqrt(B * B - 4 * A * C), 2 * A)
    # coupler angle from the loop: b e^{i th3} = c e^{i th4} + d - a e^{i th2}
    th3 = np.arctan2(c * np.sin(th4) - a * np.sin(th2), c * np.cos(th4) + d - a * np.cos(th2))
    # velocities: i(a w2 e2 + b w3 e3 - c w4 e4) = 0 -> [b e3, -c e4] [w3, w4] = -a w2 e2 (complex)
    det = b * c * np.sin(th4 - th3)  # of the real 2x2 system below

    def solve(rhs_x: FloatArray, rhs_y: FloatArray) -> tuple[FloatArray, FloatArray]:
        # columns: (-b sin3, b cos3) for x3 and (c sin4, -c cos4) for x4
        m11, m12 = -b * np.sin(th3), c * np.sin(th4)
        m21, m22 = b * np.cos(th3), -c * np.cos(th4)
        D = m11 * m22 - m12 * m21
        return (rhs_x * m22 - m12 * rhs_y) / D, (m11 * rhs_y - m21 * rhs_x) / D

    w3, w4 = solve(a * w2 * np.sin(th2), -a * w2 * np.cos(th2))
    rx = a * a2 * np.sin(th2) + a * w2**2 * np.cos(th2) + b * w3**2 * np.cos(th3) - c * w4**2 * np.cos(th4)
    ry = -a * a2 * np.cos(th2) + a * w2**2 * np.sin(th2) + b * w3**2 * np.sin(th3) - c * w4**2 * np.sin(th4)
    al3, al4 = solve(rx, ry)
    del det
    return {"th3": th3, "th4": th4, "w3": w3, "w4": w4, "al3": al3, "al4": al4}


def _wrap(angle: FloatArray) -> FloatArray:
    return np.asarray((angle + np.pi) % (2 * np.pi) - np.pi)


def _condition_factor(mech: Mechanism, q: FloatArray) -> float:
    """Largest condition number of the scaled constraint Jacobian over the motion (every 10th
    sample): error amplification from the Newton residual to positions and rates."""
    system = compile_system(mech, mech.case(None))
    worst = 1.0
    for qk in q[::10]:
        J = (system.jacobian(qk) / system.row_scale[:, None]) * system.col_scale[None, :]
        worst = max(worst, float(np.linalg.cond(J)))
    return worst


@case("fourbar-kinematics")
def fourbar_kinematics() -> list[Check]:
    """Four-bar angles, rates and accelerations vs the closed form over 2 s (about 2 crank turns).

    Tolerance: Newton stops at a residual of NEWTON_TOL * L; the linear solves for the rates
    amplify the residual and the rounding (eps * 1e3 for the assembly of the right-hand sides)
    by at most the condition number kappa of the scaled Jacobian, so each relative error must
    be below 10 * kappa * (NEWTON_TOL + 1e3 eps).
    """
    mech = mechanism_from_dict(fourbar_dict())
    motion = solve_rigid_motion(mech)
    t = motion.time
    from flexdyn.model.expression import Expression

    th2, w2, a2 = Expression(text=FB_CRANK).evaluate(t)
    B = motion.point_position("B", "coupler")
    C = motion.point_position("C", "coupler")
    D = np.asarray([FB["d"], 0.0])
    th3_num = np.arctan2(C[:, 1] - B[:, 1], C[:, 0] - B[:, 0])
    th4_num = np.arctan2(C[:, 1] - D[1], C[:, 0] - D[0])
    # the assembly branch: the sign that matches the initial pose
    ref_p = freudenstein(th2, w2, a2, +1.0)
    ref_m = freudenstein(th2, w2, a2, -1.0)
    ref = ref_p if abs(_wrap(ref_p["th4"][:1] - th4_num[:1]))[0] < abs(_wrap(ref_m["th4"][:1] - th4_num[:1]))[0] else ref_m
    _, qd_c, qdd_c = motion.body_state("coupler")
    _, qd_r, qdd_r = motion.body_state("rocker")
    kappa = _condition_factor(mech, motion.q)
    tol = 10 * kappa * (NEWTON_TOL + 1e3 * EPS)
    name = "fourbar-kinematics"

    def rel(num: FloatArray, exact: FloatArray, angle: bool = False) -> tuple[float, float]:
        diff = _wrap(num - exact) if angle else num - exact
        scale = math.pi if angle else float(np.max(np.abs(exact)))
        return float(np.max(np.abs(diff))), scale

    checks = []
    for label, num, exact, angle in (
        ("coupler angle th3 max error, rad (scale pi)", th3_num, ref["th3"], True),
        ("rocker angle th4 max error, rad (scale pi)", th4_num, ref["th4"], True),
        ("coupler rate w3 max error, rad/s (scale max|w3|)", qd_c[:, 2], ref["w3"], False),
        ("rocker rate w4 max error, rad/s (scale max|w4|)", qd_r[:, 2], ref["w4"], False),
        ("coupler acceleration al3 max error, rad/s^2 (scale max|al3|)", qdd_c[:, 2], ref["al3"], False),
        ("rocker acceleration al4 max error, rad/s^2 (scale max|al4|)", qdd_r[:, 2], ref["al4"], False),
    ):
        err, scale = rel(num, exact, angle)
        checks.append(Check(case=name, quantity=label, computed=err, reference=0.0, tolerance=tol, scale=scale))
    return checks


# -- slider-crank --------------------------------------------------------------------------------
SC = {"r": 0.08, "L": 0.25, "e": 0.02}
SC_CRANK = "pi/2 + 40*t^2 - 20*t^3"


def slider_crank_dict(t_end: float = 0.5, dt: float = 0.002, with_force: bool = False) -> dict[str, Any]:
    """Offset slider-crank as parsed TOML: crank O-B, rod B-P, piston on the line y = e."""
    r, L, e = SC["r"], SC["L"], SC["e"]
    phi_file = math.pi / 2 + 0.2  # the file pose; the driver starts at pi/2 (assembly moves it)
    B = (r * math.cos(phi_file), r * math.sin(phi_file))
    xP = B[0] + math.sqrt(L * L - (B[1] - e) ** 2)
    data: dict[str, Any] = {
        "mechanism": {"name": "slider-crank-validation"},
        "points": {"O": [0.0, 0.0], "B": list(B), "P": [xP, e]},
        "bodies": {
            "crank": {"points": ["O", "B"], "mass": 1.5, "inertia": 2e-3, "com": [0.4 * B[0], 0.4 * B[1]]},
            "rod": {"points": ["B", "P"], "mass": 0.8, "inertia": 4.5e-3},
            "piston": {"points": ["P"], "mass": 0.6, "inertia": 3e-4, "com": "P"},
        },
        "joints": {
            "O": {"point": "O", "bodies": ["crank"], "reference": "B"},
            "B": {"point": "B", "bodies": ["crank", "rod"]},
            "P": {"point": "P", "bodies": ["rod", "piston"]},
            "guide": {"type": "slider", "point": "P", "bodies": ["piston"], "direction": [1.0, 0.0]},
        },
        "cases": {
            "run": {
                "t_end": t_end,
                "dt": dt,
                "end_effector": "P",
                "drive": {"O": {"kind": "expression", "expression": SC_CRANK}},
            }
        },
    }
    if with_force:
        data["forces"] = {
            "gas": {
                "point": "P",
                "vector": [-200.0, 30.0],
                "scale": {"kind": "table", "times": [0.0, 0.2, 0.5], "values": [0.0, 1.0, 0.3], "interpolation": "cubic"},
            }
        }
    return data


def slider_crank_closed_form(phi: FloatArray, w: FloatArray, al: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Piston position, velocity and acceleration of the offset slider-crank, m, m/s, m/s^2."""
    r, L, e = SC["r"], SC["L"], SC["e"]
    s = r * np.sin(phi) - e
    s1 = r * np.cos(phi) * w
    s2 = -r * np.sin(phi) * w**2 + r * np.cos(phi) * al
    root = np.sqrt(L * L - s * s)
    root1 = -s * s1 / root
    root2 = -(s1**2 + s * s2) / root - (s * s1) ** 2 / root**3
    x = r * np.cos(phi) + root
    v = -r * np.sin(phi) * w + root1
    a = -r * np.cos(phi) * w**2 - r * np.sin(phi) * al + root2
    return x, v, a


@case("slider-crank-kinematics")
def slider_crank_kinematics() -> list[Check]:
    """Piston motion vs the closed form; tolerance derived as in ``fourbar-kinematics``."""
    mech = mechanism_from_dict(slider_crank_dict())
    motion = solve_rigid_motion(mech)
    from flexdyn.model.expression import Expression

    phi, w, al = Expression(text=SC_CRANK).evaluate(motion.time)
    x, v, a = slider_crank_closed_form(phi, w, al)
    q, qd, qdd = motion.body_state("piston")
    kappa = _condition_factor(mech, motion.q)
    tol = 10 * kappa * (NEWTON_TOL + 1e3 * EPS)
    name = "slider-crank-kinematics"
    out = []
    for label, num, exact in (
        ("piston position max error, m (scale max|x|)", q[:, 0], x),
        ("piston velocity max error, m/s (scale max|v|)", qd[:, 0], v),
        ("piston acceleration max error, m/s^2 (scale max|a|)", qdd[:, 0], a),
    ):
        out.append(
            Check(case=name, quantity=label, computed=float(np.max(np.abs(num - exact))), reference=0.0, tolerance=tol,
                  scale=float(np.max(np.abs(exact))))
        )
    return out


def rotating_guide_dict(
    omega: float = 1.5, r0: float = 0.6, rate: float = 0.3, t_end: float = 2.0, dt: float = 0.01
) -> dict[str, Any]:
    """An arm turning about O at ``omega`` (rad/s) carrying a slider (a guide on a moving body),
    pushed outwards from ``r0`` (m) at ``rate`` (m/s) by a cylinder from the ground point O."""
    return {
        "mechanism": {"name": "rotating-guide"},
        "points": {"O": [0.0, 0.0], "E": [2.0, 0.0], "P": [r0, 0.0]},
        "bodies": {
            "arm": {"points": ["O", "E"], "mass": 4.0, "inertia": 1.5, "com": [1.0, 0.0]},
            "slider": {"points": ["P"], "mass": 2.5, "inertia": 0.05, "com": "P"},
        },
        "joints": {
            "O": {"point": "O", "bodies": ["arm"], "reference": "E"},
            "guide": {"type": "slider", "point": "P", "bodies": ["slider", "arm"], "direction": [1.0, 0.0]},
        },
        "cylinders": {"push": {"from": "O", "from_body": "ground", "to": "P", "bore": 0.05, "rod": 0.03,
                               "min_length": 0.2, "stroke": 1.5, "dead_volume_cap": 1e-5, "dead_volume_rod": 1e-5}},
        "cases": {"run": {"t_end": t_end, "dt": dt, "end_effector": "P", "gravity": [0.0, 0.0],
                          "drive": {"O": {"kind": "linear", "start": 0.0, "rate": omega},
                                    "push": {"kind": "linear", "start": r0, "rate": rate}}}},
    }


# -- hydraulic boom -----------------------------------------------------------------------------
def boom_dict(drive: dict[str, Any] | None = None, t_end: float = 4.0, dt: float = 0.01) -> dict[str, Any]:
    """A steel box arm pinned at O, cylinder F-C, 500 kg payload at the tip T."""
    case: dict[str, Any] = {"t_end": t_end, "dt": dt, "end_effector": "T"}
    if drive is None:
        case["locked"] = ["lift"]
    else:
        case["drive"] = drive
    return {
        "mechanism": {"name": "boom-validation"},
        "points": {"O": [0.0, 0.0], "F": [0.6, -0.9], "C": [1.5, 0.0], "T": [4.0, 0.0]},
        "materials": {"steel": {"E": 206e9, "nu": 0.3, "rho": 7850.0}},
        "sections": {"box": {"type": "hollow_rectangle", "height": 0.3, "width": 0.2, "thickness": 0.01}},
        "bodies": {
            "arm": {"type": "member", "segments": [["O", "C"], ["C", "T"]], "section": "box", "material": "steel",
                    "extra_masses": [{"point": "C", "mass": 40.0}]},
        },
        "joints": {"O": {"point": "O", "bodies": ["arm"]}},
        "cylinders": {
            "lift": {"from": "F", "to": "C", "bore": 0.16, "rod": 0.1, "min_length": 1.0, "stroke": 0.8, "rod_mass": 25.0,
                     "dead_volume_cap": 5e-4, "dead_volume_rod": 4e-4}
        },
        "payloads": {"load": {"point": "T", "mass": 500.0}},
        "cases": {"run": case},
    }


BOOM_L0 = math.dist((0.6, -0.9), (1.5, 0.0))


def _power_checks(name: str, label: str, motion: Any) -> list[Check]:
    """Pointwise power balance against a fourth-order central difference of the energy
    ``(-E[k+2] + 8 E[k+1] - 8 E[k-1] + E[k-2]) / (12 h)`` (interior samples).

    Tolerance: the stencil's truncation error is h^4/30 |E^(5)|; E^(5) is estimated by fifth
    differences of the sampled energy, and the tolerance is 3 times the largest such error,
    relative to max |P|, plus the rounding of the stencil (eps max|E| / h) and the solver floor
    1e-9.
    """
    t = motion.time
    h = float(t[1] - t[0])
    E = motion.kinetic + motion.potential
    P = motion.driver_power + motion.external_power
    dE = (-E[4:] + 8 * E[3:-1] - 8 * E[1:-3] + E[:-4]) / (12 * h)
    err = float(np.max(np.abs(dE - P[2:-2])))
    scale = float(np.max(np.abs(P)))
    fifth = np.abs(np.diff(E, 5)) / h**5
    truncation = h**4 / 30 * float(np.max(fifth)) if len(fifth) else 0.0
    rounding = 10 * EPS * float(np.max(np.abs(E))) / h
    tol = 3 * (truncation + rounding) / scale + 1e-9
    return [Check(case=name, quantity=f"{label}: max |P - dE/dt| (4th-order differences), W (scale max|P|)",
                  computed=err, reference=0.0, tolerance=tol, scale=scale)]


@case("inverse-dynamics-power")
def inverse_dynamics_power() -> list[Check]:
    """Power balance: drivers + external forces = d/dt (kinetic + potential energy).

    1. Boom lifted by its cylinder along the seed's sine ramp (F l' power): work of the cylinder
       (trapezoid rule) against the energy change over the motion; tolerance 3 x the Richardson
       estimate |W_h - W_2h| / 3 of the quadrature error, relative to the energy change.
    2. The same motion pointwise (it ends at tau, so the jump of the ramp's acceleration there
       never sits inside a difference stencil).
    3. Four-bar driven by a motor, with gravity: pointwise.
    4. Slider-crank with a table-scaled external force on the piston: pointwise.
    """
    name = "inverse-dynamics-power"
    tau = 3.0
    boom = mechanism_from_dict(
        boom_dict({"lift": {"kind": "sine_ramp", "start": BOOM_L0, "delta": 0.4, "duration": tau}}, t_end=tau, dt=0.005)
    )
    motion = solve_rigid_motion(boom)
    t, P = motion.time, motion.driver_power
    E = motion.kinetic + motion.potential
    W_h = float(np.trapezoid(P, t))
    W_2h = float(np.trapezoid(P[::2], t[::2]))
    dE_total = float(E[-1] - E[0])
    quad_err = abs(W_h - W_2h) / 3
    checks = [
        Check(case=name, quantity="boom lifting: cylinder work (trapezoid) vs energy change, J", computed=W_h,
              reference=dE_total, tolerance=3 * quad_err / abs(dE_total) + 1e-9)
    ]
    checks += _power_checks(name, "boom lifting", motion)
    fb = solve_rigid_motion(mechanism_from_dict(fourbar_dict()))
    checks += _power_checks(name, "four-bar motor", fb)
    sc = solve_rigid_motion(mechanism_from_dict(slider_crank_dict(with_force=True)))
    checks += _power_checks(name, "slider-crank with piston force", sc)
    return checks


def boom_potential(length: float) -> float:
    """Potential energy of the boom assembled at cylinder length ``length`` (m), J."""
    mech = mechanism_from_dict(boom_dict({"lift": {"kind": "constant", "value": length}}, t_end=1e-3, dt=1e-3))
    system = compile_system(mech, mech.case(None))
    state = next(iterate_motion(system, np.asarray([0.0])))
    _, V = energies(build_mass_model(mech, mech.case(None)), state.q, np.zeros_like(state.q))
    return V


@case("static-equilibrium-virtual-work")
def static_equilibrium_virtual_work() -> list[Check]:
    """Cylinder force of the boom at rest (locked, inverse dynamics) vs virtual work.

    At rest the cylinder's virtual work balances gravity: -F dl = dV, so F = -dV/dl (tension
    positive). dV/dl by central differences over poses assembled at l0 +- delta, delta = 1 mm
    and 2 mm. Tolerance: 3 x the Richardson estimate |D_delta - D_2delta| / 3 of the truncation
    error, plus the Newton floor: a position error NEWTON_TOL L in V (weight m g times it) over
    2 delta.
    """
    name = "static-equilibrium-virtual-work"
    mech = mechanism_from_dict(boom_dict(None, t_end=1.0, dt=0.5))
    motion = solve_rigid_motion(mech)
    F = float(np.mean(motion.cylinder_force("lift")))
    # the boom is at rest: no velocity, so inverse dynamics is a statics problem
    moving = float(np.max(np.abs(motion.qd)))
    deltas = (1e-3, 2e-3)
    D = [(boom_potential(BOOM_L0 + d) - boom_potential(BOOM_L0 - d)) / (2 * d) for d in deltas]
    truncation = abs(D[0] - D[1]) / 3
    weight = (sum(b.mass for b in mech.bodies) + 500.0 + 25.0) * 9.81
    floor = weight * NEWTON_TOL * mech.characteristic_length() / (2 * deltas[0])
    reference = -D[0]
    tol = (3 * truncation + 3 * floor) / abs(reference) + 1e-12
    tip = point_trajectory(mech, motion.q, "T")
    return [
        Check(case=name, quantity="cylinder force at rest (tension +), N", computed=F, reference=reference, tolerance=tol),
        Check(case=name, quantity="speed at rest max |qdot| (scale 1 m/s)", computed=moving, reference=0.0,
              tolerance=1e-12, scale=1.0),
        Check(case=name, quantity="tip height change at rest, m (scale 1 m)", computed=float(np.ptp(tip[:, 1])),
              reference=0.0, tolerance=1e-12, scale=1.0),
    ]

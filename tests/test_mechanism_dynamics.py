"""Rigid-body inverse dynamics: closed forms, equilibrium, power balance and its convergence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.model.mechanism_loader import mechanism_from_dict
from flexdyn.results import SimulationResult
from flexdyn.rigid.simulate import simulate_rigid, solve_rigid_motion
from flexdyn.validation.cases_mechanism import BOOM_L0, boom_dict, fourbar_dict, rotating_guide_dict, slider_crank_dict

G = 9.81


def _pendulum(expression: str) -> dict:
    # a bar O-P of 1.2 m, 3 kg, CoM at 0.5 m, J_c = 0.2 kg m^2, driven by a motor at O
    return {
        "mechanism": {"name": "pendulum"},
        "points": {"O": [0, 0], "P": [1.2, 0]},
        "bodies": {"bar": {"points": ["O", "P"], "mass": 3.0, "inertia": 0.2, "com": [0.5, 0.0]}},
        "joints": {"O": {"point": "O", "bodies": ["bar"], "reference": "P"}},
        "payloads": {"tip": {"point": "P", "mass": 2.0, "inertia": 0.01}},
        "cases": {"run": {"t_end": 2.0, "dt": 0.01, "end_effector": "P",
                          "drive": {"O": {"kind": "expression", "expression": expression}}}},
    }


def test_driven_pendulum_torque_and_pin_force_match_closed_form():
    motion = solve_rigid_motion(mechanism_from_dict(_pendulum("0.3 + 0.8*sin(2*t)")))
    t = motion.time
    th, w, al = 0.3 + 0.8 * np.sin(2 * t), 1.6 * np.cos(2 * t), -3.2 * np.sin(2 * t)
    # tau = J_O alpha + (m r + m_p L) g cos(th); J_O = J_c + m r^2 + m_p L^2 + J_p
    J_O = 0.2 + 3.0 * 0.25 + 2.0 * 1.44 + 0.01
    tau = J_O * al + (3.0 * 0.5 + 2.0 * 1.2) * G * np.cos(th)
    np.testing.assert_allclose(simulate_torque(motion), tau, rtol=1e-9, atol=1e-9)
    # the pin force balances weight and the inertial force of both masses
    m_r = 3.0 * 0.5 + 2.0 * 1.2  # first moment about O, kg m
    a_x = m_r * (-np.sin(th) * al - np.cos(th) * w**2)
    a_y = m_r * (np.cos(th) * al - np.sin(th) * w**2)
    F = motion.pin_force("O")
    np.testing.assert_allclose(F[:, 0], a_x, atol=1e-9)
    np.testing.assert_allclose(F[:, 1], a_y + 5.0 * G, atol=1e-9)


def simulate_torque(motion):
    return motion.motor_torque("O")


def test_boom_at_rest_moment_balance_and_pin_equilibrium():
    mech = mechanism_from_dict(boom_dict(None, t_end=1.0, dt=0.5))
    motion = solve_rigid_motion(mech)
    arm = mech.body("arm")
    F = motion.cylinder_force("lift")[0]
    # moments about O: the cylinder force along u = (C - F)/|C - F| acting at C = (1.5, 0)
    u = np.asarray([0.9, 0.9]) / math.hypot(0.9, 0.9)
    arm_moment = -(arm.mass * arm.com[0] + 25.0 * 1.5 + 500.0 * 4.0) * G  # weights, rod mass at C
    cylinder_moment_per_N = -1.5 * u[1]  # tension pulls C toward F: force -F u at C
    assert F == pytest.approx(-arm_moment / cylinder_moment_per_N, rel=1e-12)
    assert F < 0  # the cylinder pushes
    # the pin O closes the force balance of the arm
    total_weight = (arm.mass + 25.0 + 500.0) * G
    pin = motion.pin_force("O")[0]
    np.testing.assert_allclose(pin + (-F * u) + np.asarray([0.0, -total_weight]), 0.0, atol=1e-7)
    # pushing: the piston side carries the load
    c = mech.cylinder("lift")
    assert motion.cylinder_pressure("lift")[0] == pytest.approx(-F / c.piston_area)


def test_pressure_uses_the_rod_side_when_pulling_and_count_shares_the_force():
    data = boom_dict(None, t_end=1.0, dt=0.5)
    data["points"]["F"] = [0.6, 0.9]  # cylinder above the arm: it must pull
    data["cylinders"]["lift"]["count"] = 2
    mech = mechanism_from_dict(data)
    motion = solve_rigid_motion(mech)
    F = motion.cylinder_force("lift")[0]
    assert F > 0
    c = mech.cylinder("lift")
    one = math.pi / 4 * (0.16**2 - 0.1**2)
    assert motion.cylinder_pressure("lift")[0] == pytest.approx(F / (2 * one))


def _power_error(data: dict) -> tuple[float, float]:
    motion = solve_rigid_motion(mechanism_from_dict(data))
    E = motion.kinetic + motion.potential
    P = motion.driver_power + motion.external_power
    h = motion.time[1] - motion.time[0]
    dE = (E[2:] - E[:-2]) / (2 * h)
    return float(np.max(np.abs(dE - P[1:-1]))), float(np.max(np.abs(P)))


@pytest.mark.parametrize("build", [
    lambda dt: fourbar_dict(t_end=1.0, dt=dt),
    lambda dt: slider_crank_dict(t_end=0.4, dt=dt / 5, with_force=True),
])
def test_power_balance_converges_at_second_order(build):
    # central differences of the energy converge as h^2 to the exact power: fit the slope
    dts = np.asarray([0.01, 0.005, 0.0025])
    errors = np.asarray([_power_error(build(dt))[0] for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - 2.0) < 0.1


def test_boom_lifting_energy_and_work_agree():
    tau = 2.0
    data = boom_dict({"lift": {"kind": "sine_ramp", "start": BOOM_L0, "delta": 0.4, "duration": tau}}, t_end=tau, dt=0.004)
    motion = solve_rigid_motion(mechanism_from_dict(data))
    work = np.trapezoid(motion.driver_power, motion.time)
    dE = (motion.kinetic + motion.potential)[-1] - (motion.kinetic + motion.potential)[0]
    # trapezoid error ~ T h^2 / 12 max|P''| ~ 2e-5 of the work here
    assert work == pytest.approx(dE, rel=1e-4)
    assert motion.kinetic[0] == pytest.approx(0.0, abs=1e-12)  # the ramp starts at rest


def test_point_velocity_and_acceleration_accessors():
    # h = 1e-4: truncation h^2/6 |a'| ~ 2e-7 m/s, rounding eps |x| / h^2 ~ 1e-8 m/s^2
    motion = solve_rigid_motion(mechanism_from_dict(fourbar_dict(t_end=0.05, dt=1e-4)))
    pos = motion.point_position("C", "coupler")
    v, a = motion.point_velocity_acceleration("C", "coupler")
    h = 1e-4
    np.testing.assert_allclose((pos[2:] - pos[:-2]) / (2 * h), v[1:-1], atol=1e-5 * np.max(np.abs(v)))
    np.testing.assert_allclose((pos[2:] - 2 * pos[1:-1] + pos[:-2]) / h**2, a[1:-1], atol=1e-4 * np.max(np.abs(a)))


def test_simulation_result_signals_follow_the_naming_convention():
    result = simulate_rigid(mechanism_from_dict(slider_crank_dict(t_end=0.1, dt=0.01, with_force=True)))
    assert isinstance(result, SimulationResult) and result.method == "rigid"
    assert set(result.names("point")) == {"O", "B", "P"}
    assert set(result.names("joint_force")) == {"O", "B", "P", "guide"}
    assert result.names("joint_angle") == ["O"]
    assert result["joint_force:B"].shape == (11, 2)
    np.testing.assert_allclose(result["joint_angle:O"], np.pi / 2 + 40 * result.time**2 - 20 * result.time**3, atol=1e-10)
    # the guide reaction is normal to the guide
    np.testing.assert_allclose(result["joint_force:guide"][:, 0], 0.0, atol=1e-12)
    header, cols = result.columns()
    assert header[0] == "time_s" and len(header) == len(cols)


def test_slider_on_a_rotating_guide_matches_polar_kinematics_and_coriolis_force():
    omega, r0, rate, m = 1.5, 0.6, 0.3, 2.5
    motion = solve_rigid_motion(mechanism_from_dict(rotating_guide_dict(omega, r0, rate)))
    t = motion.time
    r, phi = r0 + rate * t, omega * t
    P = motion.point_position("P", "slider")
    np.testing.assert_allclose(P, np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1), atol=1e-10)
    q, qd, qdd = motion.body_state("slider")
    np.testing.assert_allclose(q[:, 2], phi, atol=1e-10)  # the slider turns with its guide
    # polar accelerations: radial r'' - r w^2 (from the cylinder), transverse 2 r' w (the guide)
    F = motion.cylinder_force("push")
    np.testing.assert_allclose(-F, m * (0.0 - r * omega**2), rtol=1e-9)
    normal_force = -motion.multiplier("guide", ("slider",))[:, 0]  # along the rotated normal
    np.testing.assert_allclose(normal_force, m * 2 * rate * omega, rtol=1e-9)
    # no angular acceleration: the reaction moment on the slider vanishes
    np.testing.assert_allclose(motion.multiplier("guide", ("slider",))[:, 1], 0.0, atol=1e-9)
    # the motor supplies the Coriolis moment: tau = d/dt (J_O omega) = 2 m r r' omega
    np.testing.assert_allclose(motion.motor_torque("O"), 2 * m * r * rate * omega, rtol=1e-9)
    result = simulate_rigid(mechanism_from_dict(rotating_guide_dict(omega, r0, rate)))
    n = np.stack([-np.sin(phi), np.cos(phi)], axis=1)
    np.testing.assert_allclose(result["joint_force:guide"], normal_force[:, None] * n, atol=1e-9)

"""Validation of prismatic D-H joints: rigid dynamics against a closed form, and the nonlinear
3D engine (the joint a driven slider) against the rigid RNEA as the links stiffen.

The RP arm of the closed form turns in a vertical plane: joint 1 (revolute) about the horizontal
``z0`` (gravity along ``-y0``), joint 2 (prismatic) slides a point mass ``m2`` along the radial
direction at ``r = d2 + q2``. Link 1 has mass ``m1``, its centre ``c1`` out along the radius and
inertia ``J1`` about its centre. Lagrange, with ``theta = q1``:

    tau1 = (J1 + m1 c1^2 + m2 r^2) theta'' + 2 m2 r r' theta' + (m1 c1 + m2 r) g cos(theta)
    f2   = m2 r'' - m2 r theta'^2 + m2 g sin(theta)
"""

from __future__ import annotations

import math

import numpy as np

from flexdyn.model.material import Material
from flexdyn.model.sections import HollowRectangleSection
from flexdyn.model.serial_arm import DHParameters, RigidBodyInertia, SerialArm, SerialLink
from flexdyn.model.signals import ConstantSignal, PolynomialSignal
from flexdyn.rigid.serial_dynamics import inverse_dynamics_lagrange, inverse_dynamics_rnea, mass_matrix
from flexdyn.validation.registry import Check, case

EPS = float(np.finfo(float).eps)
M1, C1, J1, M2, D2, G = 3.0, 0.2, 0.05, 1.5, 0.4, 9.81


def rp_arm() -> SerialArm:
    """The RP arm of the module docstring (D-H: joint 1 with alpha = 90 deg and a 90 deg offset,
    so ``z1`` is the radius; joint 2 prismatic along it)."""
    link1 = SerialLink(name="l1", dh=DHParameters(a=0.0, alpha=math.pi / 2, d=0.0, theta_offset=math.pi / 2),
                       body=RigidBodyInertia(mass=M1, center_of_mass=np.array([0.0, 0.0, C1]),
                                             inertia=np.diag([0.01, J1, 0.02])))  # y1 = z0: J1 = Iyy
    link2 = SerialLink(name="l2", dh=DHParameters(a=0.0, alpha=0.0, d=D2, joint="prismatic"),
                       body=RigidBodyInertia(mass=M2, center_of_mass=np.zeros(3), inertia=np.zeros((3, 3))))
    laws = (ConstantSignal(name="swing", value=0.0), ConstantSignal(name="slide", value=0.0))
    return SerialArm(name="rp", links=(link1, link2), joint_laws=laws, gravity=np.array([0.0, -G, 0.0]))


@case("serial-rp-closed-form")
def serial_rp_closed_form() -> list[Check]:
    """RNEA and the Lagrangian route (mass matrix from the Jacobians, Christoffel symbols by
    central differences) against the closed form, on 40 random states."""
    arm = rp_arm()
    rng = np.random.default_rng(12)
    q = rng.uniform(-2.0, 2.0, (40, 2))
    qd = rng.uniform(-3.0, 3.0, (40, 2))
    qdd = rng.uniform(-10.0, 10.0, (40, 2))
    th, r = q[:, 0], D2 + q[:, 1]
    tau1 = (J1 + M1 * C1**2 + M2 * r**2) * qdd[:, 0] + 2 * M2 * r * qd[:, 1] * qd[:, 0] + (M1 * C1 + M2 * r) * G * np.cos(th)
    f2 = M2 * qdd[:, 1] - M2 * r * qd[:, 0] ** 2 + M2 * G * np.sin(th)
    exact = np.column_stack((tau1, f2))
    scale = float(np.abs(exact).max())
    rnea = float(np.abs(inverse_dynamics_rnea(arm, q, qd, qdd) - exact).max())
    step = 1e-6
    lag = float(np.abs(inverse_dynamics_lagrange(arm, q, qd, qdd, step=step) - exact).max())
    # RNEA: a few dozen flops per term: round-off 1e3 eps of the scale. Lagrange: n^2 = 4
    # Christoffel terms, each (h^2/6 + 4 eps/h) |M| |qd|^2 (as serial-rnea-vs-lagrange)
    bound = 4 * (step**2 / 6 + 4 * EPS / step) * float(np.abs(mass_matrix(arm, q)).max()) * float(np.abs(qd).max()) ** 2
    return [
        Check(case="serial-rp-closed-form", quantity=f"max |RNEA - closed form| (N m, N), scale {scale:.3g}",
              computed=rnea, reference=0.0, tolerance=1e3 * EPS, scale=scale),
        Check(case="serial-rp-closed-form", quantity=f"max |Lagrange - closed form| (N m, N), scale {scale:.3g}",
              computed=lag, reference=0.0, tolerance=bound / scale + 1e3 * EPS, scale=scale),
    ]


MOVE = 0.5  # s


def _septic(name: str, amount: float) -> PolynomialSignal:
    """``amount (35 s^4 - 84 s^5 + 70 s^6 - 20 s^7)``, ``s = t / MOVE``: rate, acceleration and
    jerk vanish at both ends, so a stiff link's ringing is excited only through the snap, whose
    response falls like 1/E as the quasi-static deflection does."""
    c = (0.0, 0.0, 0.0, 0.0, 35 / MOVE**4, -84 / MOVE**5, 70 / MOVE**6, -20 / MOVE**7)
    return PolynomialSignal(name=name, coefficients=tuple(amount * x for x in c), hold_before=0.0, hold_after=MOVE)


def flexible_rp_arm() -> SerialArm:
    """A SCARA-like RP arm of two flexible aluminium box links: joint 1 turns a 0.4 m link about
    the vertical, joint 2 lifts a slanted link (0.3 m out, 0.15 m up in its home pose) along it."""
    alu = Material(name="aluminium", E=70e9, nu=0.33, rho=2700.0)
    box = HollowRectangleSection(name="box25", height=0.025, width=0.025, web_thickness=0.0015, flange_thickness=0.0015)
    l1 = SerialLink(name="l1", dh=DHParameters(a=0.4, alpha=0.0), flexible=True, section=box, material=alu,
                    lumped_mass=0.5, lumped_position=1.0)
    l2 = SerialLink(name="l2", dh=DHParameters(a=0.3, alpha=0.0, d=0.15, joint="prismatic"), flexible=True,
                    section=box, material=alu, lumped_mass=0.3, lumped_position=1.0)
    return SerialArm(name="rp-flexible", links=(l1, l2), joint_laws=(_septic("swing", 1.0), _septic("lift", 0.1)),
                     move_time=MOVE, end_time=MOVE)


@case("serial-prismatic-rigid-limit")
def serial_prismatic_rigid_limit() -> list[Check]:
    """The flexible RP arm in the nonlinear 3D engine (static start, 2 elements a link, dt = 1 ms)
    against the rigid RNEA: the swing torque and the lift force differ by what the links'
    flexibility explains, a quasi-static response through a compliance proportional to 1/E. So
    the difference falls like 1/E: slope -1 (within 0.1, the tolerance for fitted orders) of
    ``log(difference)`` against ``log(E scale)`` from x3 to x30, and the slider follows its law
    to Newton's tolerance."""
    from flexdyn.nonlinear.serial_arm import FlexibleSettings, flexible_analysis

    arm = flexible_rp_arm()
    settings = FlexibleSettings(elements_per_link=(2, 2), time_step=1e-3, rho_inf=0.9, start="static")
    scales = (3.0, 30.0)
    diffs: list[tuple[float, float]] = []
    pos_err = 0.0
    for scale in scales:
        res = flexible_analysis(arm, settings, stiffness_scale=scale)
        q, qd, qdd = arm.joint_motion(res.time)
        tau = inverse_dynamics_rnea(arm, q, qd, qdd)
        diffs.append((float(np.abs(res["joint_torque:swing"] - tau[:, 0]).max() / np.abs(tau[:, 0]).max()),
                      float(np.abs(res["joint_force:lift"] - tau[:, 1]).max() / np.abs(tau[:, 1]).max())))
        pos_err = max(pos_err, float(np.abs(res["joint_position:lift"] - q[:, 1]).max()))
    span = math.log(scales[1] / scales[0])
    out = [Check(case="serial-prismatic-rigid-limit", quantity=f"slope of log(max |{what}_nl - {what}_RNEA|) vs log(E scale), x3..x30",
                 computed=math.log(diffs[1][k] / diffs[0][k]) / span, reference=-1.0, tolerance=0.1)
           for k, what in enumerate(("tau1", "f2"))]
    # the drive row holds the slider to Newton's tolerance (1e-8 of the 0.4 m length scale)
    out.append(Check(case="serial-prismatic-rigid-limit", quantity="max |q2_nl - q2_law| (m), scale 0.4 m",
                     computed=pos_err, reference=0.0, tolerance=1e-8, scale=0.4))
    return out

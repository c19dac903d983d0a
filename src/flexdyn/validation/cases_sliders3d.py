"""Validation of spatial sliders (prismatic joints in the 3D engine) against closed forms.

The rig: a hub turns at a constant rate ``omega`` about the vertical z axis; a rod fixed to it
leans at ``beta`` from the axis; a bead (rigid body, mass ``m``) slides on the rod (a
`SliderConstraint` whose guide moves with the hub), under gravity ``g`` along -z. Along the rod
(``s`` from the axis, ``e = (sin beta, 0, cos beta)`` turning with the hub) the centrifugal force
has the component ``m omega^2 sin^2(beta) s`` and gravity ``-m g cos(beta)``; Coriolis and the
bead's gyroscopic moment act across the rod and are taken by the slider's rows, so

    s'' = lam^2 s - g cos(beta),   lam = omega sin(beta).

Free, from ``s(0) = s0`` with the rig turning rigidly (``s'(0) = 0``):
``s(t) = s_eq + (s0 - s_eq) cosh(lam t)``, ``s_eq = g cos(beta) / lam^2``. Driven along
``s(t) = s0 + c t^2``: the drive's force on the bead is ``F = m (2 c - lam^2 s + g cos(beta))``.
"""

from __future__ import annotations

import math

import numpy as np

from flexdyn.model.flexible import Anchor, FlexibleSystem, Joint, PrescribedAngle, RigidBody, SliderConstraint
from flexdyn.model.signals import PolynomialSignal, Signal
from flexdyn.nonlinear.spatial.simulate3d import System3D, simulate
from flexdyn.results import SimulationResult
from flexdyn.validation.registry import Check, case

OMEGA, BETA, G, S0, MASS, T_END = 4.0, math.radians(60.0), 9.81, 0.5, 2.0, 0.6
LAM = OMEGA * math.sin(BETA)
S_EQ = G * math.cos(BETA) / LAM**2


def rotating_guide(position: Signal | None = None) -> FlexibleSystem:
    """The rig of the module docstring (``position``: drive the bead along the rod, m)."""
    e = (math.sin(BETA), 0.0, math.cos(BETA))
    hub = RigidBody(name="hub", mass=1.0, inertia=(0.1, 0.1, 0.1), position=(0.0, 0.0, 0.0))
    bead = RigidBody(name="bead", mass=MASS, inertia=(0.01, 0.02, 0.03), position=tuple(S0 * np.asarray(e)))
    spin = Joint(name="spin", kind="revolute", b=Anchor(body="hub"), axis=(0.0, 0.0, 1.0),
                 drive=PrescribedAngle(signal=PolynomialSignal(name="spin", coefficients=(0.0, OMEGA))))
    rod = SliderConstraint(name="rod", b=Anchor(body="bead"), a=Anchor(body="hub"), point=(0.0, 0.0, 0.0),
                           direction=e, position=position)
    return FlexibleSystem(name="rotating-guide", dim=3, gravity=(0.0, 0.0, -G), bodies=(hub, bead), joints=(spin,),
                          sliders=(rod,))


def run_turning(model: FlexibleSystem, dt: float, t_end: float = T_END) -> SimulationResult:
    """``model`` started turning rigidly at ``OMEGA`` about z (the consistent start of the rig)."""
    system = System3D(model)
    q0, _ = system.initial_state()
    v0 = system.rigid_motion_velocity(q0, np.array([0.0, 0.0, OMEGA]), np.zeros(3))
    return simulate(model, t_end=t_end, dt=dt, state0=(q0, v0), rho_inf=0.9)


@case("slider3d-rotating-guide")
def slider3d_rotating_guide() -> list[Check]:
    """A free bead on a leaning rod turning about the vertical (closed form in the module
    docstring), at dt = 2 ms and 1 ms."""
    errors = []
    for dt in (2e-3, 1e-3):
        res = run_turning(rotating_guide(), dt)
        ref = S_EQ + (S0 - S_EQ) * np.cosh(LAM * res.time)
        errors.append(float(np.abs(res["slider_position:rod"] + S0 - ref).max()))
    order = math.log2(errors[0] / errors[1])
    travel = (S0 - S_EQ) * math.cosh(LAM * T_END)  # |s(T) - s_eq|, m
    # a second-order integrator's phase error on exp(lam t) grows like (lam dt)^2 lam t times the
    # amplitude, with a constant below 1 (1/12 for the trapezoidal rule): that product, constant 1
    bound = (LAM * 1e-3) ** 2 * LAM * T_END * travel
    return [
        Check(case="slider3d-rotating-guide", quantity="convergence order of max |s - s_exact|, dt 2 -> 1 ms",
              computed=order, reference=2.0, tolerance=0.1),
        Check(case="slider3d-rotating-guide", quantity=f"max |s - s_exact| at dt = 1 ms (m), scale |s(T) - s_eq| = {travel:.3g} m",
              computed=errors[1], reference=0.0, tolerance=bound / travel, scale=travel),
    ]


@case("slider3d-driven-force")
def slider3d_driven_force() -> list[Check]:
    """The bead driven along the rod, ``s = s0 + c t^2``: the drive force against
    ``m (2 c - lam^2 s + g cos(beta))`` and the position against the drive, dt = 1 ms."""
    c, dt = 0.8, 1e-3
    res = run_turning(rotating_guide(PolynomialSignal(name="push", coefficients=(0.0, 0.0, c))), dt)
    s = S0 + c * res.time**2
    force = MASS * (2 * c - LAM**2 * s + G * math.cos(BETA))
    scale = float(np.abs(force).max())
    err = float(np.abs(res["slider_force:rod"] - force).max())
    pos_err = float(np.abs(res["slider_position:rod"] + S0 - s).max())
    return [
        # index-3 generalized-alpha's multipliers converge at first to second order (measured:
        # 0.054, 0.016, 0.005 N at dt = 4, 2, 1 ms): a first-order bound with the rig's time
        # scale, omega dt, of the force scale
        Check(case="slider3d-driven-force", quantity=f"max |F - F_exact| (N), scale {scale:.3g} N", computed=err,
              reference=0.0, tolerance=OMEGA * dt, scale=scale),
        # the drive row holds the position to Newton's tolerance (1e-8 of the length scale, 1 m)
        Check(case="slider3d-driven-force", quantity="max |s - s_drive| (m), scale 1 m", computed=pos_err,
              reference=0.0, tolerance=1e-8, scale=1.0),
    ]

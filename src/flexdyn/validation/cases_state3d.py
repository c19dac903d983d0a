"""Validation of a given initial state from a file in the 3D engine (`given_state3d`).

The specimen: a clamped cantilever with ``EI_z = rho A = L = 1`` (bending in the x-y plane),
``EI_y = 2`` (x-z plane), stiff in tension, shear and torsion, tiny rotary inertia: the
Euler-Bernoulli limit, first mode ``w_1 = beta_1^2`` rad/s in the x-y plane
(``cos(b) cosh(b) = -1``).

- Continuation: a tip load along a skew direction (both bending planes) is applied suddenly; the
  run 0..2T at once against 0..T, its end state written to a file, then T..2T from that file
  (the load is constant, so the restart's clock offset does not matter).
- Release: the static deflection under a tip load ``P`` (y) as the state file, then the load
  removed: the tip swings at ``T_1 = 2 pi / beta_1^2`` with the first-mode amplitude
  ``c_1 = 4 P L^3 / (beta_1^4 EI)`` (the mode normalised to ``int phi^2 = L``, ``phi_1(L) = 2``).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from flexdyn.model.flexible import Anchor, Beam, BeamProperties, FlexibleSystem, Joint, PointLoad
from flexdyn.model.state_file import write_state_csv
from flexdyn.nonlinear.spatial.given_state3d import part_states_3d, write_final_state_3d
from flexdyn.nonlinear.spatial.simulate3d import System3D, simulate_trajectory, static_equilibrium
from flexdyn.validation.registry import Check, case

BETA1 = 1.8751040687  # first root of cos(b) cosh(b) = -1 (clamped-free)
W1 = BETA1**2  # rad/s for EI = rhoA = L = 1
T1 = 2 * math.pi / W1


def cantilever3d(force: tuple[float, float, float] = (0.0, 0.0, 0.0), n: int = 8) -> FlexibleSystem:
    """The specimen of the module docstring with a constant tip ``force`` (N)."""
    props = BeamProperties(EA=1e6, GAy=1e6, GAz=1e6, EIz=1.0, EIy=2.0, GJ=1e2, rhoA=1.0, rhoIz=1e-6, rhoIy=1e-6,
                           rhoJ=2e-6)
    loads = (PointLoad(name="P", at=Anchor(body="b", end="end"), force=force),) if any(force) else ()
    return FlexibleSystem(name="cantilever3d", dim=3, loads=loads,
                          beams=(Beam(name="b", start=(0, 0, 0), end=(1, 0, 0), n_elements=n, properties=props),),
                          joints=(Joint(name="root", kind="clamp", b=Anchor(body="b", end="start")),))


@case("state3d-continuation")
def state3d_continuation() -> list[Check]:
    """A run started from another run's written end state continues it (no numerical damping:
    the algorithmic acceleration equals the consistent one the restart computes)."""
    model, dt = cantilever3d((0.0, 0.03, 0.04)), T1 / 100
    _, full = simulate_trajectory(model, t_end=2 * T1, dt=dt, rho_inf=1.0)
    s1, first = simulate_trajectory(model, t_end=T1, dt=dt, rho_inf=1.0)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "end.csv"
        write_final_state_3d(path, s1, first)
        _, second = simulate_trajectory(model, t_end=T1, dt=dt, rho_inf=1.0, state_file=str(path))
    k = len(first.time) - 1
    tip_full = np.array([q.x[-1] for q in full.q[k:]])
    tip_cont = np.array([q.x[-1] for q in second.q])
    diff = float(np.abs(tip_full - tip_cont).max())
    swing = float(np.abs(tip_full - tip_full[0]).max())
    return [
        # both runs converge every step to Newton's tolerance, 1e-8 of L = 1 m
        Check(case="state3d-continuation", quantity=f"max |tip(continued) - tip(one run)| (m), scale L = 1 m "
                                                   f"(the tip swings {swing:.3g} m)",
              computed=diff, reference=0.0, tolerance=1e-8, scale=1.0),
    ]


@case("state3d-release-period")
def state3d_release_period() -> list[Check]:
    """Released from its static deflection (16 elements, dt = T1/200, 4 periods): period and
    first-mode amplitude of the tip against the closed form."""
    P = 1e-3  # P L^2 / EI = 1e-3: linear range (geometric nonlinearity ~1e-6)
    sys0 = System3D(cantilever3d((0.0, -P, 0.0), 16))
    q_static, _ = static_equilibrium(sys0, n_increments=1)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "static.csv"
        write_state_csv(path, part_states_3d(sys0, q_static, np.zeros(sys0.n_tan)))
        _, traj = simulate_trajectory(cantilever3d(n=16), t_end=4 * T1, dt=T1 / 200, rho_inf=1.0,
                                      state_file=str(path))
    y, t = np.array([q.x[-1, 1] for q in traj.q]), traj.time
    up = [t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i]) for i in range(len(y) - 1) if y[i] < 0 <= y[i + 1]]
    period = (up[-1] - up[0]) / (len(up) - 1)
    n_per = int(t[-1] / period)
    m = t <= n_per * period
    c1 = 2 / (n_per * period) * np.trapezoid(y[m] * np.cos(2 * math.pi / period * t[m]), t[m])
    return [
        # the second mode (c_2/c_1 ~ 0.027) moves each zero crossing by up to (c_2/c_1) T/(2 pi)
        # = 4e-3 T, i.e. 1.4e-3 T over 3 periods; integrator (w h)^2/12 = 8e-5; 16 elements ~1e-4
        Check(case="state3d-release-period", quantity="period of the released tip / T1 (closed form)",
              computed=period / T1, reference=1.0, tolerance=3e-3),
        # projection on cos(w_1 t) over whole periods: higher modes leak ~(c_2/c_1)/(pi N) ~ 3e-3,
        # sampling h = T/200 ~1e-4
        Check(case="state3d-release-period", quantity="first-mode amplitude / (-4 P L^3 / (beta1^4 EI))",
              computed=c1 / (-4 * P / BETA1**4), reference=1.0, tolerance=5e-3),
    ]

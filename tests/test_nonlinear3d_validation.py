"""The spatial engine's validation cases pass, and the engine behaves as documented.

The cases (`flexdyn.validation.cases_nonlinear3d`) carry their own derived tolerances; here we
run them and add checks of invariance, errors and the result's signals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.errors import ModelError, SolverError
from flexdyn.model.flexible import (
    Anchor,
    Beam,
    BeamProperties,
    FlexibleSystem,
    Joint,
    PointOutput,
    PrescribedAngle,
)
from flexdyn.model.signals import SineSignal
from flexdyn.nonlinear.spatial.rotations import exp_so3
from flexdyn.nonlinear.spatial.simulate3d import natural_frequencies, simulate, static_equilibrium
from flexdyn.validation import cases_nonlinear3d as cases
from flexdyn.validation.registry import all_cases


@pytest.mark.parametrize("name", ["nonlinear3d-tilted-pendulum", "nonlinear3d-rotating-beam-flapwise",
                                  "nonlinear3d-in-plane-vs-2d", "nonlinear3d-energy", "nonlinear3d-stiff-limit",
                                  "nonlinear3d-arm-vs-rnea"])
def test_validation_case_passes(name: str) -> None:
    checks = all_cases()[name]()
    failed = [c.as_dict() for c in checks if not c.passed]
    assert checks and not failed, failed


def _cantilever(n: int, start: np.ndarray, direction: np.ndarray, y_axis: np.ndarray | None) -> FlexibleSystem:
    props = BeamProperties(EA=1e7, GAy=1e7, GAz=1e7, EIz=200.0, EIy=80.0, GJ=60.0, rhoA=2.0, rhoIz=1e-5,
                           rhoIy=1e-5, rhoJ=2e-5)
    return FlexibleSystem(
        name="cantilever", dim=3,
        beams=(Beam(name="b", start=tuple(start), end=tuple(start + direction), n_elements=n, properties=props,
                    y_axis=None if y_axis is None else tuple(y_axis)),),
        joints=(Joint(name="root", kind="clamp", b=Anchor(body="b", end="start")),),
    )


def test_cantilever_frequencies_converge_at_second_order_in_both_planes() -> None:
    # Euler-Bernoulli limit (shear and rotary inertia negligible): w1 = 1.8751^2 sqrt(EI / (rhoA L^4))
    errs: dict[str, list[float]] = {"EIz": [], "EIy": []}
    ns = (4, 8, 16)
    for n in ns:
        f = natural_frequencies(_cantilever(n, np.zeros(3), np.array([1.0, 0, 0]), None), n_modes=2) * 2 * math.pi
        for EI, key, w in ((80.0, "EIy", f[0]), (200.0, "EIz", f[1])):
            errs[key].append(abs(w / (1.875104068711961**2 * math.sqrt(EI / 2.0)) - 1.0))
    for key, e in errs.items():
        slope = np.polyfit(np.log(ns), np.log(e), 1)[0]
        # theory: linear elements, O(h^2) frequency error -> slope -2 within +-0.1
        assert abs(slope + 2.0) < 0.1, (key, e, slope)


def test_static_tip_deflection_is_rotation_invariant() -> None:
    """The same cantilever under gravity along its weak axis, in two arbitrary poses in space."""
    Q = exp_so3(np.array([0.4, -1.2, 0.7]))
    d0 = np.array([1.0, 0.0, 0.0])
    y0 = np.array([0.0, 1.0, 0.0])
    tips = []
    for R in (np.eye(3), Q):
        model = _cantilever(8, R @ np.array([0.3, -0.2, 0.5]), R @ d0, R @ y0)
        model = FlexibleSystem(name=model.name, dim=3, beams=model.beams, joints=model.joints,
                               gravity=tuple(R @ np.array([0.0, 0.0, -9.81])))
        q, _ = static_equilibrium(model)
        tips.append(R.T @ (q.x[-1] - q.x[0]))
    # EI_y = 80: w = rhoA g L^4 / (8 EI) = 0.0307 m; both poses give the same tip to round-off
    assert np.abs(tips[0] - tips[1]).max() < 1e-12
    # with 8 linear elements the tip deflection error is O(h^2) ~ 1e-3 relative (plus shear ~1e-6)
    assert tips[0][2] == pytest.approx(-2.0 * 9.81 / (8 * 80.0), rel=2e-3)


def test_result_has_documented_signals_and_units() -> None:
    props = BeamProperties(EA=1e6, GAy=1e6, GAz=1e6, EIz=100.0, EIy=100.0, GJ=80.0, rhoA=1.0, rhoIz=1e-5,
                           rhoIy=1e-5, rhoJ=2e-5)
    model = FlexibleSystem(
        name="driven", dim=3, gravity=(0, 0, -9.81),
        beams=(Beam(name="b", start=(0, 0, 0), end=(0.5, 0, 0), n_elements=3, properties=props),),
        joints=(Joint(name="j", kind="revolute", b=Anchor(body="b", end="start"), axis=(0, 0, 1),
                      drive=PrescribedAngle(signal=SineSignal(amplitude=0.2, omega=10.0))),),
        outputs=(PointOutput(name="tip", at=Anchor(body="b", end="end")),),
    )
    res = simulate(model, t_end=0.05, dt=1e-3)
    assert res.method == "nonlinear"
    assert res["point:tip"].shape == (len(res.time), 3)
    # the joint follows its law to the Newton tolerance
    assert np.abs(res["joint_angle:j"] - 0.2 * np.sin(10 * res.time)).max() < 1e-7
    assert res.units["joint_torque:j"] == "N m"
    for key in ("joint_velocity:j", "energy:kinetic", "energy:strain", "energy:gravity"):
        assert len(res[key]) == len(res.time)


def test_bad_models_raise_model_error_naming_the_offender() -> None:
    props2d = BeamProperties(EA=1e6, GAy=1e6, EIz=100.0, rhoA=1.0, rhoIz=1e-5)  # no EIy, GJ, GAz
    model = FlexibleSystem(name="flat", dim=3, beams=(Beam(name="strip", start=(0, 0, 0), end=(1, 0, 0),
                                                            n_elements=2, properties=props2d),))
    with pytest.raises(ModelError) as err:
        simulate(model, t_end=0.01, dt=1e-3)
    text = str(err.value)
    assert "beam 'strip'" in text and "GAz" in text and "EIy" in text and "GJ" in text


def test_solver_error_names_time_and_location() -> None:
    props = BeamProperties(EA=1e6, GAy=1e6, GAz=1e6, EIz=100.0, EIy=100.0, GJ=80.0, rhoA=1.0, rhoIz=1e-5,
                           rhoIy=1e-5, rhoJ=2e-5)
    beam = Beam(name="b", start=(0, 0, 0), end=(1, 0, 0), n_elements=2, properties=props)
    # a free-floating beam under gravity has no static equilibrium
    floating = FlexibleSystem(name="floating", dim=3, gravity=(0, 0, -9.81), beams=(beam,))
    with pytest.raises(SolverError) as err:
        static_equilibrium(floating, max_iterations=5)
    assert "t = 0 s" in str(err.value) and "traced to" in str(err.value)
    # Newton forced to fail (one iteration allowed, no halving): the error names time, step and a DOF/joint
    swing = FlexibleSystem(name="swing", dim=3, gravity=(0, 0, -9.81), beams=(beam,),
                           joints=(Joint(name="pivot", kind="revolute", b=Anchor(body="b", end="start"), axis=(0, 1, 0)),))
    with pytest.raises(SolverError) as err2:
        simulate(swing, t_end=0.01, dt=5e-3, max_iterations=1, max_halvings=0)
    msg = str(err2.value)
    assert "t = 0.005 s" in msg and "step 1" in msg and ("beam 'b'" in msg or "joint 'pivot'" in msg)


def test_crossing_frequency_of_a_sine() -> None:
    t = np.linspace(0.0, 3.0, 30001)
    assert cases.crossing_frequency(t, np.sin(7.0 * t + 0.3)) == pytest.approx(7.0, rel=1e-8)


def _decay_ratio(alpha: float, beta: float) -> tuple[float, float]:
    """Measured and predicted damping ratio of a cantilever's first flapwise mode with Rayleigh damping."""
    # rotary inertia 1e-4 kg m (a 3.5 cm deep section): with nearly massless rotations and beta
    # damping, the neglected q-derivative of the damping force slows Newton down
    props = BeamProperties(EA=1e6, GAy=1e6, GAz=1e6, EIz=50.0, EIy=50.0, GJ=40.0, rhoA=1.0, rhoIz=1e-4,
                           rhoIy=1e-4, rhoJ=2e-4)
    model = FlexibleSystem(
        name="damped cantilever", dim=3, rayleigh_alpha=alpha, rayleigh_beta=beta,
        beams=(Beam(name="b", start=(0, 0, 0), end=(1, 0, 0), n_elements=8, properties=props),),
        joints=(Joint(name="root", kind="clamp", b=Anchor(body="b", end="start")),),
    )
    from flexdyn.nonlinear.spatial.simulate3d import simulate_trajectory
    from flexdyn.nonlinear.spatial.system3d import System3D

    system = System3D(model)
    w = float(natural_frequencies(system, n_modes=1)[0] * 2 * math.pi)
    q0, _ = system.initial_state()
    xi = q0.x[:, 0]
    v = np.zeros((system.n_nodes, 6))
    v[:, 2] = 1e-3 * xi**2  # close to the first mode's shape
    v[:, 4] = -2e-3 * xi
    _, traj = simulate_trajectory(model, t_end=6 * 2 * math.pi / w, dt=2 * math.pi / w / 80, rho_inf=1.0,
                                  newton_tol=1e-10, state0=(q0, v.ravel()))
    z = np.array([q.x[-1, 2] for q in traj.q])
    peaks = [i for i in range(1, len(z) - 1) if z[i] > z[i - 1] and z[i] >= z[i + 1] and z[i] > 0]
    # logarithmic decrement over the recorded positive peaks
    n = len(peaks) - 1
    delta = math.log(z[peaks[0]] / z[peaks[-1]]) / n
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    return zeta, alpha / (2 * w) + beta * w / 2


@pytest.mark.parametrize("alpha, beta", [(0.0, 1.6e-3), (1.0, 0.0)])
def test_rayleigh_damping_gives_the_modal_damping_ratio(alpha: float, beta: float) -> None:
    zeta, zeta_ref = _decay_ratio(alpha, beta)
    # zeta = alpha/(2w) + beta w/2 for a mode; rho_inf = 1 adds no numerical damping; the second
    # mode (6x higher, a few % of the response, damped faster with beta) perturbs the peaks: 10 %
    assert zeta == pytest.approx(zeta_ref, rel=0.1)


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_stiffness_damping_does_not_damp_rigid_rotation() -> None:
    """Strain-rate (beta) damping is objective: a free beam spinning rigidly keeps its energy.
    Its first step diverges and is halved: the diverging attempt must be rejected before its
    forces overflow (an overflow RuntimeWarning fails the test)."""
    props = BeamProperties(EA=1e7, GAy=1e7, GAz=1e7, EIz=50.0, EIy=50.0, GJ=40.0, rhoA=1.0, rhoIz=1e-4,
                           rhoIy=1e-4, rhoJ=2e-4)
    model = FlexibleSystem(name="spinning", dim=3, rayleigh_beta=0.05,
                           beams=(Beam(name="b", start=(-0.5, 0, 0), end=(0.5, 0, 0), n_elements=4, properties=props),))
    from flexdyn.nonlinear.spatial.simulate3d import simulate_trajectory
    from flexdyn.nonlinear.spatial.system3d import System3D

    system = System3D(model)
    q0, _ = system.initial_state()
    v0 = system.rigid_motion_velocity(q0, np.array([0.0, 0.0, 3.0]), np.zeros(3))
    _, traj = simulate_trajectory(model, t_end=1.0, dt=5e-3, state0=(q0, v0), newton_tol=1e-10)
    E = np.array([system.kinetic_energy(v) + system.strain_energy(q) for q, v in zip(traj.q, traj.v)])
    # the centrifugal stretch (rhoA w^2 L^2 / (8 EA) ~ 1e-7) is the only strain: its transient
    # dissipates ~EA eps^2 L ~ 1e-7 J of the 0.375 J: relative 1e-6
    assert abs(E[-1] - E[0]) / E[0] < 1e-5


def test_vectorised_outputs_match_per_step_evaluation() -> None:
    """Joint angles, drive torques and energies over a trajectory (vectorised over time) equal
    their one-configuration-at-a-time definitions."""
    from flexdyn.nonlinear.spatial.simulate3d import result_from_trajectory, simulate_trajectory

    model = cases.single_link_models(3)[1]
    model = FlexibleSystem(
        name="tilted driven link", dim=3, gravity=(0.0, 0.0, -9.81), beams=model.beams,
        point_masses=model.point_masses, outputs=model.outputs,
        joints=(Joint(name="hub", kind="revolute", b=Anchor(body="link", end="start"), axis=(0.3, 0.2, 1.0),
                      drive=PrescribedAngle(signal=SineSignal(amplitude=0.5, omega=20.0))),),
    )
    system, traj = simulate_trajectory(model, t_end=0.02, dt=1e-3)
    res = result_from_trajectory(model, system, traj)
    jc = system.joint("hub")
    angle = np.unwrap([jc.angle(q.x, q.R) for q in traj.q])
    assert np.abs(angle - res["joint_angle:hub"]).max() < 1e-14
    k = jc.n_rows - 1
    torque = []
    for i, q in enumerate(traj.q):
        _, _, Jb = jc.evaluate(q.x, q.R, float(traj.time[i]))
        torque.append(-traj.lam[i, jc.row + k] * float(Jb[k, 3:6] @ jc.n_b))
    assert np.abs(np.array(torque) - res["joint_torque:hub"]).max() < 1e-12 * max(1.0, np.abs(torque).max())
    energy = [system.kinetic_energy(v) + system.strain_energy(q) + system.gravity_potential(q)
              for q, v in zip(traj.q, traj.v)]
    total = res["energy:kinetic"] + res["energy:strain"] + res["energy:gravity"]
    assert np.abs(np.array(energy) - total).max() < 1e-12 * max(1.0, np.abs(energy).max())


def test_45_degree_bend_matches_the_literature() -> None:
    """Bathe & Bolourchi's 45-degree cantilever bend (R = 100, unit square section, E = 1e7,
    G = E/2, tip load 600 normal to its plane): a large 3D deflection with bending-torsion coupling,
    solved statically in 10 load steps with 8 straight segments of 2 elements."""
    E, G, I, A = 1e7, 5e6, 1.0 / 12.0, 1.0
    props = BeamProperties(EA=E * A, GAy=G * A * 5 / 6, GAz=G * A * 5 / 6, EIz=E * I, EIy=E * I,
                           GJ=G * 0.1406, rhoA=1.0, rhoIz=1e-3, rhoIy=1e-3, rhoJ=2e-3)
    R, n_seg = 100.0, 8
    th = np.linspace(0.0, math.pi / 4, n_seg + 1)
    pts = [(R * math.sin(t), R - R * math.cos(t), 0.0) for t in th]
    beams = tuple(Beam(name=f"s{i}", start=pts[i], end=pts[i + 1], n_elements=2, properties=props, y_axis=(0, 0, 1))
                  for i in range(n_seg))
    joints = [Joint(name="root", kind="clamp", b=Anchor(body="s0", end="start"))]
    joints += [Joint(name=f"w{i}", kind="clamp", a=Anchor(body=f"s{i - 1}", end="end"), b=Anchor(body=f"s{i}", end="start"))
               for i in range(1, n_seg)]
    from flexdyn.model.flexible import PointLoad

    model = FlexibleSystem(name="45-degree bend", dim=3, beams=beams, joints=tuple(joints),
                           loads=(PointLoad(name="P", at=Anchor(body=f"s{n_seg - 1}", end="end"), force=(0.0, 0.0, 600.0)),))
    q, _ = static_equilibrium(model, n_increments=10, tol=1e-8)
    tip = q.x[-1]
    # published tip positions scatter by ~0.3 between formulations: Bathe & Bolourchi (1979)
    # (47.2, 15.9, 53.4), Simo & Vu-Quoc (1986) (47.23, 15.79, 53.37), Cardona & Geradin (1988)
    # (47.04, 15.55, 53.50); tolerance 1 % of the tip displacement (|u| ~ 71) around Simo & Vu-Quoc
    ref = np.array([47.23, 15.79, 53.37])
    assert np.linalg.norm(tip - ref) < 0.01 * np.linalg.norm(ref - np.array(pts[-1]))


def test_step_halving_recovers_a_failed_step() -> None:
    """Steps too large for Newton (5 iterations allowed) are retried in halves and still land near
    the fine-step solution; every nominal output time is kept."""
    props = BeamProperties(EA=1e6, GAy=1e6, GAz=1e6, EIz=100.0, EIy=100.0, GJ=80.0, rhoA=1.0, rhoIz=1e-4,
                           rhoIy=1e-4, rhoJ=2e-4)
    model = FlexibleSystem(
        name="whip", dim=3, gravity=(0, 0, -9.81),
        beams=(Beam(name="b", start=(0, 0, 0), end=(0.8, 0, 0), n_elements=4, properties=props),),
        joints=(Joint(name="j", kind="revolute", b=Anchor(body="b", end="start"), axis=(0, 0, 1),
                      drive=PrescribedAngle(signal=SineSignal(amplitude=1.0, omega=15.0))),),
        outputs=(PointOutput(name="tip", at=Anchor(body="b", end="end")),),
    )
    coarse = simulate(model, t_end=0.2, dt=0.02, max_iterations=5)
    fine = simulate(model, t_end=0.2, dt=5e-4, output_every=40)
    assert len(coarse.time) == 11 and coarse.stats.steps > 10  # some steps were halved
    # the 20 ms steps Newton accepts leave the first bending mode (~55 rad/s, w h ~ 1) under-
    # resolved: its phase error bounds the tip error by ~1 % of the 0.8 m reach
    assert np.abs(coarse["point:tip"] - fine["point:tip"]).max() < 0.01 * 0.8

"""The compiled planar steps (`flexdyn.nonlinear.stepper2d`, `banded`) against the Python step of
`flexdyn.nonlinear.integrator`: the same scheme and Newton rules, so the same trajectories to
round-off. Observed differences are 1e-13 of the largest coordinate after 10,000 steps (the
residual sums and the banded LU run in another order than numpy's and LAPACK's); the tolerance,
1e-10 relative, leaves three orders of margin and is far below the Newton tolerance (1e-8 of
each DOF's scale, 1e-11 for an iteration on an old matrix), which any difference in the
algorithm would show at."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.model.flexible import (
    AppliedTorque, Anchor, Beam, BeamProperties, CompliantCylinder, DistanceConstraint, FlexibleSystem, Joint,
    PointLoad, RigidBody, SliderConstraint,
)
from flexdyn.model.signals import SineRampSignal, SineSignal
from flexdyn.nonlinear import banded
from flexdyn.nonlinear.integrator import simulate_problem
from flexdyn.nonlinear.system2d import System2D
from test_nonlinear_kernels2d import _slider_crank  # the same slider-crank

PROPS = BeamProperties(EA=1e7, GAy=3e6, EIz=20.0, rhoA=0.4, rhoIz=1e-7)


def test_banded_lu_solves_like_a_dense_solve() -> None:
    rng = np.random.default_rng(5)
    n, bw = 40, 4
    A = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - bw), min(n, i + bw + 1)):
            A[i, j] = rng.normal()
    A[np.arange(0, n, 3), np.arange(0, n, 3)] = 0.0  # zero pivots: the row interchanges are exercised
    AB = np.zeros((3 * bw + 1, n))
    for i in range(n):
        for j in range(max(0, i - bw), min(n, i + bw + 1)):
            AB[2 * bw + i - j, j] = A[i, j]
    ipiv = np.zeros(n, dtype=np.int64)
    assert banded.band_factor(AB, n, bw, bw, ipiv) == 0
    b = rng.normal(size=n)
    x = b.copy()
    banded.band_solve(AB, n, bw, bw, ipiv, x)
    # a well-posed random system: cond(A) ~ 1e2-1e3, so agreement to ~1e-13 relative
    assert np.abs(x - np.linalg.solve(A, b)).max() <= 1e-10 * np.abs(x).max()
    AB2 = np.zeros_like(AB)  # a singular matrix is reported, not divided by zero
    assert banded.band_factor(AB2, n, bw, bw, ipiv) == 1


def _every_feature() -> FlexibleSystem:
    """A torque-driven link under gravity with a clamped tip body, a shoe on a free ground
    slider tied to the tip by a distance that follows a signal, a block driven along a guide
    on the tip, a scaled point load and mass-proportional damping: every feature of the
    compiled step (consistent in the reference pose)."""
    L0 = math.hypot(0.1, 0.3)
    return FlexibleSystem(
        name="every-feature", dim=2, gravity=(0.0, -9.81), rayleigh_alpha=0.5,
        beams=(Beam(name="link", start=(0.0, 0.0), end=(0.5, 0.0), n_elements=4, properties=PROPS),),
        bodies=(RigidBody(name="tip", mass=0.3, inertia=1e-3, position=(0.6, 0.0)),
                RigidBody(name="shoe", mass=0.1, inertia=1e-4, position=(0.5, -0.3)),
                RigidBody(name="block", mass=0.05, inertia=1e-5, position=(0.65, 0.0))),
        joints=(
            Joint(name="O", kind="revolute", b=Anchor(body="link", end="start"),
                  drive=AppliedTorque(signal=SineSignal(amplitude=2.0, omega=40.0))),
            Joint(name="C", kind="clamp", a=Anchor(body="link", end="end"), b=Anchor(body="tip", offset=(-0.1, 0.0))),
        ),
        distances=(DistanceConstraint(name="rope", b=Anchor(body="shoe"), a=Anchor(body="tip"),
                                      length=SineSignal(offset=L0, amplitude=0.01, omega=30.0)),),
        sliders=(
            SliderConstraint(name="rail", b=Anchor(body="shoe"), point=(0.0, -0.3), direction=(1.0, 0.0)),
            SliderConstraint(name="carriage", b=Anchor(body="block"), a=Anchor(body="tip"), point=(0.6, 0.0),
                             direction=(1.0, 0.0), position=SineSignal(amplitude=0.01, omega=50.0)),
        ),
        loads=(PointLoad(name="push", at=Anchor(body="link", end="end"), force=(1.0, -5.0), moment=0.1,
                         scale=SineRampSignal(start=0.0, delta=1.0, duration=0.01)),),
    )


def _oil_law(length: float | np.ndarray) -> float | np.ndarray:
    """A position-dependent oil-column stiffness (N/m) that takes floats and arrays."""
    return 2e6 * (1.0 + 0.5 * np.asarray(length))


def _hydraulic() -> FlexibleSystem:
    """A beam boom on a ground pin, lifted by a compliant cylinder whose stiffness follows the
    piston length (a sine-ramp stroke) with viscous damping, a locked constant-stiffness
    cylinder holding a rigid bucket at its tip, and stiffness-proportional damping of beams and
    oil columns under gravity: the compiled cylinders and beam damping."""
    th = math.atan2(0.2, 1.0)  # the boom's angle: the cylinder's eye in the reference pose
    eye = np.array([1.0, 0.2]) + np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]) @ [-0.4, -0.05]
    stroke0 = float(np.linalg.norm(eye - [0.2, -0.4]))
    return FlexibleSystem(
        name="hydraulic", dim=2, gravity=(0.0, -9.81), rayleigh_beta=2e-4,
        beams=(Beam(name="boom", start=(0.0, 0.0), end=(1.0, 0.2), n_elements=5, properties=PROPS),),
        bodies=(RigidBody(name="bucket", mass=5.0, inertia=0.05, position=(1.1, 0.2)),),
        joints=(Joint(name="O", kind="revolute", b=Anchor(body="boom", end="start")),
                Joint(name="T", kind="revolute", a=Anchor(body="boom", end="end"), b=Anchor(body="bucket", offset=(-0.1, 0.0)))),
        cylinders=(
            CompliantCylinder(name="lift", b=Anchor(body="boom", end="end", offset=(-0.4, -0.05)), ground_point=(0.2, -0.4),
                              stiffness=_oil_law, damping=50.0,
                              length=SineRampSignal(start=stroke0, delta=0.05, duration=0.02)),
            CompliantCylinder(name="tilt", b=Anchor(body="bucket", offset=(0.05, -0.1)),
                              a=Anchor(body="boom", end="end", offset=(-0.2, -0.05)), stiffness=3e5),
        ),
    )


def _both_paths(model: FlexibleSystem, t_end: float, dt: float, **kw: float) -> tuple:
    out = []
    for compiled in (True, False):
        s = System2D(model)
        s.use_compiled_steps = compiled
        calls = [0]
        python_eval = s.evaluate_with_jacobian

        def counted(*a, **k):
            calls[0] += 1
            return python_eval(*a, **k)

        s.evaluate_with_jacobian = counted  # type: ignore[method-assign]
        tr = simulate_problem(s, t_end=t_end, dt=dt, **kw)
        out.append((tr, calls[0]))
    return out[0], out[1]


@pytest.mark.parametrize("model, t_end, dt", [(_slider_crank(6), 0.03, 1e-4),
                                              (_slider_crank(80), 2e-3, 2e-5),  # 249 unknowns: the wide models
                                              (_every_feature(), 0.03, 1e-4),
                                              (_hydraulic(), 0.03, 1e-4)])
def test_compiled_steps_follow_the_python_steps(model: FlexibleSystem, t_end: float, dt: float) -> None:
    (tc, calls_c), (tp, calls_p) = _both_paths(model, t_end, dt)
    assert calls_c == 1 < calls_p  # compiled: Python evaluated only the consistent start
    assert tc.stats.steps == tp.stats.steps and tc.stats.newton_iterations == tp.stats.newton_iterations
    assert tc.stats.factorizations == tp.stats.factorizations
    qc, qp = np.asarray(tc.q), np.asarray(tp.q)
    assert np.array_equal(tc.time, tp.time)
    scale = np.abs(qp).max()
    assert np.abs(qc - qp).max() <= 1e-10 * scale
    assert np.abs(qp - qp[0]).max() > 1e-3 * scale  # the model moved
    assert np.abs(tc.v - tp.v).max() <= 1e-8 * np.abs(tp.v).max()
    # the multipliers are not in the planar convergence test: the increment left in them by the
    # last iteration (different round-off in SuperLU, used above 200 unknowns on the Python
    # path) is amplified by 1/beta' ~ 1/h^2; observed 1e-8 relative on the 249-unknown rod
    assert np.abs(tc.lam - tp.lam).max() <= 1e-6 * np.abs(tp.lam).max()


def test_a_step_the_compiled_loop_cannot_take_goes_to_the_python_step() -> None:
    # three Newton iterations at most: some full steps fail and are retried (halved) in Python
    (tc, calls_c), (tp, _) = _both_paths(_slider_crank(6), 0.03, 4e-4, max_iterations=3)
    assert calls_c > 1  # the Python step took over at least once
    # both converged every (sub)step to the Newton tolerance, on possibly different step
    # sequences (the hand-back retries the full step once with a fresh matrix): the same
    # solution to the scheme's local error, here ~1e-6 of the coordinates
    assert np.array_equal(tc.time, tp.time)
    qc, qp = np.asarray(tc.q), np.asarray(tp.q)
    assert np.abs(qc - qp).max() <= 1e-5 * np.abs(qp).max()


def test_cylinder_tangents_match_finite_differences() -> None:
    s = System2D(_hydraulic())
    rng = np.random.default_rng(2)
    q = s.initial_state()[0] + 0.02 * rng.normal(size=s.n_tan)
    v = rng.normal(size=s.n_tan)
    _, K, C, N = s.spring_forces(q, v, 0.01, tangent=True)
    assert K is not None and C is not None and np.abs(N).min() > 10.0  # loaded: the geometric terms count
    # central differences, step 1e-7 (m, rad; the boom is 1 m): truncation ~ h^2 F''' ~ 1e-14 K,
    # round-off ~ 1e-16 |F| / h ~ 1e-9 of K's entries: agreement to 1e-6 of the largest entry
    h = 1e-7
    C_fd = np.zeros((s.n_tan, s.n_tan))
    for i in range(s.n_tan):
        d = np.zeros(s.n_tan)
        d[i] = h
        C_fd[:, i] = (s.spring_forces(q, v + d, 0.01)[0] - s.spring_forces(q, v - d, 0.01)[0]) / (2 * h)
    ix = np.ix_(s.free, s.free)
    # dF/dq also holds the damping force's change of direction (c l' d2l/dq2), which the tangent
    # leaves out like the beams' (Python and compiled alike): compare without damping velocity
    _, K0, _, _ = s.spring_forces(q, None, 0.01, tangent=True)
    K0_fd = np.zeros((s.n_tan, s.n_tan))
    for i in range(s.n_tan):
        d = np.zeros(s.n_tan)
        d[i] = h
        K0_fd[:, i] = (s.spring_forces(q + d, None, 0.01)[0] - s.spring_forces(q - d, None, 0.01)[0]) / (2 * h)
    assert K0 is not None
    assert np.abs(K0 - K0_fd[ix]).max() <= 1e-6 * np.abs(K0).max()
    assert np.abs(C - C_fd[ix]).max() <= 1e-6 * np.abs(C).max()


def test_outputs_across_batches() -> None:
    # 2500 steps: two batches (BATCH_STEPS = 2000), outputs every 7th step and the last
    (tc, _), (tp, _) = _both_paths(_slider_crank(6), 0.25, 1e-4, output_every=7)
    assert len(tc.time) == 2500 // 7 + 2 and np.array_equal(tc.time, tp.time)
    assert np.abs(np.asarray(tc.q) - np.asarray(tp.q)).max() <= 1e-10 * np.abs(np.asarray(tp.q)).max()

"""The compiled planar kernels (`flexdyn.nonlinear.kernels2d`). The beam kernels against the
vectorised numpy element (`beam2d`) on a randomly deformed four-bar (pins with body offsets, a
ground pin, a prescribed crank) and slider-crank: the same formulas, so they agree to round-off
(1e-12 relative to the largest entry; the sums run in a different order). The constraint
kernel, the only implementation of the constraints, against central finite differences of its
own values (Jacobian) and of G^T lam (Hessian) on a model with every kind: pins with offsets on
both sides, a clamp, distances between bodies and to ground, a driven slider guided by a turning
body and a free slider on ground."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.model.flexible import (
    Anchor, Beam, BeamProperties, DistanceConstraint, FlexibleSystem, Joint, PrescribedAngle, RigidBody,
    SliderConstraint,
)
from flexdyn.model.signals import SineSignal as Sine
from flexdyn.nonlinear.system2d import System2D

PROPS = BeamProperties(EA=1e7, GAy=3e6, EIz=20.0, rhoA=0.4, rhoIz=1e-7)


def _fourbar() -> FlexibleSystem:
    return FlexibleSystem(
        name="fourbar", dim=2,
        bodies=(RigidBody(name="crank", mass=0.1, inertia=1e-4, position=(0.0, 0.05), angle=math.pi / 2),
                RigidBody(name="rocker", mass=0.3, inertia=1e-3, position=(0.265, 0.146), angle=1.78)),
        beams=(Beam(name="coupler", start=(0.0, 0.1), end=(0.2306, 0.2919), n_elements=5, properties=PROPS),),
        joints=(
            Joint(name="O", kind="revolute", b=Anchor(body="crank", offset=(-0.05, 0.0)),
                  drive=PrescribedAngle(signal=Sine(amplitude=0.3, omega=5.0))),
            Joint(name="A", kind="revolute", a=Anchor(body="crank", offset=(0.05, 0.0)), b=Anchor(body="coupler", end="start")),
            Joint(name="B", kind="revolute", a=Anchor(body="coupler", end="end"), b=Anchor(body="rocker", offset=(0.15, 0.0))),
            Joint(name="D", kind="revolute", b=Anchor(body="rocker", offset=(-0.15, 0.0))),
        ),
    )


def _slider_crank(n_elements: int = 6) -> FlexibleSystem:
    return FlexibleSystem(
        name="slider-crank", dim=2,
        bodies=(RigidBody(name="crank", mass=0.4, inertia=3e-3, position=(0.0, 0.0)),
                RigidBody(name="slider", mass=0.08, inertia=1e-6, position=(0.45, 0.0))),
        beams=(Beam(name="rod", start=(0.15, 0.0), end=(0.45, 0.0), n_elements=n_elements, properties=PROPS),),
        joints=(
            Joint(name="O", kind="revolute", b=Anchor(body="crank"), drive=PrescribedAngle(signal=Sine(amplitude=1.0, omega=3.0))),
            Joint(name="A", kind="revolute", a=Anchor(body="crank", offset=(0.15, 0.0)), b=Anchor(body="rod", end="start")),
            Joint(name="B", kind="revolute", a=Anchor(body="rod", end="end"), b=Anchor(body="slider")),
        ),
        sliders=(SliderConstraint(name="guide", b=Anchor(body="slider"), point=(0.0, 0.0), direction=(1.0, 0.0)),),
    )


def _long_rod() -> FlexibleSystem:
    return _slider_crank(80)  # 249 free DOFs: above SPARSE_TANGENT_LIMIT, the sparse tangent path


@pytest.mark.parametrize("build", [_fourbar, _slider_crank, _long_rod])
def test_compiled_residual_and_tangent_match_the_python_path(build) -> None:
    s = System2D(build())
    rng = np.random.default_rng(3)
    q, _ = s.initial_state()
    q = q + 0.05 * rng.normal(size=q.size)  # large: the geometric terms and rotations matter
    v, vd = rng.normal(size=(2, q.size))
    lam = 100.0 * rng.normal(size=s.n_con)
    r, g, G, K, _ = s.evaluate_with_jacobian(q, v, vd, lam, 0.1, tangent=True)
    if build is _long_rod:
        import scipy.sparse as sp

        assert sp.issparse(K)
        K = K.toarray()
    # the Python reference: vectorised element, per-joint constraint loops
    F, K_el, _ = s.internal_force(q, v, tangent=True)
    Gf = s.constraint_jacobian_full(q)
    r_ref = (s.mass @ vd + F - s.external_force(q, 0.1) + Gf.T @ lam)[s.free]
    K_ref = K_el + s._constraint_hessian(q, lam)
    for got, ref in ((r, r_ref), (K, K_ref)):
        assert got.shape == ref.shape
        assert np.abs(got - ref).max() <= 1e-12 * max(np.abs(ref).max(), 1.0)
    r2, g2, G2, K2, _ = s.evaluate_with_jacobian(q, v, vd, lam, 0.1, tangent=False)
    assert K2 is None and np.allclose(r2, r, rtol=0, atol=1e-12 * np.abs(r).max()) and np.array_equal(g2, g) and np.array_equal(G2, G)


def _every_constraint() -> FlexibleSystem:
    """Three rigid bodies and a beam: every constraint kind, at offsets, with signals."""
    return FlexibleSystem(
        name="all-kinds", dim=2,
        bodies=(RigidBody(name="arm", mass=1.0, inertia=0.1, position=(0.1, 0.2), angle=0.3),
                RigidBody(name="block", mass=0.5, inertia=0.01, position=(0.5, 0.4), angle=-0.2),
                RigidBody(name="shoe", mass=0.2, inertia=0.01, position=(0.0, -0.3), angle=0.1)),
        beams=(Beam(name="link", start=(0.3, 0.3), end=(0.7, 0.5), n_elements=3, properties=PROPS),),
        joints=(
            Joint(name="O", kind="revolute", b=Anchor(body="arm", offset=(-0.1, 0.05))),
            Joint(name="A", kind="revolute", a=Anchor(body="arm", offset=(0.15, -0.02)),
                  b=Anchor(body="link", end="start", offset=(0.01, 0.02))),
            Joint(name="C", kind="clamp", a=Anchor(body="link", end="end"), b=Anchor(body="block", offset=(0.03, -0.04))),
        ),
        distances=(
            DistanceConstraint(name="d1", b=Anchor(body="block", offset=(0.05, 0.02)),
                               a=Anchor(body="arm", offset=(0.02, 0.07)), length=Sine(offset=0.45, amplitude=0.01, omega=4.0)),
            DistanceConstraint(name="d2", b=Anchor(body="shoe", offset=(0.02, 0.01)), ground_point=(-0.4, -0.5)),
        ),
        # the guides pass through b in the reference pose (checked when the system is built)
        sliders=(
            SliderConstraint(name="s1", b=Anchor(body="shoe", offset=(0.01, -0.03)), a=Anchor(body="arm"),
                             point=(0.012945044, -0.328851791), direction=(0.3, -1.0), position=Sine(amplitude=0.02, omega=3.0)),
            SliderConstraint(name="s2", b=Anchor(body="block", offset=(-0.02, 0.03)), point=(0.486358748, 0.433375384),
                             direction=(1.0, 0.1)),
        ),
    )


def test_constraint_jacobian_and_hessian_match_finite_differences() -> None:
    s = System2D(_every_constraint())
    assert {int(k) for k in s.con_kind} == {0, 1, 2, 3}
    rng = np.random.default_rng(7)
    q0, _ = s.initial_state()
    q = q0 + 0.1 * rng.normal(size=q0.size)
    lam = rng.normal(size=s.n_con)
    t = 0.2
    G = s._constraints(q, lam, t, False)[1]
    # central differences, step 1e-6 (m or rad; the model is ~0.5 m): truncation ~ h^2 g''' / 6
    # ~ 1e-13, round-off ~ 1e-16 / h ~ 1e-10 of the entries (O(1)): agreement to 1e-8
    h = 1e-6
    G_fd = np.zeros_like(G)
    H_fd = np.zeros((s.n_tan, s.n_tan))
    for i in range(s.n_tan):
        dq = np.zeros(s.n_tan)
        dq[i] = h
        gp, Gp, _ = s._constraints(q + dq, lam, t, False)
        gm, Gm, _ = s._constraints(q - dq, lam, t, False)
        G_fd[:, i] = (gp - gm) / (2 * h)
        H_fd[:, i] = (Gp.T @ lam - Gm.T @ lam) / (2 * h)
    assert np.abs(G - G_fd).max() <= 1e-8 * np.abs(G).max()
    H = s._constraint_hessian(q, lam)
    H_ref = H_fd[np.ix_(s.free, s.free)]
    assert np.abs(H_ref).max() > 0.1  # the test sees the terms it checks
    assert np.abs(H - H_ref).max() <= 1e-8 * np.abs(H_ref).max()
    # the values against the anchors' positions (an independent evaluation of the points)
    g = s.constraint_values(q, t)
    pos = lambda body, off, end=None: s.anchor_positions(q, Anchor(body=body, offset=off, end=end))  # noqa: E731
    row_a = next(c.row for c in s.cons if c.joint == "A")
    assert np.allclose(g[row_a: row_a + 2], pos("link", (0.01, 0.02), "start") - pos("arm", (0.15, -0.02)), atol=1e-15)
    length0 = float(np.linalg.norm(np.array([0.02 * math.cos(0.1) - 0.01 * math.sin(0.1),
                                             0.02 * math.sin(0.1) + 0.01 * math.cos(0.1)]) + [0.0, -0.3] - [-0.4, -0.5]))
    d2 = float(np.linalg.norm(pos("shoe", (0.02, 0.01)) - [-0.4, -0.5])) - length0
    assert abs(g[s.distance_rows["d2"]] - d2) <= 1e-15
    d1 = float(np.linalg.norm(pos("block", (0.05, 0.02)) - pos("arm", (0.02, 0.07)))) - (0.45 + 0.01 * math.sin(4.0 * t))
    assert abs(g[s.distance_rows["d1"]] - d1) <= 1e-15
    row_s2 = s.sliders[1][-1]
    n = np.array([-0.1, 1.0]) / math.hypot(1.0, 0.1)
    assert abs(g[row_s2] - float(n @ (pos("block", (-0.02, 0.03)) - [0.486358748, 0.433375384]))) <= 1e-15
    assert abs(g[row_s2 + 1] - (q[3 * s.body_node["block"] + 2] + 0.2)) <= 1e-15


def test_compiled_beam_damping_matches_the_numpy_element() -> None:
    from flexdyn.nonlinear import beam2d, kernels2d

    s = System2D(_slider_crank())
    rng = np.random.default_rng(11)
    q = s.initial_state()[0] + 0.05 * rng.normal(size=s.n_tan)
    v = rng.normal(size=s.n_tan)
    beta = 3e-3
    F = np.zeros(s.n_tan)
    kernels2d.beam_forces(q, s.conn, s.L0, s.EA, s.GA, s.EI, F, v, beta)
    n_el = len(s.L0)
    K, C = np.zeros((n_el, 6, 6)), np.zeros((n_el, 6, 6))
    kernels2d.beam_tangent(q, s.conn, s.L0, s.EA, s.GA, s.EI, s.free_map, np.zeros((1, 1)), K, False, C, beta)
    fe, Ke, Ce = beam2d.internal_forces(q[s.edofs], s.L0, s.EA, s.GA, s.EI, tangent=True, rate=v[s.edofs], beta=beta)
    F_ref = np.bincount(s.edofs.ravel(), weights=fe.ravel(), minlength=s.n_tan)
    for got, ref in ((F, F_ref), (K, Ke), (C, Ce)):
        assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()

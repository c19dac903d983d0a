"""The 3D iteration matrix on its fixed band pattern (`flexdyn.nonlinear.spatial.iteration3d`):
entry by entry against the integrator's dense formula, and the runs it gives."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexdyn.model.flexible import FlexibleSystem
from flexdyn.nonlinear.spatial import system3d
from flexdyn.nonlinear.spatial.iteration3d import TangentBlocks, fill_band
from flexdyn.nonlinear.spatial.rotations import right_jacobian
from flexdyn.nonlinear.spatial.simulate3d import simulate
from flexdyn.nonlinear.spatial.system3d import System3D

from test_nonlinear3d_core import _two_body_model
from test_sliders3d import _arm_with_slider

RNG = np.random.default_rng(20261216)


def _damped(model: FlexibleSystem) -> FlexibleSystem:
    return dataclasses.replace(model, rayleigh_alpha=0.7, rayleigh_beta=2e-4)


MODELS = {"clamps, revolute, rigid body": lambda: _damped(_two_body_model()),
          "sliders on a beam and on ground": lambda: _damped(_arm_with_slider(True))}


@pytest.mark.parametrize("name", list(MODELS))
def test_band_holds_the_integrators_iteration_matrix(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    """Every entry of the band equals the dense ``[[M + g'(C_gyro + alpha M + beta K) + b' K T,
    G^T], [G T, 0]]`` of `flexdyn.nonlinear.integrator` at a random configuration, velocity and
    increment (round-off only: the same products summed in another order), and no entry of that
    matrix lies outside the band."""
    s = System3D(MODELS[name]())
    assert s.pattern is not None
    q = s.integrate(s.initial_state()[0], 0.1 * RNG.normal(size=s.n_tan))
    v = RNG.normal(size=s.n_tan)
    dq = 0.05 * RNG.normal(size=s.n_tan)
    bp, gp = 3e-6, 2e-3
    r_b, g_b, G, parts, _ = s.evaluate(q, v, np.zeros(s.n_tan), np.zeros(s.n_con), 0.2, tangent=True)
    assert isinstance(parts, TangentBlocks)
    # the dense formula, built from the dense path's own pieces
    K = s.stiffness(q)
    Cg = s.gyroscopic(v, tangent=True)[1]
    C = np.asarray(Cg) + s.model.rayleigh_alpha * s.mass + s.model.rayleigh_beta * K
    n, m = s.n_tan, s.n_con
    A = np.zeros((n + m, n + m))
    A[:n, :n] = s.mass + gp * C + bp * s.times_tangent_operator(K, dq)
    A[:n, n:] = G.T
    A[n:, :n] = s.times_tangent_operator(G, dq)
    p = s.pattern
    AB = np.zeros(p.shape)
    fill_band(AB.reshape(-1), p.mass_band, 1.0 + gp * s.model.rayleigh_alpha, parts.elements, s.conn, p.el_pos, bp,
              gp * s.model.rayleigh_beta, parts.gyro, p.node_pos, gp, G, p.con_row, p.con_node, p.con_lower,
              p.con_upper, right_jacobian(dq.reshape(-1, 6)[:, 3:]))
    i, j = np.meshgrid(np.arange(n + m), np.arange(n + m), indexing="ij")
    offset = p.perm[i] - p.perm[j]
    inside = np.abs(offset) <= p.bw
    assert np.all(A[~inside] == 0.0)
    band = AB[2 * p.bw + offset[inside], p.perm[j[inside]]]
    # entries up to ~1e6 (EA / L); summation order differs: 1e-15 relative to the largest entry
    assert np.abs(band - A[inside]).max() <= 1e-14 * np.abs(A).max()
    # the residual of the blocks path is the dense path's
    monkeypatch.setattr(system3d, "BAND_PATTERN", False)
    dense = System3D(MODELS[name]())
    r_d, g_d, G_d, _, _ = dense.evaluate(q, v, np.zeros(n), np.zeros(m), 0.2, tangent=True)
    assert np.abs(r_b - r_d).max() <= 1e-12 * max(1.0, np.abs(r_d).max())
    assert np.array_equal(g_b, g_d) and np.array_equal(G, G_d)
    # the factor solves the assembled system
    b = RNG.normal(size=n + m)
    x = s.factor_iteration_matrix(parts, G, dq, bp, gp).solve(b)
    # backward stability of LU with partial pivoting: |A x - b| <~ n eps |A| |x| (growth factor ~1 here)
    assert np.abs(A @ x - b).max() <= 1e-15 * (n + m) * np.abs(A).max() * np.abs(x).max()


def test_banded_run_equals_the_dense_run_with_sliders(monkeypatch: pytest.MonkeyPatch) -> None:
    """A driven-slider model on the band path runs as the dense path does (the same
    matrix, another LU: the Newton iterates differ by round-off, far below the 1e-8 tolerance)."""
    model = _arm_with_slider(True)
    assert System3D(model).pattern is not None
    band = simulate(model, t_end=0.05, dt=2e-3)
    monkeypatch.setattr(system3d, "BAND_PATTERN", False)
    dense = simulate(model, t_end=0.05, dt=2e-3)
    assert np.abs(np.asarray(band["slider_position:sleeve"]) - np.asarray(dense["slider_position:sleeve"])).max() < 1e-10
    assert band.stats.newton_iterations == dense.stats.newton_iterations


def test_a_mass_entry_off_the_pattern_is_refused() -> None:
    """The pattern holds the mass only on node and element blocks; a coupling between two nodes
    no element joins would be dropped silently, so it is an error."""
    from flexdyn.nonlinear.spatial.iteration3d import IterationPattern

    conn = np.array([[0, 1], [1, 2]], dtype=np.int64)
    mass = np.eye(18)
    IterationPattern(3, conn, [(0,), (0, 2)], mass)  # on the pattern: accepted
    mass[0, 12] = mass[12, 0] = 0.1  # nodes 0 and 2: no element between them
    with pytest.raises(ValueError, match="outside the element and node blocks"):
        IterationPattern(3, conn, [(0,), (0, 2)], mass)

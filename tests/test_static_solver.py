"""The one static solver (`flexdyn.nonlinear.quasi_static.solve_equilibrium`) of the 2D and 3D
engines: its protocol on a problem with a known answer, and the diagnosis both engines share."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.errors import SolverError
from flexdyn.model.flexible import Anchor, Beam, BeamProperties, FlexibleSystem, PointLoad
from flexdyn.nonlinear.quasi_static import StaticState, saddle_matrix, solve_equilibrium
from flexdyn.nonlinear.simulate import solve_static
from flexdyn.nonlinear.spatial.simulate3d import static_equilibrium


class _Hardening:
    """``k x + c x^3 + lam = f`` with the constraint ``x - y = 0`` on two unknowns ``(x, y)``,
    ``y`` springless: the answer is the real root of ``c x^3 + k x = f`` (Cardano) with ``lam``
    the force the constraint carries (0: ``y`` has no spring to balance it)."""

    singular_hint = "test problem"

    def __init__(self, k: float, c: float, f: float) -> None:
        self.k, self.c, self.f = k, c, f
        self.scale = np.ones(2)
        self.updates = 0

    def linearise(self, q, lam, t, factor):  # type: ignore[no-untyped-def]
        x, y = q
        G = np.array([[1.0, -1.0]])
        r = np.array([self.k * x + self.c * x**3 - factor * self.f, 0.0]) + G.T @ lam
        K = np.array([[self.k + 3 * self.c * x**2, 0.0], [0.0, 0.0]])
        return r, np.array([x - y]), K, G

    def update(self, q, dx):  # type: ignore[no-untyped-def]
        self.updates += 1
        return q + dx

    def solve(self, K, G, rhs):  # type: ignore[no-untyped-def]
        return np.linalg.solve(saddle_matrix(K, G), rhs)

    def describe(self, i: int) -> str:
        return ("x", "y", "tie")[i]


def test_the_protocol_finds_the_cubic_root_and_the_constraint_force() -> None:
    # y carries no spring, so the tie's multiplier must balance r_y = 0 - lam: lam = 0 at the
    # solution; x solves c x^3 + k x = f; f = 10, k = c = 1 -> x = 2 exactly (8 + 2 = 10)
    problem = _Hardening(1.0, 1.0, 10.0)
    state = solve_equilibrium(problem, np.zeros(2), np.zeros(1), 0.0, n_increments=5, max_step=0.5)
    assert isinstance(state, StaticState)
    # converged to tol 1e-10 of the unit scale; Newton is quadratic, so the error is far below it
    assert state.q[0] == pytest.approx(2.0, abs=1e-12) and state.q[1] == pytest.approx(2.0, abs=1e-12)
    assert abs(state.lam[0]) < 1e-12
    assert problem.updates >= 5  # at least one Newton update per increment


def test_no_convergence_names_load_factor_row_and_what_to_try() -> None:
    with pytest.raises(SolverError) as info:
        solve_equilibrium(_Hardening(1.0, 1.0, 1e6), np.zeros(2), np.zeros(1), 0.5, n_increments=2,
                          max_step=0.01, max_iterations=3)
    err = info.value
    assert err.time == 0.5 and err.step == 1 and err.where == ("x",)
    assert "load factor 0.5" in str(err) and "more load increments" in str(err)


def test_both_engines_report_a_singular_tangent_the_same_way() -> None:
    # an unsupported beam under a load is a mechanism: no static equilibrium, in 2D and in 3D
    p2 = BeamProperties(EA=1e3, GAy=1e3, EIz=1.0, rhoA=1.0, rhoIz=0.0)
    m2 = FlexibleSystem(name="free", dim=2, beams=(Beam(name="b", start=(0, 0), end=(1, 0), n_elements=2, properties=p2),),
                        loads=(PointLoad(name="P", at=Anchor(body="b", end="end"), force=(0.0, 1.0)),))
    p3 = BeamProperties(EA=1e3, GAy=1e3, GAz=1e3, EIz=1.0, EIy=1.0, GJ=1.0, rhoA=1.0, rhoIz=1e-3, rhoIy=1e-3,
                        rhoJ=2e-3)
    m3 = FlexibleSystem(name="free3", dim=3, beams=(Beam(name="b", start=(0, 0, 0), end=(1, 0, 0), n_elements=2,
                                                         properties=p3),),
                        loads=(PointLoad(name="P", at=Anchor(body="b", end="end"), force=(0.0, 0.0, 1.0)),))
    for run in (lambda: solve_static(m2, n_increments=1), lambda: static_equilibrium(m3, n_increments=1)):
        with pytest.raises(SolverError) as info:
            run()
        err = info.value
        assert "singular static tangent at load factor 1" in str(err)
        assert err.time == 0.0 and err.step == 1 and err.residual is not None and err.where

"""The co-rotated structure assembled in body axes from the start, against the global one turned.

`InstantaneousStructure.stacked_states(frame="co-rotated")` takes the members' body-frame
matrices and the one `body_mass` as they are and turns only rows and vectors; the formula it
replaced assembled in global axes and turned every matrix (`flexdyn.ked.corotation.rotate_stack`,
``R^T A R``). Both are the same matrices in exact arithmetic; in floating point each entry is a
different sum of at most a few dozen products of entries of ``A`` with cosines and sines, so
they agree to ``n eps max|A|`` (57 DOFs: 1.3e-14; the tests allow 1e-13 of the largest entry,
measured 2e-16..5e-16). The bases ``T`` are different orthonormal bases of one null space:
their projectors ``T T^T`` agree (1e-12: round-off amplified by the constraints' conditioning,
measured 9e-16).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import SolverError
from flexdyn.ked.corotation import rotate_stack, turn_matrices
from flexdyn.ked.geometric import centrifugal_softening_along, geometric_stiffness_along, quasi_static_stacked
from flexdyn.ked.simulate import prepared_states
from flexdyn.ked.structure import build_structure
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.rigid import solve_rigid_motion

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ROUND_OFF = 1e-13  # of the largest entry: n eps = 1.3e-14 for 57 DOFs, with margin


@pytest.fixture(scope="module", params=[("forging_dds", "lifting", "all"), ("forging_dds", "lifting", "links"),
                                        ("simeon_slider_crank", None, "all")])
def case(request):
    example, case_name, flexible = request.param
    mech = load_mechanism(EXAMPLES / f"{example}.toml")
    case_name = case_name or next(iter(mech.cases))
    rigid = solve_rigid_motion(mech, case_name)
    s = build_structure(mech, mech.case(case_name), flexible)
    rows = np.arange(0, len(rigid.time), max(1, len(rigid.time) // 23))
    return s, rigid, rows


def _close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(b))), 1e-300)
    assert np.max(np.abs(a - b)) <= ROUND_OFF * scale, what


def _projector(T: np.ndarray) -> np.ndarray:
    return T @ np.transpose(T, (0, 2, 1))


def test_body_axes_assembly_is_the_global_one_turned(case) -> None:
    s, rigid, rows = case
    q, qd, qdd, t = rigid.q[rows], rigid.qd[rows], rigid.qdd[rows], rigid.time[rows]
    dash = np.full(len(s.cyl_flex), 3.0e4) if len(s.cyl_flex) else None
    glob = s.stacked_states(q, qd, qdd, t, cylinder_damping=dash)
    want = rotate_stack(s, glob, q)
    got = s.stacked_states(q, qd, qdd, t, cylinder_damping=dash, frame="co-rotated")
    assert got.M.shape == (s.n_dof, s.n_dof)  # one mass matrix for every instant
    _close(np.broadcast_to(got.M, want.M.shape), want.M, "M")
    _close(got.K, want.K, "K")
    for f in ("P", "P_gravity", "P_external"):
        _close(getattr(got, f), getattr(want, f), f)
    if dash is not None:
        assert got.C is not None and want.C is not None
        _close(got.C, want.C, "C")
    assert np.max(np.abs(_projector(got.T) - _projector(want.T))) <= 1e-12
    # symmetric as assembled, exactly (K0 symmetric, each b_i b_j one product)
    assert np.array_equal(got.K, np.transpose(got.K, (0, 2, 1)))
    assert np.array_equal(got.M, got.M.T)
    # T's first columns are the unit vectors of the DOFs no joint touches
    free = got.free_dofs
    assert free is not None and len(free) < s.n_dof
    assert np.array_equal(got.T[:, free, : len(free)], np.broadcast_to(np.eye(len(free)), (len(rows), len(free), len(free))))
    assert not np.any(got.T[:, free, len(free):]) and not np.any(np.delete(got.T[:, :, : len(free)], free, axis=1))


def test_the_body_mass_is_shared_and_read_only(case) -> None:
    s, rigid, rows = case
    states = prepared_states(s, rigid, rows[:5])
    assert all(st.M is states[0].M for st in states) and states[0].M is s.body_mass()
    with pytest.raises(ValueError):
        states[0].M[0, 0] = 1.0


def test_geometric_stiffness_in_body_axes_is_the_global_one_turned(case) -> None:
    s, rigid, rows = case
    q = rigid.q[rows]
    stack = s.stacked_states(q, rigid.qd[rows], rigid.qdd[rows], rigid.time[rows])
    z = quasi_static_stacked(stack.K, stack.T, stack.P)
    want = turn_matrices(s, geometric_stiffness_along(s, rigid, rows, z), q)
    got = geometric_stiffness_along(s, rigid, rows, z, frame="co-rotated")
    _close(got, want, "K_geo")
    assert np.array_equal(got, np.transpose(got, (0, 2, 1)))
    # and the centrifugal softening from the shared body mass is the one from the turned masses
    soft = centrifugal_softening_along(s, s.body_mass(), rigid.qd[rows])
    _close(soft, centrifugal_softening_along(s, rotate_stack(s, stack, q).M, rigid.qd[rows]), "softening")
    # added in place into a stack: K + K_geo to round-off (an entry's terms summed in another
    # order), the softening's one term per entry bit for bit; symmetric still
    K = s.stacked_states(q, rigid.qd[rows], rigid.qdd[rows], rigid.time[rows], frame="co-rotated").K
    want_sum = K + got
    assert geometric_stiffness_along(s, rigid, rows, z, frame="co-rotated", into=K) is K
    _close(K, want_sum, "K + K_geo")
    want_sum = K + soft
    assert centrifugal_softening_along(s, s.body_mass(), rigid.qd[rows], into=K) is K
    np.testing.assert_array_equal(K, want_sum)
    assert np.array_equal(K, np.transpose(K, (0, 2, 1)))


def test_quasi_static_kernel_is_the_dense_solve(case) -> None:
    """The compiled solve (Cholesky of ``T^T K T``, gathering the unheld DOFs' part) against the
    dense formula it replaced, ``T solve(T^T K T, T^T P)``: both backward stable, so they agree
    to cond(T^T K T) eps of the response (the forging structure's cond ~1e6: 1e-9 allowed)."""
    s, rigid, rows = case
    stack = s.stacked_states(rigid.q[rows], rigid.qd[rows], rigid.qdd[rows], rigid.time[rows], frame="co-rotated")
    T, K, P = stack.T, stack.K, stack.P
    Tt = np.transpose(T, (0, 2, 1))
    want = np.einsum("sij,sj->si", T, np.linalg.solve(Tt @ K @ T, np.einsum("sij,sj->si", Tt, P)[:, :, None])[:, :, 0])
    cond = float(np.max(np.linalg.cond(Tt @ K @ T)))
    tol = 10 * cond * np.finfo(float).eps * float(np.max(np.abs(want)))
    for free in (stack.free_dofs, None):
        assert np.max(np.abs(quasi_static_stacked(K, T, P, free) - want)) <= tol


def test_quasi_static_of_a_mechanism_is_an_error() -> None:
    K = np.zeros((1, 3, 3))
    K[0, 0, 0] = K[0, 1, 1] = 1.0  # the third DOF has no stiffness
    with pytest.raises(SolverError, match="not positive definite"):
        quasi_static_stacked(K, np.eye(3)[None], np.ones((1, 3)))

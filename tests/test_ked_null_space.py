"""`flexdyn.ked.constraints.null_space_stack`: orthonormal bases of the constraints' null spaces.

The SVD is taken of the columns the joints touch alone (the other DOFs are free: their unit
vectors are in every null space). Each basis must be orthonormal, lie in the kernel of its
instant's ``C``, have the right dimension ``n - rank`` (a redundant constraint detected), and span
the space the full SVD's basis spans (the old formula: the same projector ``T T^T``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import SolverError
from flexdyn.ked.constraints import null_space_stack
from flexdyn.ked.structure import build_structure
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.rigid import solve_rigid_motion

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EPS = np.finfo(float).eps


def _full_svd_basis(C: np.ndarray) -> np.ndarray:
    """The formula it replaced: SVD of the whole ``C^T``, rank at 1e-10 of the largest value."""
    U, S, _ = np.linalg.svd(np.transpose(C, (0, 2, 1)), full_matrices=True)
    r = int(np.sum(S[0] > 1e-10 * S[0, 0]))
    return U[:, :, r:]


def _check(C: np.ndarray, T: np.ndarray, rank: int) -> None:
    ns, _, n = C.shape
    assert T.shape == (ns, n, n - rank)
    scale = float(np.max(np.abs(C)))
    # round-off of a Householder/SVD basis: a few eps per entry times sqrt(n) per product
    tol = 10 * np.sqrt(n) * EPS
    for k in range(ns):
        assert np.max(np.abs(T[k].T @ T[k] - np.eye(n - rank))) <= tol
        assert np.max(np.abs(C[k] @ T[k])) <= tol * scale  # in the kernel of this instant's C
    old = _full_svd_basis(C)
    # the same space: equal projectors (both orthonormal bases of one null space, far from rank loss)
    assert np.max(np.abs(T @ np.transpose(T, (0, 2, 1)) - old @ np.transpose(old, (0, 2, 1)))) <= 1e3 * tol


def _sparse_constraints(rng: np.random.Generator, ns: int, rows: int, n: int, touched: np.ndarray) -> np.ndarray:
    C = np.zeros((ns, rows, n))
    C[:, :, touched] = rng.standard_normal((ns, rows, len(touched)))
    return C


def test_independent_constraints_on_few_dofs() -> None:
    rng = np.random.default_rng(3)
    C = _sparse_constraints(rng, 7, 5, 20, np.array([1, 2, 3, 8, 9, 10, 15]))
    T = null_space_stack(C, 20, np.arange(7.0), "test")
    _check(C, T, 5)
    # the untouched DOFs' unit vectors are columns of T as they are
    assert np.array_equal(T[:, 0, 0], np.ones(7))


def test_a_redundant_constraint_is_detected() -> None:
    """A row that is a combination of two others (a doubled joint) holds nothing more: the rank
    is one less than the rows, and T keeps the DOF the full SVD keeps."""
    rng = np.random.default_rng(5)
    C = _sparse_constraints(rng, 4, 6, 18, np.array([0, 4, 5, 6, 11, 12, 13, 17]))
    C[:, 5] = 0.7 * C[:, 1] - 1.3 * C[:, 3]
    T = null_space_stack(C, 18, np.arange(4.0), "test")
    _check(C, T, 5)


def test_a_rank_change_is_a_singular_configuration() -> None:
    rng = np.random.default_rng(7)
    C = _sparse_constraints(rng, 3, 4, 12, np.arange(2, 9))
    C[2, 3] = C[2, 0]  # the last instant loses a rank
    with pytest.raises(SolverError, match="change rank"):
        null_space_stack(C, 12, np.array([0.0, 0.1, 0.2]), "test")


def test_all_zero_rows_hold_nothing() -> None:
    T = null_space_stack(np.zeros((2, 3, 6)), 6, np.zeros(2), "test")
    assert np.array_equal(T, np.broadcast_to(np.eye(6), (2, 6, 6)))


def test_the_forging_structures_constraints() -> None:
    """The real joints: each instant's basis against the full SVD's, over a lift."""
    mech = load_mechanism(EXAMPLES / "forging_dds.toml")
    rigid = solve_rigid_motion(mech, "lifting")
    for flexible in ("all", "links", "cylinders"):
        s = build_structure(mech, mech.case("lifting"), flexible)
        rows = np.arange(0, len(rigid.time), 17)
        C = s.constraint_matrices(rigid.q[rows])
        T = null_space_stack(C, s.n_dof, rigid.time[rows], mech.name)
        rank = s.n_dof - _full_svd_basis(C).shape[2]
        _check(C, T, rank)


def test_the_qr_certifies_full_rank_and_refuses_a_redundant_row() -> None:
    """The compiled Householder path is taken only where full rank is certain: certified for
    independent rows, refused (the SVD decides) for a row that repeats a combination of others."""
    from flexdyn.ked.constraints import _householder_null_spaces

    rng = np.random.default_rng(9)
    C = rng.standard_normal((3, 4, 9))
    T = np.empty((3, 9, 5))
    certain = np.empty(3, dtype=np.bool_)
    _householder_null_spaces(C, T, certain)
    assert certain.all()
    assert np.max(np.abs(C @ T)) <= 10 * np.sqrt(9) * EPS * np.max(np.abs(C))
    C[1, 3] = C[1, 0] + C[1, 2]
    _householder_null_spaces(C, T, certain)
    assert certain.tolist() == [True, False, True]


def test_more_rows_than_touched_dofs() -> None:
    """Three rows on two touched DOFs (rank 2): both are held, the other DOFs stay free."""
    C = np.zeros((2, 3, 5))
    C[:, 0, 1], C[:, 1, 3], C[:, 2, 1], C[:, 2, 3] = 1.0, 2.0, 1.0, -1.0
    T = null_space_stack(C, 5, np.zeros(2), "test")
    _check(C, T, 2)

"""Sparse assembly and the constraint transformation u = T y."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from flexdyn.errors import ModelError
from flexdyn.fem.assembly import assemble, assemble_vector, constraint_map


def test_assembly_sums_duplicates_like_a_dense_loop() -> None:
    rng = np.random.default_rng(0)
    n_dof, n_el, k = 15, 30, 4
    dofs = np.array([rng.choice(n_dof, k, replace=False) for _ in range(n_el)])
    blocks = rng.normal(size=(n_el, k, k))
    dense = np.zeros((n_dof, n_dof))
    for d, b in zip(dofs, blocks):
        dense[np.ix_(d, d)] += b
    K = assemble(n_dof, dofs, blocks)
    assert sp.isspmatrix_csr(K)
    np.testing.assert_allclose(K.toarray(), dense, atol=1e-13)
    vec = rng.normal(size=(n_el, k))
    ref = np.zeros(n_dof)
    for d, v in zip(dofs, vec):
        ref[d] += v
    np.testing.assert_allclose(assemble_vector(n_dof, dofs, vec), ref, atol=1e-13)


def test_assembly_checks_shapes_and_ranges() -> None:
    with pytest.raises(ValueError, match="must lie in"):
        assemble(3, np.array([[0, 3]]), np.zeros((1, 2, 2)))
    with pytest.raises(ValueError, match="must be"):
        assemble(3, np.array([[0, 1]]), np.zeros((1, 3, 3)))


def test_supports_only_is_slicing() -> None:
    cmap = constraint_map(6, [0, 4])
    assert cmap.free is not None and cmap.free.tolist() == [1, 2, 3, 5]
    K = sp.csr_matrix(np.arange(36.0).reshape(6, 6))
    np.testing.assert_array_equal(cmap.reduce_matrix(K).toarray(), K.toarray()[np.ix_([1, 2, 3, 5], [1, 2, 3, 5])])
    u = cmap.expand(np.array([1.0, 2.0, 3.0, 4.0]))
    np.testing.assert_array_equal(u, [0, 1, 2, 3, 0, 4])


def test_multipoint_constraints_are_satisfied_exactly_and_span_the_null_space() -> None:
    rng = np.random.default_rng(3)
    n = 12
    C = np.zeros((4, n))
    C[0, [2, 5]] = [1.0, -1.0]          # tie
    C[1, [3, 4]] = [0.6, 0.8]           # inclined roller
    C[2, [1, 7, 9]] = [1.0, -2.0, 0.5]  # general MPC
    C[3] = 2 * C[0] - C[2]              # redundant
    fixed = [0, 11]
    cmap = constraint_map(n, fixed, C)
    T = cmap.T.toarray()
    assert cmap.n_redundant == 1
    assert T.shape == (n, n - len(fixed) - 3)
    np.testing.assert_allclose(C @ T, 0, atol=1e-14)
    np.testing.assert_allclose(T[fixed], 0)
    # T spans the whole admissible space {u : u_fixed = 0, C u = 0}: same dimension, same span
    stacked = np.vstack([C, np.eye(n)[fixed]])
    rank = np.linalg.matrix_rank(stacked)
    basis = np.linalg.svd(stacked)[2][rank:].T
    assert basis.shape[1] == T.shape[1]
    assert np.linalg.matrix_rank(np.hstack([T, basis])) == T.shape[1]


def test_constrained_static_solve_matches_lagrange_multipliers() -> None:
    rng = np.random.default_rng(5)
    n = 8
    B = rng.normal(size=(n, n))
    K = B @ B.T + n * np.eye(n)
    f = rng.normal(size=n)
    C = np.zeros((2, n))
    C[0, [1, 2]] = [1, -1]
    C[1, [4, 5, 6]] = [1, 1, 1]
    cmap = constraint_map(n, [0], C)
    y = np.linalg.solve(cmap.reduce_matrix(K).toarray(), cmap.reduce_vector(f))
    u = cmap.expand(y)
    G = np.vstack([C, np.eye(n)[[0]]])
    kkt = np.block([[K, G.T], [G, np.zeros((3, 3))]])
    ref = np.linalg.solve(kkt, np.concatenate([f, np.zeros(3)]))[:n]
    np.testing.assert_allclose(u, ref, atol=1e-12)


def test_everything_fixed_is_an_error() -> None:
    with pytest.raises(ModelError, match="nothing is left"):
        constraint_map(3, [0, 1, 2])
    with pytest.raises(ModelError, match=r"must lie in \[0, 3\)"):
        constraint_map(3, [5])


def test_axial_springs_resist_only_stretching() -> None:
    from flexdyn.fem import frame2d, frame3d

    rng = np.random.default_rng(7)
    for dim, module in ((2, frame2d), (3, frame3d)):
        p1 = rng.normal(size=(10, dim))
        p2 = p1 + rng.normal(size=(10, dim))
        k = rng.uniform(1e6, 1e8, 10)
        Ks = module.spring_stiffness(p1, p2, k)
        e = (p2 - p1) / np.linalg.norm(p2 - p1, axis=1)[:, None]
        # stretching by delta along the axis stores k delta^2 / 2
        u = np.concatenate([np.zeros_like(e), 1e-3 * e], axis=1)
        np.testing.assert_allclose(np.einsum("ei,eij,ej->e", u, Ks, u), k * 1e-6, rtol=1e-12)
        # rigid translation and (to first order) a perpendicular end motion store nothing
        t = rng.normal(size=dim)
        u = np.concatenate([np.broadcast_to(t, e.shape), np.broadcast_to(t, e.shape)], axis=1)
        assert np.abs(np.einsum("ei,eij,ej->e", u, Ks, u)).max() < 1e-6 * k.max() * t @ t
        perp = rng.normal(size=e.shape)
        perp -= np.sum(perp * e, axis=1)[:, None] * e
        u = np.concatenate([np.zeros_like(e), perp], axis=1)
        assert np.abs(np.einsum("ei,eij,ej->e", u, Ks, u)).max() < 1e-6 * k.max()

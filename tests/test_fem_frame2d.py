"""Planar frame element: matrix identities, rigid-body motion, closed forms, convergence."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from flexdyn.fem import frame2d
from flexdyn.fem.assembly import assemble, constraint_map

E, RHO = 210e9, 7850.0
R = 0.02
A, I = np.pi * R**2, np.pi * R**4 / 4
BETA_L = np.array([1.87510407, 4.69409113, 7.85475744, 10.99554073])


def _random_elements(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    xy1 = rng.uniform(-2, 2, (n, 2))
    angle = rng.uniform(0, 2 * np.pi, n)
    length = rng.uniform(0.05, 3.0, n)
    xy2 = xy1 + length[:, None] * np.c_[np.cos(angle), np.sin(angle)]
    return xy1, xy2


def _cantilever_frequencies(n_el: int, *, length: float = 1.0, lumped: bool = False, angle: float = 0.0) -> np.ndarray:
    s = np.linspace(0.0, length, n_el + 1)
    xy = np.c_[s * np.cos(angle), s * np.sin(angle)]
    K, M = frame2d.element_matrices(xy[:-1], xy[1:], E, A, I, RHO, lumped=lumped)
    dofs = 3 * np.arange(n_el)[:, None] + np.arange(6)[None, :]
    n_dof = 3 * (n_el + 1)
    cmap = constraint_map(n_dof, [0, 1, 2])
    Kr = cmap.reduce_matrix(assemble(n_dof, dofs, K)).toarray()
    Mr = cmap.reduce_matrix(assemble(n_dof, dofs, M)).toarray()
    w2 = scipy.linalg.eigh(Kr, Mr, eigvals_only=True)
    return np.sqrt(np.abs(w2))


def test_local_matrices_symmetric_and_semidefinite() -> None:
    k = frame2d.local_stiffness(E, A, [I, 2 * I], [0.3, 1.7])
    m = frame2d.local_mass(RHO, A, [0.3, 1.7])
    ml = frame2d.local_mass(RHO, A, [0.3, 1.7], lumped=True)
    for mat in (k, m, ml):
        np.testing.assert_allclose(mat, np.transpose(mat, (0, 2, 1)), rtol=0, atol=1e-12 * np.abs(mat).max())
    for ke in k:
        ev = np.linalg.eigvalsh(ke)
        # exactly three rigid-body modes (two translations, one rotation); the rest positive
        assert np.sum(np.abs(ev) < 1e-9 * ev.max()) == 3
        assert ev.min() > -1e-9 * ev.max()
    for me in (*m, *ml):
        assert np.linalg.eigvalsh(me).min() > 0


def test_mass_matrix_reproduces_total_mass() -> None:
    # A rigid translation u = 1 (x) or v = 1 (y): kinetic energy 2T = u^T M u = rho A L.
    for lumped in (False, True):
        m = frame2d.local_mass(RHO, A, 0.8, lumped=lumped)[0]
        for ux, uy in ((1, 0), (0, 1)):
            u = np.array([ux, uy, 0, ux, uy, 0], float)
            assert u @ m @ u == pytest.approx(RHO * A * 0.8, rel=1e-13)


def test_rigid_body_motion_has_zero_strain_energy() -> None:
    xy1, xy2 = _random_elements(50)
    K, _ = frame2d.element_matrices(xy1, xy2, E, A, I, RHO)
    rng = np.random.default_rng(1)
    for _ in range(5):
        tx, ty, rot = rng.normal(size=3)
        # small rigid motion: u = t + rot * (-y, x), theta = rot
        u = np.concatenate(
            [np.c_[tx - rot * xy1[:, 1], ty + rot * xy1[:, 0], np.full(50, rot)],
             np.c_[tx - rot * xy2[:, 1], ty + rot * xy2[:, 0], np.full(50, rot)]], axis=1)
        energy = np.einsum("ei,eij,ej->e", u, K, u)
        scale = np.einsum("eii->e", K) * np.sum(u * u, axis=1)
        assert np.all(np.abs(energy) < 1e-12 * scale)
        forces = frame2d.end_forces(xy1, xy2, E, A, I, u)
        assert np.abs(forces).max() < 1e-12 * np.abs(K).max() * np.abs(u).max()


def test_transformation_is_orthogonal() -> None:
    phi = np.linspace(0, 2 * np.pi, 7)
    T = frame2d.transformation(np.cos(phi), np.sin(phi))
    np.testing.assert_allclose(T @ np.transpose(T, (0, 2, 1)), np.broadcast_to(np.eye(6), T.shape), atol=1e-15)


def test_zero_length_element_is_refused() -> None:
    with pytest.raises(ValueError, match=r"element 1: length 0\.0 m must be positive"):
        frame2d.element_matrices([[0, 0], [1, 1]], [[1, 0], [1, 1]], E, A, I, RHO)


def test_cantilever_frequencies_closed_form() -> None:
    w = _cantilever_frequencies(40)
    # bending modes of the cantilever; the first axial mode lies far above the 4th bending one
    ref = BETA_L**2 * np.sqrt(E * I / (RHO * A))
    bending = w[:4]
    # Hermite error at h = L/40 for mode 4: C (beta_4 h)^4 with C ~ 1/2880 -> < 1e-5
    np.testing.assert_allclose(bending, ref, rtol=2e-5)


@pytest.mark.parametrize("lumped, order", [(False, 4.0), (True, 2.0)])
def test_frequency_convergence_rate(lumped: bool, order: float) -> None:
    """Consistent mass with Hermite cubics converges as h^4, the lumped mass as h^2."""
    ref = BETA_L[2] ** 2 * np.sqrt(E * I / (RHO * A))
    meshes = np.array([8, 12, 16, 24, 32])
    errors = np.array([abs(_cantilever_frequencies(n, lumped=lumped)[2] - ref) / ref for n in meshes])
    slope = -np.polyfit(np.log(meshes), np.log(errors), 1)[0]
    assert abs(slope - order) < 0.3, (slope, errors)


def test_frequencies_invariant_under_rotation() -> None:
    w0 = _cantilever_frequencies(12)
    for angle in (0.3, 1.2, np.pi / 2, 2.9):
        np.testing.assert_allclose(_cantilever_frequencies(12, angle=angle), w0, rtol=1e-10)


def test_end_forces_of_a_tip_loaded_cantilever_single_element() -> None:
    # One element is exact for a tip load: v = P L^3 / (3EI), theta = P L^2 / (2EI).
    P, Lc = 1000.0, 2.0
    v, th = P * Lc**3 / (3 * E * I), P * Lc**2 / (2 * E * I)
    f = frame2d.end_forces([[0, 0]], [[Lc, 0]], E, A, I, [[0, 0, 0, 0, v, th]])[0]
    # Equilibrium of the part beyond a cut at x: V(x) = P, M(x) = P (L - x) on the +x face.
    np.testing.assert_allclose(f, [0, P, P * Lc, 0, P, 0], atol=1e-9 * P * Lc)


def test_geometric_stiffness_gives_euler_buckling_load() -> None:
    # Pinned-pinned column: P_cr = pi^2 EI / L^2; with 16 Hermite elements the error is ~1e-7.
    n_el, Lc = 16, 3.0
    x = np.linspace(0, Lc, n_el + 1)
    xy = np.c_[x, 0 * x]
    K, _ = frame2d.element_matrices(xy[:-1], xy[1:], E, A, I, RHO)
    G = frame2d.geometric_stiffness(-1.0, np.diff(x))  # unit compression; axis along global x
    dofs = 3 * np.arange(n_el)[:, None] + np.arange(6)[None, :]
    n_dof = 3 * (n_el + 1)
    cmap = constraint_map(n_dof, [0, 1, n_dof - 2])
    Kr = cmap.reduce_matrix(assemble(n_dof, dofs, K)).toarray()
    Gr = cmap.reduce_matrix(assemble(n_dof, dofs, G)).toarray()
    # (K + lambda G) phi = 0 -> K phi = lambda (-G) phi; -G is positive semidefinite
    lam = scipy.linalg.eigvals(Kr, -Gr)
    lam = np.sort(lam[np.isfinite(lam) & (lam.real > 0)].real)
    p_cr = np.pi**2 * E * I / Lc**2
    assert lam[0] == pytest.approx(p_cr, rel=1e-4)


def test_timoshenko_element_gives_the_exact_cantilever_tip_deflection() -> None:
    # one element, clamped at node 1, tip load P: v = P L^3/(3EI) + P L/(G As) exactly, and
    # phi = 0 is the Euler-Bernoulli element
    from flexdyn.fem.frame2d import local_stiffness, shear_parameter

    E, G, A, As, I, L, P = 206e9, 79e9, 0.36, 0.2, 0.065, 0.8, 1e6
    phi = shear_parameter(E, I, G, As, L)
    k = local_stiffness(E, A, I, L, phi=phi)[0]
    free = [3, 4, 5]
    u = np.linalg.solve(k[np.ix_(free, free)], np.array([0.0, P, 0.0]))
    assert u[1] == pytest.approx(P * L**3 / (3 * E * I) + P * L / (G * As), rel=1e-12)
    np.testing.assert_allclose(local_stiffness(E, A, I, L, phi=0.0), local_stiffness(E, A, I, L), rtol=0, atol=0)
    k_t = local_stiffness(E, A, I, L, phi=phi)[0]
    assert np.allclose(k_t, k_t.T)
    assert np.linalg.eigvalsh(k_t)[3:].min() > 0  # three rigid-body modes, the rest positive

"""Spatial frame element: identities, rigid-body motion, closed forms, shear deformation."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import quad

from flexdyn.fem import frame2d, frame3d
from flexdyn.fem.assembly import assemble, constraint_map

E, G, RHO = 200e9, 200e9 / 2.6, 7850.0
A, IY, IZ, J = 4e-4, 2e-8, 5e-8, 3e-8


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _random_elements(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p1 = rng.uniform(-1, 1, (n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return p1, p1 + rng.uniform(0.1, 2.0, n)[:, None] * d


def test_element_matrices_symmetric_semidefinite_with_six_rigid_modes() -> None:
    p1, p2 = _random_elements(20)
    for shear in (None, 0.5 * A):
        K, M = frame3d.element_matrices(p1, p2, E, G, A, IY, IZ, J, RHO, Asy=shear, Asz=shear, rotary_inertia=shear is not None)
        np.testing.assert_allclose(K, np.transpose(K, (0, 2, 1)), atol=1e-12 * np.abs(K).max())
        for ke, me in zip(K, M):
            ev = np.linalg.eigvalsh(ke)
            assert np.sum(ev < 1e-9 * ev.max()) == 6 and ev.min() > -1e-9 * ev.max()
            assert np.linalg.eigvalsh(me).min() > 0


def test_rigid_body_motion_has_zero_strain_energy() -> None:
    p1, p2 = _random_elements(40, seed=2)
    K, _ = frame3d.element_matrices(p1, p2, E, G, A, IY, IZ, J, RHO, Asy=0.8 * A, Asz=0.7 * A)
    rng = np.random.default_rng(3)
    for _ in range(4):
        t, w = rng.normal(size=3), rng.normal(size=3)
        u = np.concatenate([t + np.cross(w, p1), np.broadcast_to(w, p1.shape), t + np.cross(w, p2),
                            np.broadcast_to(w, p2.shape)], axis=1)
        energy = np.einsum("ei,eij,ej->e", u, K, u)
        assert np.all(np.abs(energy) < 1e-11 * np.einsum("eii->e", K) * np.sum(u * u, axis=1))


def test_mass_reproduces_translational_and_rotational_rigid_inertia() -> None:
    L = 1.3
    m = frame3d.local_mass(RHO, A, IY, IZ, L)[0]
    u = np.zeros(12)
    u[[1, 7]] = 1.0  # translation along y
    assert u @ m @ u == pytest.approx(RHO * A * L, rel=1e-13)
    u = np.zeros(12)
    u[[3, 9]] = 1.0  # spin about the axis: polar inertia
    assert u @ m @ u == pytest.approx(RHO * (IY + IZ) * L, rel=1e-13)


def test_reduces_to_the_planar_element_in_the_xy_plane() -> None:
    # Element in the global x-y plane with ref = global z: local y in-plane, bending uses Iz.
    xy1, xy2 = np.array([[0.2, -0.1]]), np.array([[1.0, 0.5]])
    K2, M2 = frame2d.element_matrices(xy1, xy2, E, A, IZ, RHO)
    p1, p2 = np.c_[xy1, [0.0]], np.c_[xy2, [0.0]]
    L, R = frame3d.local_axes(p1, p2, ref=[0, 0, 1])
    # ref = z lies in local x-y -> local y = global z; use a ref in the plane instead
    K3, M3 = frame3d.element_matrices(p1, p2, E, G, A, IY, IZ, J, RHO, ref=[-0.6, 0.8, 0.0])
    idx = [0, 1, 5, 6, 7, 11]
    np.testing.assert_allclose(K3[0][np.ix_(idx, idx)], K2[0], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(M3[0][np.ix_(idx, idx)], M2[0], rtol=1e-12, atol=1e-12)
    assert np.allclose(R[0, 1], [0, 0, 1])


def test_timoshenko_stiffness_is_the_energy_of_its_shape_functions() -> None:
    L, As = 0.4, 1e-4
    phi = 12 * E * IZ / (G * As * L**2)
    k = frame3d.local_stiffness(E, G, A, IY, IZ, J, L, Asy=As)[0][np.ix_([1, 5, 7, 11], [1, 5, 7, 11])]
    h = 1e-6

    def integrand(x: float, i: int, j: int) -> float:
        Nv, Nt = frame3d.bending_shape_functions([x / L], [L], [phi])
        Nv2, Nt2 = frame3d.bending_shape_functions([x / L + h], [L], [phi])
        Nv1, Nt1 = frame3d.bending_shape_functions([x / L - h], [L], [phi])
        dv = (Nv2 - Nv1)[0, 0] / (2 * h * L)
        dt = (Nt2 - Nt1)[0, 0] / (2 * h * L)
        gamma = dv - Nt[0, 0]
        return float(E * IZ * dt[i] * dt[j] + G * As * gamma[i] * gamma[j])

    ref = np.array([[quad(integrand, 0, L, args=(i, j))[0] for j in range(4)] for i in range(4)])
    np.testing.assert_allclose(k, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def test_tip_deflection_with_shear_deformation_closed_form() -> None:
    # One Timoshenko element is exact for a tip load: P L^3/(3 E I) + P L/(G As).
    L, P, As = 0.3, 1000.0, 2e-4
    k = frame3d.local_stiffness(E, G, A, IY, IZ, J, L, Asy=As, Asz=As)[0]
    free = list(range(6, 12))
    f = np.zeros(6)
    f[1] = P  # uy at node 2
    f[2] = P  # uz at node 2
    u = np.linalg.solve(k[np.ix_(free, free)], f)
    assert u[1] == pytest.approx(P * L**3 / (3 * E * IZ) + P * L / (G * As), rel=1e-12)
    assert u[2] == pytest.approx(P * L**3 / (3 * E * IY) + P * L / (G * As), rel=1e-12)
    assert u[4] == pytest.approx(-P * L**2 / (2 * E * IY), rel=1e-12)  # ry = -dw/dx
    assert u[5] == pytest.approx(P * L**2 / (2 * E * IZ), rel=1e-12)


def _cantilever_3d(n_el: int, rotation: np.ndarray) -> np.ndarray:
    s = np.linspace(0, 1.0, n_el + 1)
    xyz = (rotation @ np.c_[s, 0 * s, 0 * s].T).T
    ref = rotation @ np.array([0.3, 1.0, 0.2])
    K, M = frame3d.element_matrices(xyz[:-1], xyz[1:], E, G, A, IY, IZ, J, RHO, ref=ref)
    dofs = 6 * np.arange(n_el)[:, None] + np.arange(12)[None, :]
    n_dof = 6 * (n_el + 1)
    cmap = constraint_map(n_dof, range(6))
    Kr = cmap.reduce_matrix(assemble(n_dof, dofs, K)).toarray()
    Mr = cmap.reduce_matrix(assemble(n_dof, dofs, M)).toarray()
    return np.sqrt(scipy.linalg.eigh(Kr, Mr, eigvals_only=True, subset_by_index=[0, 9]))


def test_frequencies_invariant_under_rotation_and_match_closed_forms() -> None:
    w0 = _cantilever_3d(10, np.eye(3))
    for axis, angle in (([1, 2, 3], 0.7), ([0, 0, 1], np.pi / 2), ([1, 0, 0], 2.0)):
        np.testing.assert_allclose(_cantilever_3d(10, _rotation(np.array(axis, float), angle)), w0, rtol=1e-9)
    beta1 = 1.87510407
    bending = [beta1**2 * np.sqrt(E * IY / (RHO * A)), beta1**2 * np.sqrt(E * IZ / (RHO * A))]
    torsion = np.pi / 2 * np.sqrt(G * J / (RHO * (IY + IZ)))
    # Hermite bending at h = L/10: error ~ (beta1 h)^4 / 2880 < 1e-6, allow 1e-5.
    for ref in bending:
        assert np.min(np.abs(w0 - ref)) / ref < 1e-5
    # Linear torsion elements with consistent mass: error (k h)^2 / 24 with k h = pi/20 -> 1.03e-3.
    err = np.min(np.abs(w0 - torsion)) / torsion
    assert err == pytest.approx((np.pi / 20) ** 2 / 24, rel=0.05)


def test_bad_reference_vector_is_refused() -> None:
    with pytest.raises(ValueError, match=r"element 0: reference vector .* is parallel to the element axis"):
        frame3d.local_axes([[0, 0, 0]], [[1, 0, 0]], ref=[2, 0, 0])


def test_end_forces_tip_loaded_cantilever() -> None:
    L, P, Tq = 0.8, 100.0, 7.0
    # tip load along z and torque: w = P L^3/(3EIy), ry = -P L^2/(2EIy), rx = T L/(GJ)
    u = np.zeros(12)
    u[8] = P * L**3 / (3 * E * IY)
    u[10] = -P * L**2 / (2 * E * IY)
    u[9] = Tq * L / (G * J)
    f = frame3d.end_forces([[0, 0, 0]], [[L, 0, 0]], E, G, A, IY, IZ, J, u, ref=[0, 1, 0])[0]
    # part beyond the cut: Vz = P, T = Tq, My(x) = -P (L - x)  (dMy/dx = Vz)
    np.testing.assert_allclose(f, [0, 0, P, Tq, -P * L, 0, 0, 0, P, Tq, 0, 0], atol=1e-9 * P * L)


def test_geometric_stiffness_gives_euler_buckling_in_both_planes() -> None:
    # Cantilever column along x: P_cr = pi^2 E I / (4 L^2) about each principal axis.
    n_el, L = 12, 2.0
    s = np.linspace(0, L, n_el + 1)
    xyz = np.c_[s, 0 * s, 0 * s]
    K, _ = frame3d.element_matrices(xyz[:-1], xyz[1:], E, G, A, IY, IZ, J, RHO, ref=[0, 1, 0])
    Gl = frame3d.geometric_stiffness(-1.0, np.diff(s), A, IY, IZ)  # unit compression, local = global here
    dofs = 6 * np.arange(n_el)[:, None] + np.arange(12)[None, :]
    n = 6 * (n_el + 1)
    cmap = constraint_map(n, range(6))
    Kr = cmap.reduce_matrix(assemble(n, dofs, K)).toarray()
    Gr = cmap.reduce_matrix(assemble(n, dofs, Gl)).toarray()
    lam = scipy.linalg.eigvals(Kr, -Gr)
    lam = np.sort(lam[np.isfinite(lam) & (lam.real > 0)].real)
    for I_ in (IY, IZ):
        p_cr = np.pi**2 * E * I_ / (4 * L**2)
        assert np.min(np.abs(lam - p_cr)) / p_cr < 1e-5


def test_global_element_matrices_have_the_local_spectrum_for_any_orientation() -> None:
    # T is orthogonal, so K_global = T^T k T has the eigenvalues of k for every geometry and roll
    from hypothesis import given, settings
    from hypothesis import strategies as st

    unit = st.floats(-1.0, 1.0, allow_nan=False)

    @settings(max_examples=25, deadline=None)
    @given(st.tuples(unit, unit, unit), st.tuples(unit, unit, unit), st.floats(0.05, 3.0))
    def check(direction: tuple[float, float, float], ref: tuple[float, float, float], length: float) -> None:
        d = np.asarray(direction)
        r = np.asarray(ref)
        if np.linalg.norm(d) < 1e-3 or np.linalg.norm(np.cross(d, r)) < 1e-3 * np.linalg.norm(d) * max(np.linalg.norm(r), 1e-3):
            return
        p2 = length * d / np.linalg.norm(d)
        K, M = frame3d.element_matrices([[0, 0, 0]], [p2], E, G, A, IY, IZ, J, RHO, ref=r, Asy=0.6 * A, Asz=0.5 * A)
        phi_y, phi_z = frame3d.shear_parameters(E, G, IY, IZ, length, 0.6 * A, 0.5 * A)
        k = frame3d.local_stiffness(E, G, A, IY, IZ, J, length, Asy=0.6 * A, Asz=0.5 * A)
        m = frame3d.local_mass(RHO, A, IY, IZ, length, phi_y=phi_y, phi_z=phi_z)
        for glob, loc in ((K, k), (M, m)):
            np.testing.assert_allclose(np.linalg.eigvalsh(glob[0]), np.linalg.eigvalsh(loc[0]),
                                       atol=1e-10 * np.abs(loc).max())

    check()

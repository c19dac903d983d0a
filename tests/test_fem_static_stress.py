"""Static solve and stress recovery against closed forms and hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.errors import ModelError, SolverError
from flexdyn.fem import frame2d, frame3d
from flexdyn.fem.assembly import assemble, constraint_map
from flexdyn.fem.static import solve_static
from flexdyn.fem.stress import section_stresses
from flexdyn.model.material import Material
from flexdyn.model.sections import CircleSection, GenericSection, HollowRectangleSection, RectangleSection

STEEL = Material(name="steel", E=200e9, nu=0.3, rho=7850.0)
TUBE = CircleSection(name="tube", outer_radius=0.05, inner_radius=0.04)


def _cantilever3d(n_el: int, L: float, section: CircleSection) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = np.linspace(0, L, n_el + 1)
    xyz = np.c_[s, 0 * s, 0 * s]
    K, _ = frame3d.element_matrices(xyz[:-1], xyz[1:], STEEL.E, STEEL.G, section.A, section.Iy, section.Iz,
                                    section.J, STEEL.rho, ref=[0, 1, 0])
    dofs = 6 * np.arange(n_el)[:, None] + np.arange(12)[None, :]
    return assemble(6 * (n_el + 1), dofs, K), xyz, dofs


def test_cantilever_tip_deflection_torsion_and_reactions() -> None:
    L, P, T = 2.0, 1500.0, 900.0
    K, xyz, dofs = _cantilever3d(8, L, TUBE)
    n = K.shape[0]
    f = np.zeros(n)
    f[n - 6 + 1] = P   # tip load along y
    f[n - 6 + 3] = T   # torque about x
    res = solve_static(K, f, constraint_map(n, range(6)))
    assert res.u[n - 5] == pytest.approx(P * L**3 / (3 * STEEL.E * TUBE.Iz), rel=1e-10)
    assert res.u[n - 3] == pytest.approx(T * L / (STEEL.G * TUBE.J), rel=1e-10)
    # reactions balance the loads: force -P along y, moment -P L about z, torque -T
    np.testing.assert_allclose(res.reactions[[1, 3, 5]], [-P, -T, -P * L], rtol=1e-10)
    assert np.abs(res.reactions[6:]).max() < 1e-8 * P
    assert res.residual < 1e-12


def test_tube_under_combined_bending_and_torsion_matches_hand_calculation() -> None:
    M, T = 1000.0, 800.0
    st = section_stresses(TUBE, np.array([0.0, 0.0, 0.0, T, 0.0, M]))
    I = math.pi * (0.05**4 - 0.04**4) / 4
    sigma = M * 0.05 / I
    tau = T * 0.05 / (2 * I)
    assert st.max_von_mises == pytest.approx(math.sqrt(sigma**2 + 3 * tau**2), rel=1e-12)
    top = st.labels.index("0deg")  # y = +r: compression under positive Mz
    assert st.sigma[top] == pytest.approx(-sigma)
    assert st.tau[top] == pytest.approx(tau)


def test_stress_from_a_solved_cantilever_root_section() -> None:
    L, P, T = 1.2, 2000.0, 500.0
    K, xyz, dofs = _cantilever3d(4, L, TUBE)
    n = K.shape[0]
    f = np.zeros(n)
    f[n - 4] = P  # tip load along z
    f[n - 3] = T
    u = solve_static(K, f, constraint_map(n, range(6))).u
    forces = frame3d.end_forces(xyz[:-1], xyz[1:], STEEL.E, STEEL.G, TUBE.A, TUBE.Iy, TUBE.Iz, TUBE.J, u[dofs],
                                ref=[0, 1, 0])
    root = forces[0, :6]
    np.testing.assert_allclose(root, [0, 0, P, T, -P * L, 0], atol=1e-6 * P * L)
    st = section_stresses(TUBE, root)
    sigma = P * L * 0.05 / TUBE.Iy
    # shear: torsion T r / J plus transverse shear at the neutral axis; where they add
    tau_v = P * (2 / 3) * (0.05**3 - 0.04**3) / (TUBE.Iy * 2 * 0.01)
    tau = T * 0.05 / TUBE.J
    assert st.max_von_mises == pytest.approx(math.sqrt(sigma**2 + 3 * tau**2), rel=1e-9)
    assert np.max(np.abs(st.tau)) == pytest.approx(tau + tau_v, rel=1e-12)


def test_planar_forces_map_to_Vy_and_Mz() -> None:
    bar = RectangleSection(name="bar", height=0.1, width=0.05)
    st = section_stresses(bar, np.array([[1e4, 0.0, 500.0], [0.0, 300.0, 0.0]]))
    # sigma = N/A + M (h/2) / I at the bottom fibre
    expected = 1e4 / bar.A + 500.0 * 0.05 / bar.Iz
    assert st.max_von_mises[0] == pytest.approx(expected)
    # pure shear at the neutral axis: tau = 1.5 V / A -> von Mises sqrt(3) tau
    assert st.max_von_mises[1] == pytest.approx(math.sqrt(3) * 1.5 * 300.0 / bar.A)


def test_torsion_and_shear_add_on_the_same_side_for_every_closed_section() -> None:
    # +T and +Vz both give shear along +z at the top fibre (y = +h/2) of a doubly symmetric section
    for section in (TUBE, HollowRectangleSection(name="box", height=0.1, width=0.06, web_thickness=0.004,
                                                 flange_thickness=0.005),
                    RectangleSection(name="bar", height=0.1, width=0.05)):
        st = section_stresses(section, np.array([0, 0, 100.0, 10.0, 0, 0]))
        tops = [i for i, p in enumerate(section.points) if p.y > 0 and abs(p.z) < 1e-12]
        bottoms = [i for i, p in enumerate(section.points) if p.y < 0 and abs(p.z) < 1e-12]
        assert st.tau[tops[0]] > abs(st.tau[bottoms[0]]), section.name


def test_generic_section_without_fibres_cannot_give_stress() -> None:
    gen = GenericSection(name="g", A=1e-3, Iy=1e-6, Iz=1e-6, J=1e-6)
    with pytest.raises(ModelError, match="section 'g': no stress-recovery points; a generic section needs c_y and c_z"):
        section_stresses(gen, np.zeros(6))


def test_mechanism_is_reported() -> None:
    x = np.linspace(0, 1, 3)
    xy = np.c_[x, 0 * x]
    K, _ = frame2d.element_matrices(xy[:-1], xy[1:], STEEL.E, 1e-3, 1e-7, STEEL.rho)
    dofs = 3 * np.arange(2)[:, None] + np.arange(6)[None, :]
    Kg = assemble(9, dofs, K)
    with pytest.raises(SolverError, match="the structure can move as a mechanism"):
        solve_static(Kg, np.ones(9), constraint_map(9, [0, 1]))  # pinned only: free rotation


def test_box_corner_carries_bredt_torsion_and_biaxial_bending() -> None:
    h, b, tw, tf = 0.12, 0.08, 0.004, 0.006
    box = HollowRectangleSection(name="box", height=h, width=b, web_thickness=tw, flange_thickness=tf)
    My, Mz, T = 300.0, 500.0, 400.0
    st = section_stresses(box, np.array([0.0, 0.0, 0.0, T, My, Mz]))
    Am = (h - tf) * (b - tw)
    sigma = My * (b / 2) / box.Iy + Mz * (h / 2) / box.Iz  # corner (-h/2, +b/2): both tensile
    tau = T / (2 * Am * min(tw, tf))
    assert st.max_von_mises == pytest.approx(math.sqrt(sigma**2 + 3 * tau**2), rel=1e-12)
    # the tensile (-h/2, +b/2) and the compressed (+h/2, -b/2) corners tie
    assert st.labels[int(st.critical_point)] in ("corner-+", "corner+-")
    assert st.sigma[st.labels.index("corner-+")] == pytest.approx(sigma)

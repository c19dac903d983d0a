"""KED's per-instant derived values (static responses, mass factors, natural modes) against a
dense scipy reference and against the formulas they replaced (general inverse and solves).

The rewrites change the round-off only (triangular LAPACK routines, the reduction by
``T L^-T``), so the comparisons are to tolerances derived from backward-stability bounds:
for a backward-stable step on a matrix ``A`` of size ``n`` the computed result is exact for a
perturbation ``|dA| <~ n eps |A|``; each tolerance below takes that bound with a safety factor
of 10 and states which norm it is in.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from flexdyn.errors import SolverError
from flexdyn.ked.linalg import cholesky_inverses, cholesky_solves, stacked
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import (
    mass_factor_inverses,
    natural_modes,
    prepared_states,
    reduced_stiffness,
    run_ked,
    static_responses,
)
from flexdyn.ked.structure import StructureState, build_structure
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.validation.cases_ked_mechanisms import load_example

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EPS = float(np.finfo(float).eps)
SAFETY = 10.0


@pytest.fixture(scope="module")
def slider_crank():  # type: ignore[no-untyped-def]
    mech, case = load_example("simeon_slider_crank", t_end=0.1)
    rigid = solve_rigid_motion(mech, case.name)
    s = build_structure(mech, case)
    rows = np.arange(0, len(rigid.time), max(1, len(rigid.time) // 12))
    return mech, case, rigid, prepared_states(s, rigid, rows)


def _reduced(st: StructureState) -> tuple[np.ndarray, np.ndarray]:
    Kr, Mr = st.T.T @ st.K @ st.T, st.T.T @ st.M @ st.T
    return 0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T)


def test_stacked_is_a_view_of_equally_spaced_views_and_a_copy_otherwise() -> None:
    base = np.arange(5 * 32 * 40, dtype=float).reshape(5, 32, 40)  # each view over VIEW_BYTES
    for views in (list(base), list(base)[::2], [base[i] for i in (1, 2, 3)], [base[2], base[1]]):
        s = stacked(views)
        np.testing.assert_array_equal(s, np.stack(views))
        assert np.shares_memory(s, base) and not s.flags.writeable
    for views in ([base[i] for i in (0, 1, 3)], [base[0], base[1][:, ::-1]], [base[0], base[0] + 1.0], [base[0], base[0]]):
        s = stacked(views)
        np.testing.assert_array_equal(s, np.stack(views))
        assert not np.shares_memory(s, base)
    assert not np.shares_memory(stacked([base[1]]), base)  # one array: a plain stack
    small = np.zeros((4, 3, 3))  # small arrays are copied (cheaper than reading their addresses)
    assert not np.shares_memory(stacked(list(small)), small)


def test_prepared_states_stack_without_copies() -> None:
    """The forging study's instants (57 DOF): one batch's states stack as views, every other
    of them too (the segment boundaries or middles of a level); co-rotated, every state holds
    the one mass matrix (`InstantaneousStructure.body_mass`)."""
    mech = load_mechanism(EXAMPLES / "forging_dds.toml")
    rigid = solve_rigid_motion(mech, "lifting")
    states = prepared_states(build_structure(mech, mech.case("lifting"), "all"), rigid, np.arange(0, len(rigid.time), 40))
    assert all(st.M is states[0].M for st in states)
    for field in ("K", "T"):
        for part in (states, states[1::2]):
            s = stacked([getattr(st, field) for st in part])
            assert np.shares_memory(s, getattr(states[0], field).base), field
            np.testing.assert_array_equal(s, np.stack([getattr(st, field) for st in part]))


def test_cholesky_helpers_against_scipy(slider_crank) -> None:  # type: ignore[no-untyped-def]
    *_, states = slider_crank
    Mr = np.stack([_reduced(st)[1] for st in states])
    Li, bad = cholesky_inverses(Mr)
    B = np.stack([st.T.T @ np.stack([st.P, st.P_gravity], axis=1) for st in states])
    X, bad_x = cholesky_solves(Mr, B)
    assert bad is None and bad_x is None
    n = Mr.shape[1]
    for li, a, b, x in zip(Li, Mr, B, X):
        assert np.all(np.triu(li, 1) == 0.0)  # lower triangular exactly
        l = sla.cholesky(a, lower=True)
        # the factor and its triangular inverse are backward stable: |L^-1 L - I| <~ n eps cond(L)
        cond_l = np.linalg.cond(l)
        np.testing.assert_allclose(li @ l, np.eye(n), rtol=0, atol=SAFETY * n * EPS * cond_l)
        # Cholesky solve: relative error <~ n eps cond(A) (cond(A) = cond(L)^2)
        ref = sla.solve(a, b, assume_a="pos")
        assert np.max(np.abs(x - ref)) <= SAFETY * n * EPS * cond_l**2 * np.max(np.abs(ref))
    # the first matrix that is not positive definite is the one named
    bent = Mr.copy()
    bent[2, 0, 0] = -1.0
    assert cholesky_inverses(bent)[1] == 2 and cholesky_solves(bent, B)[1] == 2


def test_static_responses_are_the_dense_constrained_solve(slider_crank) -> None:  # type: ignore[no-untyped-def]
    *_, states = slider_crank
    z, zg, ze = static_responses(states)
    for i, st in enumerate(states):
        Kr, _ = _reduced(st)
        ref = st.T @ sla.solve(Kr, st.T.T @ np.stack([st.P, st.P_gravity, st.P_gravity + st.P_external], axis=1), assume_a="pos")
        # both solves are backward stable on Kr: relative error <~ n eps cond(Kr) each
        tol = 2 * SAFETY * Kr.shape[0] * EPS * np.linalg.cond(Kr)
        for j, got in enumerate((z[i], zg[i], ze[i])):
            assert np.max(np.abs(got - ref[:, j])) <= tol * np.max(np.abs(ref[:, j])), (i, j)
    # the old formula: two general (LU) solves with the Cholesky factor give the same to that bound
    T = np.stack([st.T for st in states])
    Kr = reduced_stiffness(states)
    Lk = np.linalg.cholesky(Kr)
    P = np.stack([st.P for st in states])[:, :, None]
    old = (T @ np.linalg.solve(np.transpose(Lk, (0, 2, 1)), np.linalg.solve(Lk, np.transpose(T, (0, 2, 1)) @ P)))[:, :, 0]
    tol = 2 * SAFETY * Kr.shape[1] * EPS * max(np.linalg.cond(k) for k in Kr)
    assert np.max(np.abs(static_responses(states, Kr)[0] - old)) <= tol * np.max(np.abs(old))


def _eigen_tolerance(Kr: np.ndarray, Mr: np.ndarray) -> float:
    """Absolute bound on the omega^2 error of the reduction ``L^-1 Kr L^-T`` and its standard
    eigenproblem: forming it perturbs it by ``<~ n eps ||L^-1||^2 ||Kr||`` (= n eps
    lam_max(Kr) / lam_min(Mr)), the backward-stable eigensolver by ``n eps ||A||`` less than that."""
    n = Kr.shape[0]
    return SAFETY * n * EPS * np.linalg.eigvalsh(Kr)[-1] / np.linalg.eigvalsh(Mr)[0]


@pytest.mark.parametrize("given_Kr", [False, True])
def test_natural_modes_are_the_dense_generalised_eigenproblem(slider_crank, given_Kr) -> None:  # type: ignore[no-untyped-def]
    """Both reductions (by ``T L^-T`` without ``Kr``, by ``L^-1 Kr L^-T`` with it) against
    ``scipy.linalg.eigh(T^T K T, T^T M T)``: the frequencies within the eigenvalue bound, the
    mass-normalised modes (signs aligned) within that bound over the gap to the next
    eigenvalue (Davis-Kahan), mass-orthonormal."""
    *_, states = slider_crank
    modes = natural_modes(states, reduced_stiffness(states) if given_Kr else None)
    for st, (omega, phi) in zip(states, modes):
        Kr, Mr = _reduced(st)
        lam_ref, X = sla.eigh(Kr, Mr)
        delta = _eigen_tolerance(Kr, Mr)
        np.testing.assert_allclose(omega**2, lam_ref, rtol=0, atol=2 * delta)
        phi_ref = st.T @ X
        gaps = np.diff(lam_ref)
        gap = np.minimum(np.concatenate([gaps, [np.inf]]), np.concatenate([[np.inf], gaps]))
        sign = np.sign(np.sum(phi * phi_ref, axis=0))
        scale = np.max(np.abs(phi_ref), axis=0)
        err = np.max(np.abs(phi * sign - phi_ref), axis=0) / scale
        ok = gap > 1e3 * delta  # modes far enough from their neighbours for the bound to be tight
        assert ok.sum() >= len(lam_ref) // 2
        assert np.all(err[ok] <= 2 * delta / gap[ok] * np.sqrt(len(lam_ref)) + SAFETY * len(lam_ref) * EPS), err[ok]
        n = len(lam_ref)
        np.testing.assert_allclose(phi.T @ st.M @ phi, np.eye(n), rtol=0, atol=SAFETY * n * EPS * np.linalg.cond(Mr))


def test_natural_modes_against_the_old_formula(slider_crank) -> None:  # type: ignore[no-untyped-def]
    """The general inverse of the Cholesky factor (the formula replaced) and the triangular one
    give the same spectrum within the eigenvalue bound."""
    *_, states = slider_crank
    T = np.stack([st.T for st in states])
    Kr = reduced_stiffness(states)
    Mr = T.transpose(0, 2, 1) @ np.stack([st.M for st in states]) @ T
    Linv_old = np.linalg.inv(np.linalg.cholesky(0.5 * (Mr + Mr.transpose(0, 2, 1))))
    A = Linv_old @ Kr @ Linv_old.transpose(0, 2, 1)
    lam_old = np.linalg.eigvalsh(0.5 * (A + A.transpose(0, 2, 1)))
    Linv = mass_factor_inverses(states)
    for i, (st, (omega, _)) in enumerate(zip(states, natural_modes(states))):
        Krs, Mrs = _reduced(st)
        np.testing.assert_allclose(omega**2, lam_old[i], rtol=0, atol=2 * _eigen_tolerance(Krs, Mrs))
        n = Mrs.shape[0]
        np.testing.assert_allclose(Linv[i], Linv_old[i], rtol=0,
                                   atol=SAFETY * n * EPS * np.linalg.cond(Mrs) * np.max(np.abs(Linv_old[i])))


def _toy(label: str, K: list[float], M: list[float]) -> StructureState:
    n = len(K)
    return StructureState(M=np.diag(M), K=np.diag(K), T=np.eye(n), P=np.ones(n), P_gravity=np.ones(n), P_external=np.zeros(n),
                          cylinder_stiffness=np.zeros(0), label=label)


def test_a_structure_that_is_not_positive_definite_is_named() -> None:
    good = _toy("t = 0.1 s", [1.0, 2.0, 3.0], [1.0, 1.0, 1.0])
    free = _toy("t = 0.2 s", [0.0, 2.0, 3.0], [1.0, 1.0, 1.0])  # a free (mechanism) mode: omega = 0
    unstable = _toy("t = 0.3 s", [1.0, -2.0, 3.0], [1.0, 1.0, 1.0])
    massless = _toy("t = 0.4 s", [1.0, 2.0, 3.0], [1.0, 0.0, 1.0])
    with pytest.raises(SolverError, match=r"not positive definite at t = 0\.2 s: a free \(mechanism\) mode"):
        natural_modes([good, free])
    with pytest.raises(SolverError, match=r"not positive definite at t = 0\.2 s: a free \(mechanism\) mode"):
        natural_modes([good, free], reduced_stiffness([good, free]))
    with pytest.raises(SolverError, match=r"not positive definite at t = 0\.3 s: a free \(mechanism\) mode or a massless DOF"):
        static_responses([good, unstable])
    with pytest.raises(SolverError, match=r"not positive definite at t = 0\.4 s: a free \(mechanism\) mode or a massless DOF"):
        mass_factor_inverses([good, massless])
    # and the good one alone passes: omega^2 = K / M exactly for the diagonal toy
    omega, phi = natural_modes([good])[0]
    np.testing.assert_allclose(omega**2, [1.0, 2.0, 3.0], rtol=4 * EPS)
    np.testing.assert_allclose(static_responses([good])[0][0], [1.0, 0.5, 1.0 / 3.0], rtol=4 * EPS)


def test_the_cache_keeps_no_mass_factors_and_drops_the_reduced_stiffness_with_the_modes(slider_crank) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid, _ = slider_crank
    shared: dict = {}
    run_ked(mech, case.name, KedOptions(n_segments=6, check="off", reactions=False, fields=False), rigid=rigid, cache=shared)
    entries = [e for known in shared["instants"].values() for e in known.values()]
    assert entries and not any("Linv" in e for e in entries)
    assert all(("Kr" in e) == ("static" in e and "modes" not in e) for e in entries)
    assert any("modes" in e for e in entries)


def test_the_reduction_by_the_free_dofs_is_the_dense_product() -> None:
    """With `StructureState.free_dofs` (T's first columns their unit vectors) ``T^T A T`` gathers
    the free DOFs' entries and multiplies on the held DOFs alone: the dense products' values to
    round-off (each entry a sum of at most n products: n eps of the sum of
    the magnitudes), the forging structure's stiffness and its one shared mass matrix."""
    from flexdyn.ked.simulate import _free_dofs, _reduce

    mech = load_mechanism(EXAMPLES / "forging_dds.toml")
    rigid = solve_rigid_motion(mech, "lifting")
    states = prepared_states(build_structure(mech, mech.case("lifting"), "all"), rigid, np.arange(0, len(rigid.time), 40))
    free = _free_dofs(states)
    assert free is not None and 0 < len(free) < states[0].K.shape[0]
    T = stacked([st.T for st in states])
    n = T.shape[1]
    for field in ("K", "M"):
        A = stacked([getattr(st, field) for st in states])
        dense = _reduce(T, A)
        bound = SAFETY * n * EPS * (np.abs(np.transpose(T, (0, 2, 1))) @ np.abs(A) @ np.abs(T))
        assert np.all(np.abs(_reduce(T, A, free) - dense) <= bound), field
    assert stacked([st.M for st in states]).strides[0] == 0  # the shared mass matrix, not copied


def test_the_shared_mass_factor_by_blocks_is_the_whole_factor() -> None:
    """One shared M and the free DOFs: ``L^-1`` by blocks (the constant free block's factor once,
    the held DOFs' Schur complement per instant) against the whole reduced matrix's
    `cholesky_inverses`, to the triangular inverse's bound ``n eps cond(L) |L^-1|`` (both are
    backward-stable factorisations of the same matrix), and ``L^-1 Mr L^-T = I``."""
    from flexdyn.ked.simulate import _free_dofs, _reduce

    mech = load_mechanism(EXAMPLES / "forging_dds.toml")
    rigid = solve_rigid_motion(mech, "lifting")
    states = prepared_states(build_structure(mech, mech.case("lifting"), "all"), rigid, np.arange(0, len(rigid.time), 40))
    T, M, free = stacked([st.T for st in states]), stacked([st.M for st in states]), _free_dofs(states)
    assert free is not None and M.strides[0] == 0  # the block path is the one taken
    Mr = _reduce(T, M)
    whole, bad = cholesky_inverses(Mr)
    assert bad is None
    blocks = mass_factor_inverses(states)
    r = Mr.shape[1]
    for li, w, a in zip(blocks, whole, Mr):
        assert np.all(np.triu(li, 1) == 0.0)
        cond = np.linalg.cond(a)  # cond(L)^2
        np.testing.assert_allclose(li, w, rtol=0, atol=SAFETY * r * EPS * np.sqrt(cond) * np.max(np.abs(w)))
        np.testing.assert_allclose(li @ a @ li.T, np.eye(r), rtol=0, atol=SAFETY * r * EPS * cond)

"""The planar engine's static pieces as the forging second opinion runs them: the compiled static
linearisation against the numpy assembly it replaced, and the static path against independent
Newton solves."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexdyn.nonlinear import method
from flexdyn.nonlinear.quasi_static import quasi_static_start, static_newton, static_path
from flexdyn.studies import forging

# Both assemblies sum the same element and constraint terms in another order: round-off of
# ~n_terms eps of the largest term. The tangent's entries reach |K| ~ EA/L ~ 1e10 N/m and the
# residual's terms |F| ~ 1e5 N (each element carries the preload); 8 terms a DOF, eps = 2.2e-16:
# ~2e-15 of the largest entry; 1e-13 of it leaves a factor 50 for the sums over the Hessian.
RTOL = 1e-13


def _lift_system() -> tuple[object, object, float]:
    mech = forging.default_model()
    case = forging.lifting_case(mech, 20.0, 50)
    fine = dataclasses.replace(case, dt=1.0)
    mech = dataclasses.replace(mech, cases={**mech.cases, fine.name: fine})
    model, system, _ = method.convert(mech, fine, flexible="all")
    quasi_static_start(system, 0.0)
    return model, system, 20.0


def _numpy_linearisation(system, q, lam, t):  # type: ignore[no-untyped-def]
    """The static residual as assembled before the kernels: numpy beam forces, then every term."""
    F, K, _ = system.internal_force(q, None, tangent=True)
    Fs, Ks, _, _ = system.spring_forces(q, None, t, tangent=True)
    F, K = F + Fs, K + Ks
    r = F - system.external_force(q, t) + system.constraint_jacobian_full(q).T @ lam
    K = K + system._constraint_hessian(q, lam)
    return r[system.free], system.constraint_values(q, t), K, system.constraint_jacobian(q)


def test_static_linearisation_matches_the_numpy_assembly() -> None:
    _, system, t_end = _lift_system()
    q0, _ = system.initial_state()
    rng = np.random.default_rng(3)
    for t in (0.0, 0.37 * t_end, t_end):
        # a deformed state: the start plus 1 mm and 1 mrad of noise, so no term vanishes
        q = q0 + 1e-3 * rng.normal(size=q0.shape)
        lam = system.start_multipliers * (1 + 0.1 * rng.normal(size=system.n_con))
        new = system.static_linearisation(q, lam, t, 1.0)
        old = _numpy_linearisation(system, q, lam, t)
        for a, b in zip(new, old):
            np.testing.assert_allclose(a, b, rtol=0, atol=RTOL * np.max(np.abs(b)))


def test_static_path_solves_each_instant_to_equilibrium() -> None:
    # each point of the path must be what an independent Newton solve from the dynamic guess finds
    # (the same equilibrium: both converge to 1e-10 of the unknowns' scales, quadratically, so
    # they agree far below it); and it must be an equilibrium: residual ~ round-off of the preload
    _, system, _ = _lift_system()
    q0, _ = system.initial_state()
    times = np.linspace(0.0, 1.0, 5)  # the lift's first second: the start is a close guess
    guesses = [q0 + 1e-4 * np.sin(k + np.arange(len(q0))) for k in range(len(times))]
    path = static_path(system, times, guesses)
    scale = system.dof_scale
    for t, g, qs in zip(times, guesses, path):
        ref, _ = static_newton(system, g, system.start_multipliers, float(t))
        assert np.max(np.abs(qs - ref) / scale) < 1e-11
    t = float(times[3])
    _, lam = static_newton(system, path[3], system.start_multipliers, t)
    r, g, _, _ = system.static_linearisation(path[3], lam, t, 1.0)
    assert np.max(np.abs(r)) < 1e-9 * np.max(np.abs(system.external_force(path[3], t)))
    assert np.max(np.abs(g)) < 1e-12
    with pytest.raises(ValueError):
        static_path(system, times, guesses[:-1])


def test_spring_force_history_matches_spring_forces_state_by_state() -> None:
    # with stiffness-proportional damping, so the rate term c (l' - l_p') is exercised too; the
    # two compute the same N from lengths and rates that differ by round-off: ~1e-16 of l times
    # k ~ 1e9 N/m on l ~ 2 m -> ~1e-6 N, against forces ~1e5 N: 1e-13 of the largest holds
    model, system, t_end = _lift_system()
    system.model = dataclasses.replace(model, rayleigh_beta=2e-3)  # read at every evaluation
    q0, _ = system.initial_state()
    rng = np.random.default_rng(5)
    times = np.linspace(0.0, t_end, 9)
    qs = q0 + 1e-3 * rng.normal(size=(len(times), len(q0)))
    vs = 1e-2 * rng.normal(size=(len(times), len(q0)))
    ref = np.array([system.spring_forces(q, v, float(t))[3] for q, v, t in zip(qs, vs, times)])
    new = system.spring_force_history(qs, vs, times)
    np.testing.assert_allclose(new, ref, rtol=0, atol=RTOL * np.max(np.abs(ref)))
    # the damping matters: without the rates the forces differ
    assert np.max(np.abs(system.spring_force_history(qs, 0 * vs, times) - ref)) > 1e3 * RTOL * np.max(np.abs(ref))


def test_remembered_oil_stiffness_takes_arrays_in_one_call() -> None:
    mech = forging.default_model()
    cyl = mech.cylinders[0]
    law = method._remember_last(cyl.stiffness)
    lengths = np.linspace(cyl.hydraulic.min_length, cyl.hydraulic.max_length, 7)
    one_by_one = np.array([law(float(x)) for x in lengths])
    np.testing.assert_array_equal(law(lengths), one_by_one)  # the same elementwise arithmetic
    np.testing.assert_array_equal(one_by_one, [float(cyl.stiffness(x)) for x in lengths])

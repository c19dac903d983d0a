"""The compiled 3D beam kernels: forces equal to the NumPy element's, analytic tangent equal to
the derivative of those forces (central differences converging at O(h^2) onto it)."""

from __future__ import annotations

import numpy as np

from flexdyn.nonlinear.spatial import beam3d, kernels3d
from flexdyn.nonlinear.spatial.rotations import exp_so3, log_so3

RNG = np.random.default_rng(20261216)


def _elements(angles: np.ndarray) -> tuple[np.ndarray, ...]:
    """Random elements whose relative end rotations have the given magnitudes (rad)."""
    n = len(angles)
    x1 = RNG.normal(size=(n, 3))
    x2 = x1 + RNG.normal(size=(n, 3))
    R1 = exp_so3(RNG.normal(size=(n, 3)) * 1.5)
    p = RNG.normal(size=(n, 3))
    R2 = R1 @ exp_so3(p * (angles / np.linalg.norm(p, axis=1))[:, None])
    L0 = RNG.uniform(0.5, 1.5, size=n)
    CG = RNG.uniform(0.5, 2.0, size=(n, 3))
    CK = RNG.uniform(0.5, 2.0, size=(n, 3))
    return x1, x2, R1, R2, L0, CG, CK


def _kernel(x1: np.ndarray, x2: np.ndarray, R1: np.ndarray, R2: np.ndarray, L0: np.ndarray, CG: np.ndarray,
            CK: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Element forces (n, 12) and tangents (n, 12, 12) from the assembled kernel (disjoint nodes)."""
    n = len(L0)
    x = np.empty((2 * n, 3))
    R = np.empty((2 * n, 3, 3))
    x[0::2], x[1::2], R[0::2], R[1::2] = x1, x2, R1, R2
    conn = np.column_stack((np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2))).astype(np.int64)
    F = kernels3d.beam_forces(x, R, conn, L0, CG, CK, 12 * n)
    K = kernels3d.beam_tangent(x, R, conn, L0, CG, CK, 12 * n)
    blocks = np.stack([K[12 * e:12 * e + 12, 12 * e:12 * e + 12] for e in range(n)])
    return F.reshape(n, 12), blocks


ANGLES = np.concatenate((np.logspace(-12, -1, 12), np.linspace(0.15, 2.5, 12)))  # both series branches


def test_kernel_forces_equal_the_numpy_element() -> None:
    el = _elements(ANGLES)
    f, _ = _kernel(*el)
    ref = beam3d.internal_forces(*el)
    # the same formulas in another order: round-off only (|f| ~ 1-10)
    assert np.abs(f - ref).max() < 1e-13 * max(1.0, np.abs(ref).max())


def test_analytic_tangent_is_the_derivative_of_the_forces() -> None:
    el = _elements(ANGLES)
    x1, x2, R1, R2, L0, CG, CK = el
    _, K = _kernel(*el)

    def fd(h: float) -> np.ndarray:
        cols = []
        for k in range(12):
            fp = _kernel(*beam3d.perturb_nodes(x1, x2, R1, R2, k, h), L0, CG, CK)[0]
            fm = _kernel(*beam3d.perturb_nodes(x1, x2, R1, R2, k, -h), L0, CG, CK)[0]
            cols.append((fp - fm) / (2 * h))
        return np.stack(cols, axis=2)

    scale = np.abs(K).max()
    e3, e4 = (float(np.abs(fd(h) - K).max() / scale) for h in (1e-3, 1e-4))
    # central differences: truncation h^2 |f'''| / 6 (~1e-7 at h = 1e-3 for these O(1) elements),
    # round-off eps |f| / h (~1e-12 at h = 1e-4): the difference to the analytic tangent must be
    # the truncation term, falling 100x per 10x smaller step (allow 50-200x), and small
    assert e3 < 1e-5
    assert 50.0 < e3 / e4 < 200.0, (e3, e4)
    # the engine's former tangent (central differences at 1e-6): round-off ~1e-16 / 1e-6 = 1e-10
    old = beam3d.element_tangent(*el, length_scale=1.0)
    assert np.abs(old - K).max() / scale < 1e-8


def test_kernel_log_matches_log_so3_up_to_pi() -> None:
    p = RNG.normal(size=(200, 3))
    angles = np.concatenate((RNG.uniform(0.0, np.pi - 1e-4, 190), np.full(10, np.pi - 1e-3)))
    p *= (angles / np.linalg.norm(p, axis=1))[:, None]
    R = exp_so3(p)
    ours = np.array([kernels3d._log(np.ascontiguousarray(r)) for r in R])
    # both branches (atan2 and, near pi, the quaternion): round-off amplified near pi, as log_so3's
    assert np.abs(ours - log_so3(R)).max() < 1e-10


def test_compose_is_the_lie_group_update() -> None:
    n = 9
    x = RNG.normal(size=(n, 3))
    R = exp_so3(RNG.normal(size=(n, 3)))
    dq = RNG.normal(size=6 * n) * np.repeat(np.logspace(-14, 0.5, n), 6)  # tiny to ~3 rad rotations
    xo, Ro = np.empty_like(x), np.empty_like(R)
    kernels3d.compose(x, R, dq, xo, Ro)
    d = dq.reshape(-1, 6)
    # the same Rodrigues formula as exp_so3: round-off only
    assert np.abs(xo - (x + d[:, :3])).max() < 1e-15 * 10
    assert np.abs(Ro - R @ exp_so3(d[:, 3:])).max() < 1e-14


def test_sparse_tangent_path_gives_the_dense_path_trajectory(monkeypatch) -> None:
    """The three paths of the 3D iteration matrix give one trajectory on a small arm (the same
    matrices, another LU: round-off): dense, CSR (above the dense limit, forced here; the
    cylinders' path) and the fixed band pattern (the default)."""
    from flexdyn.nonlinear.spatial import system3d
    from flexdyn.nonlinear.spatial.simulate3d import simulate
    from flexdyn.studies.percussion import FlexibleSettings, build_flexible_model, load_percussion_model

    arm, _, _ = load_percussion_model()
    model = build_flexible_model(arm, FlexibleSettings(elements_per_link=(2, 1, 2, 1)))
    band = simulate(model, t_end=0.05, dt=1e-3)  # the default: the fixed band pattern (`iteration3d`)
    monkeypatch.setattr(system3d, "BAND_PATTERN", False)  # the dense and CSR paths (cylinders take them)
    dense = simulate(model, t_end=0.05, dt=1e-3)
    monkeypatch.setattr(system3d, "DENSE_LIMIT", 0)
    assert system3d.System3D(model).sparse and system3d.System3D(model).pattern is None
    sparse = simulate(model, t_end=0.05, dt=1e-3)
    # Newton stops at 1e-8 of the 0.42 m scale; the two iterations differ by round-off only
    assert np.abs(np.asarray(sparse["point:tip"]) - np.asarray(dense["point:tip"])).max() < 1e-10
    assert sparse.stats.newton_iterations == dense.stats.newton_iterations
    assert np.abs(np.asarray(band["point:tip"]) - np.asarray(dense["point:tip"])).max() < 1e-10
    assert band.stats.newton_iterations == dense.stats.newton_iterations


def test_compiled_strain_energies_equal_the_numpy_element() -> None:
    """`System3D.energies` (compiled, all samples at once) against `System3D.strain_energy` (the
    NumPy element) on configurations with node rotations up to ~1.5 rad and strains from 1e-6
    up: the same formulas, so round-off only (the axial strain y/L - 1 cancels: ~1e-16 / strain
    relative; 1e-9 relative to the sample's energy is far above that and far below any error)."""
    from flexdyn.nonlinear.spatial.simulate3d import System3D
    from flexdyn.studies.percussion import FlexibleSettings, build_flexible_model, load_percussion_model

    arm, _, _ = load_percussion_model()
    system = System3D(build_flexible_model(arm, FlexibleSettings(elements_per_link=(3, 1, 3, 2))))
    rng = np.random.default_rng(7)
    q0 = system.initial_state()[0]
    qs = [system.integrate(q0, s * rng.normal(size=system.n_tan)) for s in (1e-6, 1e-3, 0.05, 0.5)]
    _, strain, _ = system.energies(qs, np.zeros((len(qs), system.n_tan)))
    numpy_path = np.array([system.strain_energy(q) for q in qs])
    assert np.all(numpy_path > 0)
    assert np.abs(strain - numpy_path).max() <= 1e-9 * numpy_path.max() and np.all(
        np.abs(strain - numpy_path) <= 1e-9 * numpy_path)

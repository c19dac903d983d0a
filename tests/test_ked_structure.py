"""KED of planar mechanisms: the instantaneous structure, its loads, and simulate_ked.

Independent references: the rigid inverse dynamics (a statically determinate structure must
carry the rigid model's cylinder forces in its quasi-static response, inertial loads included),
beam statics by hand, the undeformed-start dynamic amplification, and convergence of the plain
seed recursion to the split one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from flexdyn.errors import ModelError
from flexdyn.ked import SegmentMatrices, integrate
from flexdyn.ked.attachments import axial_rows
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import acceleration_jumps, run_ked, simulate_ked
from flexdyn.ked.structure import build_structure, resolve_flexible
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.rigid import solve_rigid_motion

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def forging():
    mech = load_mechanism(EXAMPLES / "forging_dds.toml")
    return mech, solve_rigid_motion(mech, "lifting")


@pytest.fixture(scope="module")
def boom():
    mech = load_mechanism(EXAMPLES / "hydraulic_boom.toml")
    return mech, solve_rigid_motion(mech, "lifting")


def _spring_forces(structure, state, q, z):
    pos, G = structure.attachment_geometry(q[None])
    B, hosts, _ = axial_rows(pos, G, structure.att.host, structure.cyl_flex_base, structure.cyl_flex_rod)
    out = {}
    for i, c in enumerate(structure.cyl_flex):
        ok = hosts[i] >= 0
        out[c.name] = state.cylinder_stiffness[i] * (B[0, i][ok] @ z[hosts[i][ok]])
    return out


def _check_batch_against_single_instants(structure, rigid, idx, scales=None) -> None:
    """`states` over many instants equals each instant assembled alone (a batch of one, `state`):
    no instant's data leaks into another's through the vectorisation, entry by entry to round-off
    (1e-13 of the largest entry: the same arithmetic, only the stacking differs). Each basis T is
    orthonormal and spans exactly the null space of that instant's constraints, checked against
    scipy's independent null_space (projectors agree to 1e-10: both are orthonormal, and the
    rank gap of these constraints is many orders above round-off)."""
    batch = structure.states(rigid.q[idx], rigid.qd[idx], rigid.qdd[idx], rigid.time[idx], force_scales=scales)
    C = structure.constraint_matrices(rigid.q[idx])
    for i, k in enumerate(idx):
        one = structure.state(
            rigid.q[k], rigid.qd[k], rigid.qdd[k], float(rigid.time[k]), force_scale=None if scales is None else scales[i]
        )
        for key in ("M", "K", "P", "P_gravity", "P_external", "cylinder_stiffness"):
            a, b = getattr(batch[i], key), getattr(one, key)
            assert a.shape == b.shape and np.allclose(a, b, rtol=0, atol=1e-13 * max(1.0, float(np.abs(b).max(initial=0.0)))), key
        # T is any orthonormal basis of the null space (null_space_stack), and the space's zero
        # singular values are degenerate: an ulp between the batched and the single sines turns
        # the basis freely. The space itself is what must agree: its projectors to round-off
        # (1e-12: eps over the constraints' rank gap, many orders above round-off).
        T = batch[i].T
        assert T.shape == one.T.shape and np.allclose(T @ T.T, one.T @ one.T.T, rtol=0, atol=1e-12), "T"
        assert np.allclose(T.T @ T, np.eye(T.shape[1]), atol=1e-12)
        N = sla.null_space(C[i], rcond=1e-10)
        assert N.shape == T.shape and np.allclose(T @ T.T, N @ N.T, atol=1e-10)


@pytest.mark.parametrize("flexible, tol", [("cylinders", 1e-12), ("all", 1e-5)])
def test_quasi_static_spring_forces_equal_the_rigid_inverse_dynamics(forging, flexible: str, tol: float) -> None:
    """The locked forging mechanism is statically determinate, so the quasi-static response
    K^-1 P to gravity plus the d'Alembert loads of the lift (rotational terms included) must put
    exactly the rigid model's forces into the three cylinders. With rigid bodies only the two
    models hold the same masses: round-off. With the members as beams, their consistent mass
    lacks the section rotary inertia rho I L the rigid model counts: a few 1e-6."""
    mech, rigid = forging
    structure = build_structure(mech, rigid.case, flexible)
    worst = 0.0
    for k in (0, 37, 120, 200, 311, len(rigid.time) - 1):
        st = structure.state(rigid.q[k], rigid.qd[k], rigid.qdd[k], float(rigid.time[k]))
        Kr = st.T.T @ st.K @ st.T
        z = st.T @ np.linalg.solve(Kr, st.T.T @ st.P)
        scale = abs(rigid.cylinder_force("c1")[k])
        for name, F in _spring_forces(structure, st, rigid.q[k], z).items():
            worst = max(worst, abs(F - rigid.cylinder_force(name)[k]) / scale)
    assert worst <= tol


def test_structure_is_held_symmetric_and_definite(forging, boom) -> None:
    for mech, rigid in (forging, boom):
        for flexible in ("all", "cylinders", "links"):
            structure = build_structure(mech, rigid.case, flexible)
            st = structure.state(rigid.q[10], rigid.qd[10], rigid.qdd[10], float(rigid.time[10]))
            assert np.allclose(st.M, st.M.T, atol=1e-9 * np.abs(st.M).max())
            assert np.allclose(st.K, st.K.T, atol=1e-9 * np.abs(st.K).max())
            mats = SegmentMatrices(M=st.M, K=st.K, P=st.P, T=st.T)
            Mr, Kr, T = mats.reduced()
            assert T is not None and np.allclose(T.T @ T, np.eye(T.shape[1]), atol=1e-12)
            # T spans exactly the admissible motions: C T = 0 for the constraint rows
            C = structure.constraint_matrices(rigid.q[10:11])[0]
            assert np.max(np.abs(C @ T)) <= 1e-10 * max(1.0, np.abs(C).max())
            lam = sla.eigh(Kr, Mr, eigvals_only=True)
            assert lam[0] > 1e-12 * lam[-1]  # no rigid-body (mechanism) mode left


def test_boom_stress_and_cylinder_force_at_rest_by_hand() -> None:
    """Holding the boom at rest (arm horizontal): the cylinder carries the rigid model's force
    and the arm's largest stress, at the cylinder eye C on the O side, is
    |N|/A + M_C c / I with M_C = m_payload g L_CT + rho A g L_CT^2 / 2 and N the cylinder force's
    component along the arm."""
    mech = load_mechanism(EXAMPLES / "hydraulic_boom.toml")
    # the seed's structure: the hand statics has no P-delta of the geometric stiffness
    r = simulate_ked(mech, "holding", KedOptions(flexible="all", geometric=False))
    rigid = solve_rigid_motion(mech, "holding")
    F = r["cylinder_force:lift"]
    assert np.allclose(F, rigid.cylinder_force("lift"), rtol=1e-9)
    arm = mech.body("arm")
    sec, rho, g = arm.section, arm.material.rho, 9.81
    L_ct = 2.5
    M_c = 500.0 * g * L_ct + rho * sec.A * g * L_ct**2 / 2
    N = abs(F[0]) * 0.9 / np.hypot(0.9, 0.9)
    sigma = N / sec.A + M_c * 0.15 / sec.Iz
    assert np.allclose(r["stress_vm_max:arm"], sigma, rtol=1e-3)
    # static start, at rest: the deviation is the static sag and nothing moves
    dev = r["deviation:T"]
    assert np.allclose(dev, r["static_deviation:T"], rtol=0, atol=1e-9 * np.abs(dev).max())
    assert np.max(np.abs(r["dynamic_deviation:T"])) <= 1e-9 * np.abs(dev).max()
    assert dev[0, 1] < 0  # it sags


def test_undeformed_start_rings_about_the_static_sag() -> None:
    """Released undeformed at rest, the held boom (one flexible DOF when only the cylinder is
    flexible) swings between 0 and twice its static sag: dynamic amplification 2."""
    mech = load_mechanism(EXAMPLES / "hydraulic_boom.toml")
    r = simulate_ked(mech, "holding", KedOptions(flexible="cylinders", initial_state="undeformed"))
    sag = r["static_deviation:T"][:, 1]
    dev = r["deviation:T"][:, 1]
    assert dev[0] == pytest.approx(0.0, abs=1e-15)
    # 1 s at f = 14.8 Hz: the sampled extremes reach within (pi f dt)^2/2 of the exact ones
    f = float(r["frequency:1"][0])
    dt = float(r.time[1] - r.time[0])
    assert np.min(dev) / sag[0] == pytest.approx(2.0, abs=2 * (np.pi * f * dt) ** 2 / 2 + 1e-9)


def test_split_and_plain_recursions_converge_to_one_solution(boom) -> None:
    """The quasi-static split is the same equation. Reference: a 4x finer rigid grid with 800
    segments. On the case's grid, 40 split segments are within 2 % of the tip's dynamic
    amplitude, and so is the plain seed recursion with a segment per grid interval; the plain
    recursion with 40 segments is off by far more (the held stiffness kicks the structure)."""
    mech, rigid = boom
    point = rigid.case.end_effector
    fine = solve_rigid_motion(mech, "lifting", times=np.linspace(0.0, 4.0, 1601))
    ref = simulate_ked(mech, "lifting", KedOptions(flexible="all", n_segments=800), rigid=fine)[f"dynamic_deviation:{point}"][::4]

    def err(**kw):
        d = simulate_ked(mech, "lifting", KedOptions(flexible="all", **kw), rigid=rigid)[f"dynamic_deviation:{point}"]
        return float(np.max(np.abs(d - ref)) / np.max(np.abs(ref)))

    split40, plain40, plain400 = err(n_segments=40), err(n_segments=40, split="none"), err(n_segments=400, split="none")
    assert split40 <= 0.02 and plain400 <= 0.02
    assert plain40 > 5 * split40


def test_acceleration_jumps_are_found_and_cut(boom) -> None:
    mech, rigid = boom
    jumps = acceleration_jumps(rigid.qdd)
    # the sine ramp stops at t = 3 s: one jump, between 3.00 and 3.01 s
    assert len(jumps) == 1 and rigid.time[jumps[0]] == pytest.approx(3.0, abs=0.011)
    run = run_ked(mech, "lifting", KedOptions(flexible="cylinders"), rigid=rigid)
    # located on the drive signal inside the grid interval: the ramp ends at 3 s
    assert run.options["acceleration_jumps_s"] == [pytest.approx(3.0, abs=0.01 / 256)]


def test_flexibility_choices_and_their_errors(forging) -> None:
    mech, _ = forging
    assert resolve_flexible(mech, "all") == (("lazy_arm", "linkage"), ("c1", "c2", "c3"))
    assert resolve_flexible(mech, "cylinders") == ((), ("c1", "c2", "c3"))
    assert resolve_flexible(mech, "links") == (("lazy_arm", "linkage"), ())
    assert resolve_flexible(mech, "c1, linkage") == (("linkage",), ("c1",))
    with pytest.raises(ModelError, match="rigid body"):
        resolve_flexible(mech, ["carrier"])
    with pytest.raises(ModelError, match="neither a beam member"):
        resolve_flexible(mech, ["c9"])
    fourbar = load_mechanism(EXAMPLES / "fourbar.toml")
    with pytest.raises(ModelError, match="nothing"):
        resolve_flexible(fourbar, "cylinders")


def test_by_member_effects_and_natural_frequencies(forging) -> None:
    """Flexible cylinders lower the forging's first frequency far more than flexible links (the
    oil columns are ~10x softer than the linkage, FORGING.md), and they give the larger share of
    the tong's deviation."""
    mech, rigid = forging
    res = {f: simulate_ked(mech, "lifting", KedOptions(flexible=f, n_segments=20), rigid=rigid) for f in ("all", "cylinders", "links")}
    f1 = {k: float(np.min(v["frequency:1"])) for k, v in res.items()}
    assert f1["all"] < f1["cylinders"] < f1["links"]
    dev = {k: float(np.max(np.linalg.norm(v["deviation:A"], axis=1))) for k, v in res.items()}
    assert dev["cylinders"] > 5 * dev["links"]
    # "all" is about the sum of its parts: within their coupling
    assert dev["all"] == pytest.approx(dev["cylinders"] + dev["links"], rel=0.1)


def test_driven_pin_holds_the_crank() -> None:
    mech = load_mechanism(EXAMPLES / "fourbar.toml")
    r = simulate_ked(mech, None, KedOptions(flexible="all", n_segments=20))
    assert np.all(r["frequency:1"] > 50.0)  # no mechanism mode: the motor holds the crank
    assert np.all(np.isfinite(r["deviation:P"]))


def test_constraint_basis_integration_matches_reduced_coordinates() -> None:
    """A constant constraint basis T: integrating (M, K, P, T) in the full coordinates equals
    integrating the reduced system and mapping back, for both solvers."""
    rng = np.random.default_rng(2)
    n = 5
    A = rng.standard_normal((n, n))
    M = A @ A.T + n * np.eye(n)
    B = rng.standard_normal((n, n))
    K = (B @ B.T + n * np.eye(n)) * 100
    P = rng.standard_normal(n)
    T = np.linalg.qr(rng.standard_normal((n, 3)))[0]
    from flexdyn.ked import ConstantSystem, SegmentSequence

    times = np.linspace(0, 1, 11)
    full = SegmentSequence(times=times, segments=[SegmentMatrices(M=M, K=K, P=P, T=T)] * 10)
    red = ConstantSystem(M=T.T @ M @ T, K=T.T @ K @ T, load=T.T @ P)
    for solver, opts in (("modal", {}), ("newmark", {"substeps": 5})):
        a = integrate(full, times, "undeformed", solver=solver, **opts)
        b = integrate(red, times, "undeformed", solver=solver, **opts)
        assert np.allclose(a.z, b.z @ T.T, rtol=0, atol=1e-12 * np.abs(a.z).max())
        s = integrate(full, times, "static", solver=solver, **opts)
        assert np.allclose(s.z, s.z[0], rtol=0, atol=1e-12 * np.abs(s.z).max())


@pytest.mark.parametrize("flexible", ["all", "cylinders", "links"])
def test_batched_states_equal_single_states(forging, flexible: str) -> None:
    """A batch over the lift equals its instants assembled alone, for each flexibility choice."""
    mech, rigid = forging
    structure = build_structure(mech, rigid.case, flexible)
    _check_batch_against_single_instants(structure, rigid, np.arange(0, len(rigid.time), 57))


def test_frequencies_along_motion_match_the_run(boom) -> None:
    from flexdyn.ked.simulate import frequencies_along_motion

    mech, rigid = boom
    n_t = len(rigid.time)  # 401: 200 segments of two intervals hold their matrices at the odd samples
    times, lengths, freqs = frequencies_along_motion(mech, "lifting", flexible="all", n_samples=n_t, n_modes=3, rigid=rigid)
    r = simulate_ked(mech, "lifting", KedOptions(flexible="all", n_segments=(n_t - 1) // 2), rigid=rigid)
    # not at the ramp's stop (3 s): the run's one-interval jump segment holds the structure after
    # the acceleration step, whose geometric stiffness (of the inertial loads) differs
    mids = np.arange(1, n_t - 1, 2)
    keep = [i for i in mids if min(abs(times[i] - j) for j in r.meta["acceleration_jumps_s"]) > 0.02]
    k = np.searchsorted(r.time, times[keep])
    assert len(keep) >= 3 and np.allclose(freqs[keep, 0], r["frequency:1"][k], rtol=1e-10)
    assert np.all(np.diff(freqs, axis=1) > 0) and set(lengths) == {"lift"}


def test_damped_split_agrees_with_damped_plain_recursion(boom) -> None:
    """With modal damping the split must add -C z_s' to the remainder's load; then split and
    plain recursions still converge to one solution, and the ringing after the stop decays."""
    mech, rigid = boom
    point = rigid.case.end_effector
    kw = dict(flexible="all", damping_ratio=0.05)
    split = simulate_ked(mech, "lifting", KedOptions(n_segments=40, **kw), rigid=rigid)[f"dynamic_deviation:{point}"]
    plain = simulate_ked(mech, "lifting", KedOptions(n_segments=400, split="none", **kw), rigid=rigid)[f"dynamic_deviation:{point}"]
    amp = np.max(np.abs(plain))
    assert np.max(np.abs(split - plain)) <= 0.05 * amp
    t = rigid.time
    late = np.abs(split[t > 3.7]).max()
    early = np.abs(split[(t > 3.0) & (t < 3.3)]).max()
    # zeta = 0.05 at ~9 Hz: the envelope falls by exp(-zeta w 0.5 s) ~ 0.24 from 3.2 to 3.7 s
    assert late < 0.5 * early


def test_slider_motor_and_external_force_paths() -> None:
    """The slider-crank with its connecting rod as a steel tube: a slider (guide), a driven pin
    and an external force with a time scale all enter the structure; a batch equals its instants
    assembled alone and T spans the constraints' null space, the structure is held (no mechanism mode), and the run is finite."""
    import tomllib

    from flexdyn.model.mechanism_loader import mechanism_from_dict

    data = tomllib.loads((EXAMPLES / "slider_crank.toml").read_text())
    data["materials"] = {"steel": {"E": "206 GPa", "nu": 0.3, "rho": "7850 kg/m^3"}}
    data["sections"] = {"tube": {"type": "hollow_circle", "outer_radius": "8 mm", "inner_radius": "6 mm"}}
    data["bodies"]["rod"] = {"type": "member", "segments": [["B", "P"]], "section": "tube", "material": "steel", "elements": 4}
    mech = mechanism_from_dict(data)
    rigid = solve_rigid_motion(mech, "spin_up")
    structure = build_structure(mech, rigid.case, "all")
    assert len(structure.slider_att) == 1 and len(structure.motor_a) == 1 and len(structure.force_att) == 1
    idx = np.array([0, 60, 125, 200, 250])
    scales = rigid.mass_model.force_scale(rigid.time)[:, idx].T
    _check_batch_against_single_instants(structure, rigid, idx, scales)
    r = simulate_ked(mech, "spin_up", KedOptions(flexible="all"), rigid=rigid)
    assert np.all(r["frequency:1"] > 100.0)
    assert np.all(np.isfinite(r["deviation:P"])) and np.max(np.abs(r["deviation:P"])) > 0


def test_cli_run_method_ked(tmp_path: Path) -> None:
    import json

    from flexdyn.cli.main import main

    out = tmp_path / "run"
    rc = main(["run", str(EXAMPLES / "hydraulic_boom.toml"), "--case", "holding", "--method", "ked", "--flexible", "cylinders", "--no-plots", "--out", str(out)])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "ked" and summary["meta"]["flexible_cylinders"] == ["lift"]
    header = (out / "signals.csv").read_text().splitlines()[0]
    assert "deviation:T_y [m]" in header and "frequency:1 [Hz]" in header


def test_cli_modes_along_motion(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import csv

    from flexdyn.cli.main import main

    out = tmp_path / "modes"
    model = str(EXAMPLES / "hydraulic_boom.toml")
    assert main(["modes", model, "--case", "lifting", "--along-motion", "--samples", "6", "--n", "2", "--out", str(out)]) == 0
    rows = list(csv.reader((out / "frequencies_along_motion.csv").open()))
    assert rows[0][-2:] == ["f1 [Hz]", "f2 [Hz]"] and len(rows) == 7
    assert (out / "frequencies_along_motion.png").stat().st_size > 0
    assert main(["modes", model, "--case", "holding", "--flexible", "cylinders", "--n", "1"]) == 0
    assert "mode  1" in capsys.readouterr().out


def test_elementwise_rotations_equal_the_block_diagonal_products() -> None:
    """``R^T A R``, ``R^T T``, ``R v`` and ``R^T v`` of the co-rotated frames, taken elementwise,
    against the block-diagonal rotation matrix built explicitly (exact to round-off)."""
    from flexdyn.ked.corotation import _to_body_axes, rotate_triples

    rng = np.random.default_rng(0)
    ns, nt = 4, 5
    n = 3 * nt
    A, T, v = rng.standard_normal((ns, n, n)), rng.standard_normal((ns, n, 7)), rng.standard_normal((ns, n))
    ang = rng.standard_normal((ns, nt))
    c, s = np.cos(ang), np.sin(ang)
    R = np.zeros((ns, n, n))
    for i in range(nt):
        R[:, 3 * i, 3 * i], R[:, 3 * i, 3 * i + 1] = c[:, i], -s[:, i]
        R[:, 3 * i + 1, 3 * i], R[:, 3 * i + 1, 3 * i + 1] = s[:, i], c[:, i]
        R[:, 3 * i + 2, 3 * i + 2] = 1.0
    Rt = np.transpose(R, (0, 2, 1))
    tol = 1e-14 * n  # round-off of a few products of unit-size numbers
    def tr(X):
        return np.transpose(X, (0, 2, 1))

    # R^T A R = (R^T (R^T A)^T)^T: the rows' turn twice
    assert np.abs(tr(_to_body_axes(tr(_to_body_axes(A, c, s)), c, s)) - Rt @ A @ R).max() <= tol
    assert np.abs(_to_body_axes(T, c, s) - Rt @ T).max() <= tol
    assert np.abs(rotate_triples(v, ang) - np.einsum("sij,sj->si", R, v)).max() <= tol
    assert np.abs(rotate_triples(v, ang, inverse=True) - np.einsum("sij,sj->si", Rt, v)).max() <= tol


def test_damping_table_is_read_by_both_methods_and_options_replace_it() -> None:
    """A mechanism file's [damping] table is the model's; a run option replaces its part; KED's
    Newmark solver refuses the parts it cannot take; an over-critical Rayleigh mode is refused."""
    import dataclasses as dc

    from flexdyn.errors import ModelError, SolverError
    from flexdyn.model.fields import load_toml
    from flexdyn.model.mechanism_loader import mechanism_from_dict
    from flexdyn.nonlinear import method

    data = load_toml(EXAMPLES / "hydraulic_boom.toml")
    data["damping"] = {"rayleigh_beta": "4e-4 s", "cylinders": {"lift": "1e5 N s/m"}}
    mech = mechanism_from_dict(data)
    assert mech.damping.rayleigh_beta == pytest.approx(4e-4) and mech.damping.cylinder_damping("lift") == 1e5
    held = dc.replace(mech.case("holding"), dt=0.005, t_end=0.05)
    mech = dc.replace(mech, cases={**mech.cases, "holding": held})
    r = simulate_ked(mech, "holding", KedOptions(flexible="cylinders", initial_state="undeformed", check="off"))
    assert r.meta["damping"]["rayleigh_beta_s"] == pytest.approx(4e-4)
    assert r.meta["damping"]["cylinder_N_s_per_m"] == {"lift": 1e5}
    r2 = simulate_ked(mech, "holding", KedOptions(flexible="cylinders", initial_state="undeformed", check="off",
                                                  rayleigh_beta=0.0, cylinder_damping=0.0))
    assert r2.meta["damping"]["rayleigh_beta_s"] == 0.0 and r2.meta["damping"]["cylinder_N_s_per_m"] == {"lift": 0.0}
    from flexdyn.nonlinear.options import NonlinearOptions

    nl = method.run(mech, held, NonlinearOptions(substeps=1, flexible="cylinders", initial_state="undeformed"))
    assert nl.meta["rayleigh_beta_s"] == pytest.approx(4e-4) and nl.meta["cylinder_damping_N_s_per_m"] == {"lift": 1e5}
    with pytest.raises(ModelError, match="modal solver"):
        simulate_ked(mech, "holding", KedOptions(flexible="cylinders", solver="newmark", check="off"))
    with pytest.raises(SolverError, match="over-critical"):
        simulate_ked(mech, "holding", KedOptions(flexible="cylinders", check="off", rayleigh_beta=1.0))
    bad = dict(data, damping={"modal_ratio": 1.5, "cylinders": {"nope": "1 N s/m"}})
    with pytest.raises(ModelError, match="modal_ratio"):
        mechanism_from_dict(bad)


def test_state_file_from_the_case_table_and_the_cli(tmp_path) -> None:
    """A case's ``state_file`` (relative to the model file) starts KED from it; a state that
    pulls a pin apart is refused naming the part; ``flexdyn run --method ked --state-file``."""
    import dataclasses
    import shutil

    from flexdyn.cli.main import main
    from flexdyn.ked.given_state import mesh_parts, write_ked_state
    from flexdyn.ked.simulate import run_ked_checked

    opts = KedOptions(flexible="all", check="off")
    base = run_ked_checked(load_mechanism(EXAMPLES / "hydraulic_boom.toml"), "lifting", opts)
    z0 = 2.0 * base.z_static[0]
    write_ked_state(tmp_path / "start.csv", base.structure, z0, np.zeros_like(z0))
    model = tmp_path / "boom.toml"
    shutil.copy(EXAMPLES / "hydraulic_boom.toml", model)
    text = model.read_text().replace('locked = ["lift"]', 'locked = ["lift"]\nstate_file = "start.csv"')
    model.write_text(text)
    mech = load_mechanism(model)
    assert mech.case("holding").state_file == str(tmp_path / "start.csv")
    # the key is checked at load, as in [system] files: a missing file names the field
    model.write_text(text.replace('"start.csv"', '"missing.csv"'))
    with pytest.raises(ModelError, match=r"cases\.holding\.state_file = 'missing.csv': no such file"):
        load_mechanism(model)
    model.write_text(text)
    r = run_ked_checked(mech, "holding", opts)
    assert r.options["state_file"] == str(tmp_path / "start.csv")
    assert np.allclose(r.z[0], z0, rtol=0, atol=1e-12 * np.abs(z0).max())
    bad = z0.copy()
    bad[mesh_parts(base.structure)["arm"][0]] += 1e-3  # the arm's node at the ground pin O moves
    write_ked_state(tmp_path / "bad.csv", base.structure, bad, np.zeros_like(bad))
    with pytest.raises(ModelError, match="do not satisfy the joints"):
        run_ked_checked(mech, "holding", dataclasses.replace(opts, state_file=str(tmp_path / "bad.csv")))
    out = tmp_path / "out"
    assert main(["run", str(model), "--case", "holding", "--method", "ked", "--state-file", str(tmp_path / "start.csv"),
                 "--out", str(out), "--no-plots", "--quiet"]) == 0


def test_compiled_turn_equals_the_elementwise_rotation() -> None:
    """The compiled co-rotation of stiffness-like stacks (flexdyn.ked.corotation._turned) against
    the explicit block-diagonal R^T A R, symmetrised: equal to 1e-13 of the matrix scale (both
    sum the same four products per entry, in a different order)."""
    from flexdyn.ked.corotation import _turned

    rng = np.random.default_rng(11)
    n_s, nt = 3, 4
    A = rng.standard_normal((n_s, 3 * nt, 3 * nt))
    A = A + np.transpose(A, (0, 2, 1))
    ang = rng.uniform(-np.pi, np.pi, (n_s, nt))
    want = np.empty_like(A)
    for k in range(n_s):
        R = np.zeros((3 * nt, 3 * nt))
        for i, a in enumerate(ang[k]):
            R[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
        X = R.T @ A[k] @ R
        want[k] = 0.5 * (X + X.T)
    got = _turned(A, np.cos(ang), np.sin(ang))
    assert np.max(np.abs(got - want)) <= 1e-13 * np.max(np.abs(A))
    assert np.array_equal(got, np.transpose(got, (0, 2, 1)))

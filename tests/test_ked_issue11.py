"""KED you can trust on fast mechanisms (issue 11): converged defaults, self-check, divergence
watch, co-rotated frames and the geometric stiffness's kineto-static forces."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import SolverError
from flexdyn.ked.corotation import rotate_states
from flexdyn.ked.geometric import element_axial_forces, quasi_static
from flexdyn.ked.reactions import constraint_forces, split_reactions
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import static_responses_and_modes, simulate_ked
from flexdyn.ked.structure import build_structure
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.validation.cases_ked_mechanisms import load_example
from flexdyn.validation.registry import all_cases

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def slider_crank():  # type: ignore[no-untyped-def]
    mech, case = load_example("simeon_slider_crank", t_end=0.1)
    return mech, case, solve_rigid_motion(mech, case.name)


@pytest.mark.parametrize("name", ["ked-segment-convergence", "ked-simeon-slider-crank", "ked-flexible-fourbar"])
def test_validation_case_passes(name: str) -> None:
    checks = all_cases()[name]()
    assert len(checks) >= 2
    failed = [(c.quantity, c.computed, c.reference, c.tolerance) for c in checks if not c.passed]
    assert not failed, failed


def test_unresolved_run_is_flagged_not_reported_as_success(slider_crank) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid = slider_crank
    # 10 segments over 0.1 s: the crank turns by ~1.2 rad per segment (the default allows 0.1)
    with pytest.raises(SolverError, match=r"not resolved.*'M' on 'rod'.*t = .*Remedy: more segments"):
        simulate_ked(mech, case, KedOptions(n_segments=10, check="error"), rigid=rigid)
    with pytest.warns(RuntimeWarning, match="not resolved"):
        warned = simulate_ked(mech, case, KedOptions(n_segments=10), rigid=rigid)  # check="auto": given segments warn
    assert warned.stats.success is False
    assert warned.meta["error_estimate"] > warned.meta["error_estimate_tolerance"]
    fine = simulate_ked(mech, case, rigid=rigid)
    assert fine.stats.success is True
    assert fine.meta["error_estimate"] <= 0.01


def test_cli_summary_reports_the_failed_self_check(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "flexdyn.cli.main", "run", str(ROOT / "examples" / "simeon_slider_crank.toml"),
           "--method", "ked", "--segments", "20", "--out", str(out), "--quiet"]
    subprocess.run(cmd, check=True, capture_output=True, env={"PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"})
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solver"]["success"] is False
    assert "not resolved" in summary["solver"]["message"]
    assert summary["meta"]["error_estimate"] > 0.01


def test_seed_recursion_in_global_axes_is_stopped_as_divergent() -> None:
    # the whole case (0.15 s): the energy of the seed's recursion (sudden switches, global axes)
    # reaches 751x what the loads gave (the corrected switches happen to hold it: not the seed's)
    mech, case = load_example("simeon_slider_crank")
    with pytest.raises(SolverError, match=r"diverges.*Remedy"):
        simulate_ked(mech, case, KedOptions(frame="global", geometric=False, mode_cutoff=None, n_segments=40, check="off",
                                            switches="sudden"))
    # and the same recursion in co-rotated frames is not
    assert simulate_ked(mech, case, KedOptions(geometric=False, mode_cutoff=None, n_segments=40, check="off")).stats.success


def test_corotated_structure_has_the_same_spectrum_and_constant_member_blocks(slider_crank) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid = slider_crank
    s = build_structure(mech, case)
    rows = np.array([0, 100, 250])
    states = s.states(rigid.q[rows], rigid.qd[rows], rigid.qdd[rows], rigid.time[rows])
    rotated = rotate_states(s, states, rigid.q[rows])
    for (w_g, _), (w_c, _) in zip(static_responses_and_modes(states)[3], static_responses_and_modes(rotated)[3]):
        np.testing.assert_allclose(w_c, w_g, rtol=1e-9)  # R is orthogonal: frame-invariant spectrum
    b, lo, hi, K0, M0 = s._member_blocks[0]
    for st in rotated:  # the rod's own matrices do not turn with it any more
        np.testing.assert_allclose(st.K[lo:hi, lo:hi], K0, rtol=1e-10, atol=1e-9 * np.abs(K0).max())
        np.testing.assert_allclose(st.M[lo:hi, lo:hi], M0, rtol=1e-10, atol=1e-12 * np.abs(M0).max())


def test_axial_force_of_the_rod_is_the_rigid_pin_force(slider_crank) -> None:  # type: ignore[no-untyped-def]
    """The geometric stiffness's axial force (quasi-static K^-1 P of the statically determinate
    structure) at the rod's slider end equals the rigid inverse dynamics' pin force along the rod."""
    mech, case, rigid = slider_crank
    s = build_structure(mech, case)
    rows = np.arange(0, len(rigid.time), 40)
    states = s.states(rigid.q[rows], rigid.qd[rows], rigid.qdd[rows], rigid.time[rows])
    N = element_axial_forces(s, rigid.q[rows], quasi_static(states))
    B, P = rigid.point_position("B", "rod")[rows], rigid.point_position("P", "rod")[rows]
    e = (P - B) / np.linalg.norm(P - B, axis=1)[:, None]
    # force of the slider on the rod (the pin's first body) at P, along B -> P: the rod's end
    # force, so its tension is +F.e
    N_end = np.sum(rigid.pin_force("P")[rows] * e, axis=1)
    p_node = s.point_att["P"]
    last = int(np.flatnonzero(s.node_dof[s.el_nodes[:, 1]] == s.att.host[p_node, 0])[0])  # the element ending at P
    # the element next to P carries the pin force less half its own d'Alembert load: bound that
    # by the rod's largest inertial force per element, m_el * max|a|
    m_el = 7870 * 64e-6 * 0.3 / len(s.el_nodes)
    a_max = float(np.max(np.linalg.norm(rigid.point_velocity_acceleration("P", "rod")[1], axis=1)))
    assert np.max(np.abs(N[:, last] - N_end)) <= m_el * a_max
    assert np.max(np.abs(N_end)) > 1.5 * m_el * a_max  # the force is larger than the tolerance


def test_quasi_static_joint_forces_are_the_rigid_inverse_dynamics(slider_crank) -> None:  # type: ignore[no-untyped-def]
    """At the quasi-static state (z = K^-1 P, z'' = 0) the KED multipliers are the rigid pin and
    drive forces: the same equilibrium, up to the rod's section rotary inertia that the rigid
    model counts and the consistent beam mass does not ((h / L)^2 = 7e-4 of the rod's inertia)."""
    mech, case, rigid = slider_crank
    s = build_structure(mech, case)
    rows = np.arange(0, len(rigid.time), 25)
    states = s.states(rigid.q[rows], rigid.qd[rows], rigid.qdd[rows], rigid.time[rows])
    z = quasi_static(states)
    times = rigid.time[rows]
    # each instant its own segment start (frac = 0): held = boundary structure; the last one dropped
    mu = constraint_forces(s, rigid.q[rows][:-1], states[:-1], states, times, times[:-1], z[:-1], 0 * z[:-1], corotated=False)
    forces = split_reactions(s, mu)
    for pin in ("O", "B", "P"):
        ref = rigid.pin_force(pin)[rows][:-1]
        assert np.max(np.abs(forces[f"joint_force:{pin}"] - ref)) <= 1e-3 * np.max(np.abs(ref))
    ref_t = rigid.motor_torque("O")[rows][:-1]
    assert np.max(np.abs(forces["joint_torque:O"] - ref_t)) <= 1e-3 * np.max(np.abs(ref_t))


def test_ked_result_has_joint_forces_in_the_summary(slider_crank) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid = slider_crank
    res = simulate_ked(mech, case, rigid=rigid)
    for name in ("O", "B", "P", "guide"):
        assert res.signals[f"joint_force:{name}"].shape == (len(res.time), 2)
    # rigid plus elastic inertia: close to the rigid forces (a few % here), not equal
    diff = np.max(np.abs(res.signals["joint_force:B"] - rigid.pin_force("B")))
    assert 1e-4 < diff / np.max(np.abs(rigid.pin_force("B"))) < 0.1

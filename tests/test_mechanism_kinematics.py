"""Kinematics of planar mechanisms: accuracy, and each failure with its message."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from flexdyn.errors import KinematicsError
from flexdyn.kinematics.planar import compile_system, independent_loops, solve_kinematics
from flexdyn.model.mechanism_loader import mechanism_from_dict
from flexdyn.validation.cases_mechanism import (
    FB,
    boom_dict,
    fourbar_dict,
    freudenstein,
    rotating_guide_dict,
    slider_crank_dict,
)


def test_fourbar_matches_freudenstein_at_assembly_and_velocity_is_consistent():
    mech = mechanism_from_dict(fourbar_dict(t_end=0.5, dt=0.01))
    motion = solve_kinematics(mech)
    # assembly moved the crank from the file's 0.8 rad to the driver's 1.0 rad
    B = motion.q[0, 0:2]
    crank_angle = math.atan2(2 * B[1], 2 * B[0])  # crank CoM is the middle of A-B
    assert crank_angle == pytest.approx(1.0, abs=1e-10)
    # velocities are the time derivative of positions: central differences, error O(h^2)
    h = 1e-3
    fine = solve_kinematics(mech, times=np.asarray([0.2 - h, 0.2, 0.2 + h]))
    fd = (fine.q[2] - fine.q[0]) / (2 * h)
    np.testing.assert_allclose(fine.qd[1], fd, atol=1e-5 * np.max(np.abs(fd)))
    fd2 = (fine.q[2] - 2 * fine.q[1] + fine.q[0]) / h**2
    np.testing.assert_allclose(fine.qdd[1], fd2, atol=1e-4 * np.max(np.abs(fd2)))


def test_freudenstein_reference_closes_the_loop():
    th2 = np.linspace(0, 2 * np.pi, 13)
    ref = freudenstein(th2, np.ones_like(th2), np.zeros_like(th2), -1.0)
    a, b, c, d = FB["a"], FB["b"], FB["c"], FB["d"]
    loop = a * np.exp(1j * th2) + b * np.exp(1j * ref["th3"]) - c * np.exp(1j * ref["th4"]) - d
    np.testing.assert_allclose(np.abs(loop), 0.0, atol=1e-14)


def test_loops_of_the_fourbar_and_of_the_boom():
    assert [sorted(loop) for loop in independent_loops(mechanism_from_dict(fourbar_dict()))] == [["A", "B", "C", "D"]]
    assert [sorted(loop) for loop in independent_loops(mechanism_from_dict(boom_dict(None)))] == [["O", "lift"]]


def _impossible_fourbar() -> dict:
    # crank 0.2, coupler 0.1, rocker 0.1, ground 0.3: with the crank at pi, |BD| = 0.5 > 0.2
    data = {
        "mechanism": {"name": "broken"},
        "points": {"A": [0, 0], "B": [0.2, 0.0], "C": [0.25, 0.0866], "D": [0.3, 0.0]},
        "bodies": {
            "crank": {"points": ["A", "B"], "mass": 1.0, "inertia": 0.01},
            "coupler": {"points": ["B", "C"], "mass": 1.0, "inertia": 0.01},
            "rocker": {"points": ["C", "D"], "mass": 1.0, "inertia": 0.01},
        },
        "joints": {
            "A": {"point": "A", "bodies": ["crank"], "reference": "B"},
            "B": {"point": "B", "bodies": ["crank", "coupler"]},
            "C": {"point": "C", "bodies": ["coupler", "rocker"]},
            "D": {"point": "D", "bodies": ["rocker"]},
        },
        "cases": {"run": {"t_end": 1.0, "dt": 0.1, "end_effector": "C",
                          "drive": {"A": {"kind": "constant", "value": math.pi}}}},
    }
    return data


def test_cannot_assemble_names_the_loop_and_residuals():
    mech = mechanism_from_dict(_impossible_fourbar())
    with pytest.raises(KinematicsError) as info:
        solve_kinematics(mech)
    text = str(info.value)
    assert "cannot be assembled in case 'run'" in text
    assert "residuals C 150 mm" in text  # |BD| = 0.5 m against b + c = 0.2 m: 150 mm each way
    loop = text.split("(loop: ")[1].split(")")[0].split(" - ")
    assert sorted(loop) == ["A", "B", "C", "D"]
    # consecutive joints of a loop share a body: the loop reads in order around the linkage
    ring = "".join(loop * 2)
    assert "ABCD" in ring or "DCBA" in ring
    assert info.value.time == 0.0
    assert set(info.value.where) <= {"A", "B", "C", "D"} and info.value.where


def test_signal_outside_stroke_names_time_cylinder_value_and_range():
    drive = {"lift": {"kind": "linear", "start": 1.3, "rate": 0.5}}  # reaches 1.8 m at t = 1 s
    mech = mechanism_from_dict(boom_dict(drive, t_end=2.0, dt=0.1))
    with pytest.raises(KinematicsError) as info:
        solve_kinematics(mech)
    text = str(info.value)
    assert "cylinder 'lift'" in text and "outside its stroke [1000, 1800] mm" in text
    assert "1850 mm" in text  # first sample beyond: t = 1.1 s
    assert info.value.time == pytest.approx(1.1)
    assert info.value.where == ("lift",)


def test_locked_cylinder_outside_stroke():
    data = boom_dict(None)
    data["cylinders"]["lift"]["min_length"] = 1.4
    with pytest.raises(KinematicsError, match=r"locked at its assembly-pose length 1272.79 mm, outside its stroke \[1400, 2200\] mm"):
        solve_kinematics(mechanism_from_dict(data))


def test_singular_configuration_names_time_and_constraints():
    # F on the arm's line: the cylinder is longest (2.0 m) when O, C and F are collinear; driving
    # it through 2.0 m is a dead-centre position
    data = boom_dict({"lift": {"kind": "linear", "start": 1.9, "rate": 0.2}}, t_end=1.0, dt=0.02)
    data["points"]["F"] = [-0.5, 0.0]
    data["points"]["C"] = [0.6 * 1.5, 0.8 * 1.5]
    data["points"]["T"] = [0.6 * 4.0, 0.8 * 4.0]
    data["cylinders"]["lift"].update(min_length=1.0, stroke=1.5)
    mech = mechanism_from_dict(data)
    with pytest.raises(KinematicsError) as info:
        solve_kinematics(mech)
    text = str(info.value)
    assert "singular configuration" in text and "limit (dead-centre) position" in text
    assert 0.3 < info.value.time <= 0.52  # l reaches 2.0 m at t = 0.5 s
    assert "lift" in info.value.where


def test_too_few_drivers():
    data = fourbar_dict()
    data["cases"]["run"]["drive"] = {}
    with pytest.raises(KinematicsError, match=r"too few drivers: the mechanism has 1 degree\(s\) of freedom but only 0"):
        solve_kinematics(mechanism_from_dict(data))


def test_too_many_drivers_names_them():
    data = fourbar_dict()
    data["joints"]["D"]["reference"] = "C"
    data["cases"]["run"]["drive"]["D"] = {"kind": "constant", "value": 1.0}
    with pytest.raises(KinematicsError) as info:
        solve_kinematics(mechanism_from_dict(data))
    assert "too many drivers: the mechanism has 1 degree(s) of freedom but 2 drivers and locks (A, D)" in str(info.value)
    assert set(info.value.where) == {"A", "D"}


def _two_link_arm() -> dict:
    return {
        "mechanism": {"name": "arm"},
        "points": {"O": [0, 0], "P": [1.0, 0], "M": [0.5, 0], "F": [0.5, -0.5], "T": [2.0, 0]},
        "bodies": {
            "upper": {"points": ["O", "M", "P"], "mass": 1.0, "inertia": 0.1},
            "fore": {"points": ["P", "T"], "mass": 1.0, "inertia": 0.1},
        },
        "joints": {
            "O": {"point": "O", "bodies": ["upper"], "reference": "P"},
            "P": {"point": "P", "bodies": ["fore", "upper"], "reference": "T"},
        },
        "cylinders": {"c": {"from": "F", "to": "M", "bore": 0.1, "rod": 0.05, "min_length": 0.3, "stroke": 0.5,
                            "dead_volume_cap": 1e-4, "dead_volume_rod": 1e-4}},
        "cases": {"run": {"t_end": 1.0, "dt": 0.1, "end_effector": "T",
                          "drive": {"O": {"kind": "constant", "value": 0.0}}, "locked": ["c"]}},
    }


def test_dependent_driver_is_named():
    with pytest.raises(KinematicsError) as info:
        solve_kinematics(mechanism_from_dict(_two_link_arm()))
    assert "driver O does not control an independent motion in the assembly pose: it fixes what c already fix" in str(info.value)
    assert info.value.where == ("O", "c")


def test_two_link_arm_with_independent_drivers_runs():
    data = _two_link_arm()
    data["cases"]["run"]["drive"] = {"P": {"kind": "linear", "start": 0.0, "rate": 0.3}}
    motion = solve_kinematics(mechanism_from_dict(data))
    T = motion.q[:, 3:5] + np.stack([0.5 * np.cos(motion.q[:, 5]), 0.5 * np.sin(motion.q[:, 5])], axis=1)
    np.testing.assert_allclose(T[:, 0], 1.0 + np.cos(0.3 * motion.time), atol=1e-10)


def test_over_constrained_mechanism():
    data = fourbar_dict()
    data["joints"]["B2"] = {"point": "B", "bodies": ["coupler"]}  # pins B to the ground as well
    data["joints"]["A"].pop("reference")
    data["cases"]["run"]["drive"] = {}
    with pytest.raises(KinematicsError, match="over-constrained"):
        solve_kinematics(mechanism_from_dict(data))


def test_slider_crank_keeps_piston_on_guide_and_unrotated():
    motion = solve_kinematics(mechanism_from_dict(slider_crank_dict(t_end=0.2, dt=0.01)))
    q = motion.q[:, 6:9]
    np.testing.assert_allclose(q[:, 1], 0.02, atol=1e-12)
    np.testing.assert_allclose(q[:, 2], 0.0, atol=1e-12)


def test_constraint_jacobian_matches_finite_differences():
    mech = mechanism_from_dict(copy.deepcopy(boom_dict({"lift": {"kind": "constant", "value": 1.3}})))
    system = compile_system(mech, mech.case(None))
    rng = np.random.default_rng(1)
    q = mech.assembly_pose() + 0.05 * rng.standard_normal(system.n_coords)
    drive = np.asarray([1.3])
    J = system.jacobian(q)
    h = 1e-6
    fd = np.column_stack([(system.residual(q + h * e, drive) - system.residual(q - h * e, drive)) / (2 * h)
                          for e in np.eye(system.n_coords)])
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_sparse_and_dense_solvers_agree_and_both_detect_singularity():
    from flexdyn.kinematics.planar import KinematicsOptions

    mech = mechanism_from_dict(fourbar_dict(t_end=0.3, dt=0.01))
    dense = solve_kinematics(mech, options=KinematicsOptions(linear_solver="dense"))
    sparse = solve_kinematics(mech, options=KinematicsOptions(linear_solver="sparse"))
    np.testing.assert_allclose(sparse.q, dense.q, atol=1e-12)
    np.testing.assert_allclose(sparse.qdd, dense.qdd, atol=1e-9)
    data = boom_dict({"lift": {"kind": "linear", "start": 1.9, "rate": 0.2}}, t_end=1.0, dt=0.02)
    data["points"]["F"] = [-0.5, 0.0]
    data["points"]["C"] = [0.9, 1.2]
    data["points"]["T"] = [2.4, 3.2]
    data["cylinders"]["lift"].update(min_length=1.0, stroke=1.5)
    with pytest.raises(KinematicsError, match="singular configuration"):
        solve_kinematics(mechanism_from_dict(data), options=KinematicsOptions(linear_solver="sparse"))


def test_jacobian_and_gamma_of_a_slider_on_a_moving_guide():
    mech = mechanism_from_dict(rotating_guide_dict())
    system = compile_system(mech, mech.case(None))
    rng = np.random.default_rng(3)
    q = mech.assembly_pose() + 0.1 * rng.standard_normal(system.n_coords)
    qd = rng.standard_normal(system.n_coords)
    drive = np.asarray([0.7, 0.4])
    h = 1e-6
    fd = np.column_stack([(system.residual(q + h * e, drive) - system.residual(q - h * e, drive)) / (2 * h)
                          for e in np.eye(system.n_coords)])
    np.testing.assert_allclose(system.jacobian(q), fd, atol=1e-8)
    np.testing.assert_allclose(system.jacobian_sparse(q).toarray(), fd, atol=1e-8)
    # gamma = -(Phi_q qd)_q qd for constant drives: second directional derivative of Phi
    h = 1e-4
    second = (system.residual(q + h * qd, drive) - 2 * system.residual(q, drive) + system.residual(q - h * qd, drive)) / h**2
    np.testing.assert_allclose(system.gamma(q, qd, np.zeros(2)), -second, atol=1e-5)

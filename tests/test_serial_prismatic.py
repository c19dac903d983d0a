"""Prismatic D-H joints: kinematics against finite differences, RNEA against the Lagrangian
route on a PRP arm, the serial-arm file format, and the flexible chain's slider."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.kinematics.serial import forward_kinematics, geometric_jacobian, point_positions
from flexdyn.model.serial_arm import DHParameters, RigidBodyInertia, SerialArm, SerialLink
from flexdyn.model.serial_loader import load_serial_arm
from flexdyn.model.signals import ConstantSignal
from flexdyn.rigid.serial_dynamics import inverse_dynamics_lagrange, inverse_dynamics_rnea, simulate_serial_rigid

EPS = float(np.finfo(float).eps)


def _prp() -> SerialArm:
    rows = (DHParameters(a=0.1, alpha=0.4, d=0.3, theta_offset=0.2, joint="prismatic"),
            DHParameters(a=0.35, alpha=-1.1, d=0.05, theta_offset=-0.3),
            DHParameters(a=0.08, alpha=0.7, d=0.2, theta_offset=0.5, joint="prismatic"))
    rng = np.random.default_rng(3)
    links = []
    for i, dh in enumerate(rows):
        A = rng.standard_normal((3, 3))
        links.append(SerialLink(name=f"l{i}", dh=dh, body=RigidBodyInertia(
            mass=1.0 + i, center_of_mass=rng.uniform(-0.1, 0.1, 3), inertia=0.01 * (A @ A.T + np.eye(3)))))
    laws = tuple(ConstantSignal(name=f"j{i}", value=0.0) for i in range(3))
    return SerialArm(name="prp", links=tuple(links), joint_laws=laws, gravity=np.array([0.3, -2.0, -9.81]))


def test_prismatic_jacobian_matches_central_differences() -> None:
    arm = _prp()
    rng = np.random.default_rng(5)
    q = rng.uniform(-1, 1, (10, 3))
    tool = np.array([0.05, -0.02, 0.1])
    J = geometric_jacobian(arm.dh, q, tool)
    h = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fp, fm = forward_kinematics(arm.dh, q + e), forward_kinematics(arm.dh, q - e)
        dp = (point_positions(fp, 3, tool) - point_positions(fm, 3, tool)) / (2 * h)
        # truncation h^2/6 |p'''| (reach ~1 m) and round-off ~4 eps/h: both below 1e-9
        assert np.abs(dp - J[:, :3, j]).max() < 1e-9
        dR = (fp[:, 3, :3, :3] - fm[:, 3, :3, :3]) / (2 * h)
        W = dR @ np.swapaxes(forward_kinematics(arm.dh, q)[:, 3, :3, :3], -1, -2)
        assert np.abs(np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=-1) - J[:, 3:, j]).max() < 1e-9
    assert np.all(J[:, 3:, 0] == 0.0) and np.all(J[:, 3:, 2] == 0.0)  # sliding turns nothing


def test_rnea_matches_the_lagrangian_route_on_a_prp_arm() -> None:
    arm = _prp()
    rng = np.random.default_rng(8)
    q, qd, qdd = (rng.uniform(-lim, lim, (25, 3)) for lim in (1.0, 3.0, 10.0))
    tau = inverse_dynamics_rnea(arm, q, qd, qdd)
    lag = inverse_dynamics_lagrange(arm, q, qd, qdd, step=1e-6)
    # the Christoffel symbols by central differences: 9 terms of (h^2/6 + 4 eps/h) |M| |qd|^2 ~ 3e-8
    assert np.abs(tau - lag).max() < 1e-7 * max(1.0, float(np.abs(tau).max()))


ARM = """
[arm]
name = "lift"
move_time = "0.2 s"
end_time = "0.2 s"

[[links]]
name = "column"
a = 0
alpha = 0
d = "0.3 m"
mass = "2 kg"
center_of_mass = [0, 0, "-0.1 m"]
inertia = [1e-2, 1e-2, 1e-3, 0, 0, 0]
[links.joint]
name = "lift"
type = "prismatic"
signal = { kind = "cubic", coefficients = ["0 mm", 0, "0.75 m/s^2", "-2.5 m/s^3"] }
"""


def test_a_serial_file_reads_a_prismatic_joint_with_its_length_law(tmp_path: Path) -> None:
    path = tmp_path / "lift.toml"
    path.write_text(ARM)
    arm = load_serial_arm(path)
    assert arm.dh.is_prismatic.tolist() == [True]
    res = simulate_serial_rigid(arm, n_samples=11)
    t = res.time
    # a vertical lift under gravity: f = m (q'' + g)
    assert np.asarray(res["joint_force:lift"]) == pytest.approx(2.0 * (1.5 - 15.0 * t + 9.81), rel=1e-12)
    assert np.asarray(res["joint_position:lift"]) == pytest.approx(0.75 * t**2 - 2.5 * t**3, abs=1e-15)


def test_bad_joint_types_and_units_are_named(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(ARM.replace('type = "prismatic"', 'type = "helical"'))
    with pytest.raises(ModelError, match="links\\[0\\].joint.type"):
        load_serial_arm(path)
    path.write_text(ARM.replace('signal = { kind = "cubic", coefficients = ["0 mm", 0, "0.75 m/s^2", "-2.5 m/s^3"] }',
                                'law = "polynomial"\ncoefficients = [0, 1]\nangle_unit = "deg"\nduration = "0.2 s"'))
    with pytest.raises(ModelError, match="angle_unit.*prismatic"):
        load_serial_arm(path)
    with pytest.raises(ModelError, match="joint = 'screw' must be one of 'revolute', 'prismatic'"):
        DHParameters(a=0.0, alpha=0.0, joint="screw")


def test_a_chain_joint_names_what_a_prismatic_joint_takes() -> None:
    from flexdyn.nonlinear.spatial.chain import ChainJoint

    law = ConstantSignal(name="q", value=0.0)
    with pytest.raises(ModelError, match="chain joint 'z': a prismatic joint takes a position signal \\(m\\)"):
        ChainJoint(name="z", kind="prismatic", angle=law)
    with pytest.raises(ModelError, match="a revolute or clamp joint takes no position"):
        ChainJoint(name="r", position=law)
    assert ChainJoint(name="free", kind="prismatic").position is None  # a free slider

"""A given initial state from a file in 3D [system] models and serial arms: the model file's
``state_file`` key, the option, the serial arm's start, and the file's checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexdyn
from flexdyn.errors import ModelError
from flexdyn.model.state_file import STATE_COLUMNS_2D, write_state_csv
from flexdyn.nonlinear.serial_arm import build_flexible_model
from flexdyn.nonlinear.spatial.given_state3d import part_states_3d
from flexdyn.nonlinear.spatial.simulate3d import System3D, static_equilibrium

SYSTEM = """
[system]
name = "rod"
dim = 3
gravity = [0, 0, -9.81]
{key}

[materials.steel]
E = "200 GPa"
nu = 0.3
rho = "7850 kg/m^3"

[sections.bar]
type = "rectangle"
height = "20 mm"
width = "10 mm"

[beams.rod]
start = [0, 0, 0]
end = [0.8, 0, 0]
section = "bar"
material = "steel"
n_elements = 4

[joints.root]
kind = "clamp"
b = "rod.start"

[outputs.tip]
at = "rod.end"

[simulation]
t_end = "2 ms"
dt = "0.5 ms"
"""


def _static_state_file(model_path: Path, csv: Path) -> np.ndarray:
    model = flexdyn.load(model_path).description
    system = System3D(model)
    q, _ = static_equilibrium(system)
    v = np.zeros(system.n_tan)
    v[6 * 4 + 2] = 0.05  # the tip moving up at 5 cm/s: a velocity the run must carry
    write_state_csv(csv, part_states_3d(system, q, v))
    return np.asarray(q.x[-1])


def test_the_state_file_key_of_a_3d_system_file_starts_the_run(tmp_path: Path) -> None:
    plain = tmp_path / "plain.toml"
    plain.write_text(SYSTEM.replace("{key}", ""))
    tip0 = _static_state_file(plain, tmp_path / "start.csv")
    keyed = tmp_path / "keyed.toml"
    keyed.write_text(SYSTEM.replace("{key}", 'state_file = "start.csv"'))  # relative to the model file
    by_key = flexdyn.simulate(flexdyn.load(keyed), method="nonlinear", progress=False)
    by_option = flexdyn.simulate(flexdyn.load(plain), method="nonlinear", progress=False,
                                 state_file=str(tmp_path / "start.csv"))
    tip = np.asarray(by_key["point:tip"])
    assert np.array_equal(tip, np.asarray(by_option["point:tip"]))
    assert np.abs(tip[0] - tip0).max() < 1e-15  # %.17g and exp(log(R)) hold the state to round-off
    assert by_key.meta["start"] == "given"
    from flexdyn.nonlinear.spatial.simulate3d import simulate_trajectory

    _, traj = simulate_trajectory(flexdyn.load(plain).description, t_end=5e-4, dt=5e-4,
                                  state_file=str(tmp_path / "start.csv"))
    assert traj.v[0][6 * 4 + 2] == 0.05 and np.count_nonzero(traj.v[0]) == 1  # the file's velocity, exactly


def test_bad_3d_state_files_and_keys_are_named(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    missing.write_text(SYSTEM.replace("{key}", 'state_file = "nowhere.csv"'))
    with pytest.raises(ModelError, match="system.state_file = 'nowhere.csv': no such file"):
        flexdyn.load(missing)
    plain = tmp_path / "plain.toml"
    plain.write_text(SYSTEM.replace("{key}", ""))
    flat = tmp_path / "flat.csv"
    flat.write_text(",".join(STATE_COLUMNS_2D) + "\n")
    with pytest.raises(ModelError, match="header 'part,node,ux,uy,rz,vx,vy,wz' must be exactly "
                                         "'part,node,ux,uy,uz,rx,ry,rz,vx,vy,vz,wx,wy,wz' \\(a 3D model\\)"):
        flexdyn.simulate(flexdyn.load(plain), method="nonlinear", progress=False, state_file=str(flat))
    moved = tmp_path / "moved.csv"
    _static_state_file(plain, moved)
    lines = moved.read_text().splitlines()
    cells = lines[1].split(",")
    cells[2] = "0.01"  # the clamped root moved 1 cm along x
    lines[1] = ",".join(cells)
    moved.write_text("\n".join(lines) + "\n")
    with pytest.raises(ModelError, match="do not close joint 'root'"):
        flexdyn.simulate(flexdyn.load(plain), method="nonlinear", progress=False, state_file=str(moved))
    moving = tmp_path / "moving.csv"
    _static_state_file(plain, moving)
    lines = moving.read_text().splitlines()
    cells = lines[1].split(",")
    cells[8] = "0.01"  # the clamped root moving at 1 cm/s along x (the tip's 5 cm/s is the speed scale)
    lines[1] = ",".join(cells)
    moving.write_text("\n".join(lines) + "\n")
    with pytest.raises(ModelError, match=r"moving.csv.*velocities break joint 'root'.*above 0.001"):
        flexdyn.simulate(flexdyn.load(plain), method="nonlinear", progress=False, state_file=str(moving))


ARM = """
[arm]
name = "two"
move_time = "10 ms"
end_time = "10 ms"

[materials.al]
E = "70 GPa"
nu = 0.33
rho = "2700 kg/m^3"

[sections.box]
type = "hollow_rectangle"
height = "25 mm"
width = "25 mm"
thickness = "1.5 mm"

[[links]]
name = "upper"
a = "0.4 m"
alpha = 0
model = "flexible"
section = "box"
material = "al"
lumped_mass = "0.2 kg"
[links.joint]
name = "shoulder"
signal = { kind = "cubic", coefficients = [0, 0, 3, -200] }

[[links]]
name = "lift"
a = "0.3 m"
alpha = 0
d = "0.1 m"
model = "flexible"
section = "box"
material = "al"
lumped_mass = "0.1 kg"
[links.joint]
name = "z"
type = "prismatic"
signal = { kind = "cubic", coefficients = [0, 0, 0.3, -20] }

[flexible]
elements_per_link = 2
time_step = "1 ms"
{key}
"""


def test_a_serial_arm_starts_from_its_state_file_as_from_its_static_start(tmp_path: Path) -> None:
    static = tmp_path / "static.toml"
    static.write_text(ARM.replace("{key}", 'start = "static"'))
    model = flexdyn.load(static)
    system = System3D(build_flexible_model(model.description, model.flexible))
    q, _ = static_equilibrium(system)
    write_state_csv(tmp_path / "sag.csv", part_states_3d(system, q, np.zeros(system.n_tan)))
    keyed = tmp_path / "keyed.toml"
    keyed.write_text(ARM.replace("{key}", 'state_file = "sag.csv"'))
    a = flexdyn.simulate(model, method="nonlinear", progress=False)
    b = flexdyn.simulate(flexdyn.load(keyed), method="nonlinear", progress=False)
    # the same start up to the file's round trip (%.17g, exp(log(R))): the runs agree to round-off
    assert np.abs(np.asarray(a["point:tip"]) - np.asarray(b["point:tip"])).max() < 1e-12
    assert np.abs(np.asarray(a["joint_force:z"]) - np.asarray(b["joint_force:z"])).max() < 1e-6
    both = tmp_path / "both.toml"
    both.write_text(ARM.replace("{key}", 'start = "static"\nstate_file = "sag.csv"'))
    with pytest.raises(ModelError, match="flexible.state_file: a state file is the start"):
        flexdyn.load(both)

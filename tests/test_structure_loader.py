"""Structure model files: loading with units, every problem reported, FE system built right."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import ModelError
from flexdyn.fem.assembly import assemble_structure
from flexdyn.fem.modal import modal_analysis
from flexdyn.fem.static import solve_static
from flexdyn.model.fields import load_toml
from flexdyn.model.structure_loader import is_mechanism, load_structure, parse_structure

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

CANTILEVER = """
[model]
name = "c"
dimension = {dim}
gravity = {gravity}

[materials.steel]
E = "200 GPa"
nu = 0.3
rho = "7850 kg/m^3"

[sections.tube]
type = "hollow_circle"
outer_radius = "16.7 mm"
inner_radius = "13.3 mm"

[points]
root = {root}
tip = {tip}

[members.arm]
from = "root"
to = "tip"
section = "tube"
material = "steel"
elements = 10

[supports.root]
point = "root"
fix = "clamped"
"""


def _text(dim: int) -> str:
    if dim == 2:
        return CANTILEVER.format(dim=2, gravity="[0, 0]", root="[0, 0]", tip='["661 mm", 0]')
    return CANTILEVER.format(dim=3, gravity="[0, 0, 0]", root="[0, 0, 0]", tip='["661 mm", 0, 0]')


def test_examples_load_and_solve() -> None:
    for name in ("cantilever.toml", "portal_frame.toml"):
        s = load_structure(EXAMPLES / name)
        system = assemble_structure(s)
        res = modal_analysis(system.K, system.M, 4, constraints=system.constraints)
        assert res.n_rigid == 0 and np.all(res.frequencies_hz > 0)
        assert solve_static(system.K, system.loads, system.constraints).residual < 1e-10


@pytest.mark.parametrize("dim", [2, 3])
def test_cantilever_file_gives_closed_form_tip_deflection(tmp_path: Path, dim: int) -> None:
    text = _text(dim) + '\n[loads.tip]\npoint = "tip"\nforce = ' + ('[0, "-50 N"]' if dim == 2 else '[0, 0, "-50 N"]') + "\n"
    path = tmp_path / "c.toml"
    path.write_text(text)
    s = load_structure(path)
    system = assemble_structure(s)
    u = solve_static(system.K, system.loads, system.constraints).u
    I = math.pi * (0.0167**4 - 0.0133**4) / 4
    tip = s.mesh.point_node["tip"] * s.dofs_per_node + (1 if dim == 2 else 2)
    assert u[tip] == pytest.approx(-50 * 0.661**3 / (3 * 200e9 * I), rel=1e-10)


def test_self_weight_of_members_and_masses_gives_total_weight_reaction() -> None:
    s = load_structure(EXAMPLES / "portal_frame.toml")
    system = assemble_structure(s)
    total_mass = sum(m.section.A * m.material.rho * np.linalg.norm(np.subtract(s.points[m.end], s.points[m.start]))
                     for m in s.members) + 300.0
    res = solve_static(system.K, system.loads, system.constraints)
    fz = sum(res.reactions[6 * s.mesh.point_node[p] + 2] for p in ("foot_a", "foot_b"))
    assert fz == pytest.approx(9.80665 * total_mass, rel=1e-10)


def test_every_problem_in_a_file_is_reported_with_its_field(tmp_path: Path) -> None:
    text = """
[model]
dimension = 2
[materials.steel]
E = "200 GPa"
nu = 0.3
rho = "7850 kg/m^3"
[sections.bar]
type = "rectangle"
height = "-10 mm"
width = "10 mm"
[points]
a = [0, 0]
b = ["1 m", "2 kg"]
c = [1, 1]
[members.m1]
from = "a"
to = "bb"
section = "bar"
material = "steal"
elements = 0
[supports.s]
point = "a"
fix = ["ux", "uz"]
[masses.tip]
point = "a"
mass = "-1 kg"
[extra]
x = 1
"""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        load_structure(path)
    msg = str(info.value)
    for expected in (
        "bad.toml: ",
        "extra: unknown key",
        "sections.bar.height = '-10 mm' (-0.01 m) must be positive",
        "points.b[1]: '2 kg' has dimension [mass], expected length",
        "members.m1.to = 'bb' is not defined (did you mean 'b'?)",
        "members.m1.material = 'steal' is not defined (did you mean 'steel'?)",
        "members.m1.elements = 0 must be at least 1",
        "supports.s.fix: unknown DOF(s) ['uz']; allowed in 2D: ux, uy, rz",
        "masses.tip.mass = '-1 kg' (-1 kg) must be non-negative",
    ):
        assert expected in msg, (expected, msg)


def test_structure_level_rules(tmp_path: Path) -> None:
    text = _text(2).replace('tip = ["661 mm", 0]', 'tip = [0, 0]\nlonely = [5, 5]')
    with pytest.raises(ModelError) as info:
        parse_structure(__import__("tomllib").loads(text))
    msg = str(info.value)
    assert "member 'arm': points 'root' and 'tip' coincide (length 0 m)" in msg
    assert "point 'lonely': not an end of any member" in msg


def test_mechanism_files_are_recognised() -> None:
    assert is_mechanism({"bodies": {}, "joints": {}})
    assert not is_mechanism(load_toml(EXAMPLES / "cantilever.toml"))
    with pytest.raises(ModelError, match="describes a mechanism"):
        parse_structure({"mechanism": {}, "bodies": {}})


def test_two_and_three_dimensional_files_agree_in_plane(tmp_path: Path) -> None:
    freqs = []
    for dim in (2, 3):
        path = tmp_path / f"c{dim}.toml"
        path.write_text(_text(dim))
        system = assemble_structure(load_structure(path))
        freqs.append(modal_analysis(system.K, system.M, 8, constraints=system.constraints).frequencies_hz)
    # the tube is axisymmetric: 3D has each planar bending frequency twice (the first three planar
    # modes are bending; axial comes at c/4L = 1.9 kHz), torsion adds its own
    for f in freqs[0][:3]:
        assert np.sum(np.abs(freqs[1] - f) < 1e-8 * f) == 2


def test_offset_mass_weight_and_inertia(tmp_path: Path) -> None:
    # a 10 kg body whose centre of mass sits 0.1 m beyond the tip: root moment m g (L + 0.1)
    text = _text(2).replace("gravity = [0, 0]", 'gravity = [0, "-9.81 m/s^2"]').replace('rho = "7850 kg/m^3"', "rho = 0")
    text += '\n[masses.body]\npoint = "tip"\nmass = "10 kg"\ninertia = "0.02 kg m^2"\noffset = ["100 mm", 0]\n'
    path = tmp_path / "m.toml"
    path.write_text(text)
    s = load_structure(path)
    system = assemble_structure(s)
    res = solve_static(system.K, system.loads, system.constraints)
    assert res.reactions[1] == pytest.approx(10 * 9.81)
    assert res.reactions[2] == pytest.approx(10 * 9.81 * (0.661 + 0.1))
    # rotary inertia about the tip node: J + m r^2
    tip = 3 * s.mesh.point_node["tip"] + 2
    assert system.M[tip, tip] == pytest.approx(0.02 + 10 * 0.1**2)


def test_section_forces_of_a_skew_3d_member_from_the_assembled_system() -> None:
    from flexdyn.model.material import Material
    from flexdyn.model.sections import RectangleSection
    from flexdyn.model.structure import Member, PointLoad, Structure, Support

    d = np.array([1.0, 2.0, 2.0]) / 3.0
    F = 250.0 * np.cross(d, [0.0, 0.0, 1.0]) / np.linalg.norm(np.cross(d, [0.0, 0.0, 1.0]))  # normal to the axis
    L = 1.5
    bar = RectangleSection(name="bar", height=0.04, width=0.02)
    s = Structure(
        name="skew", dim=3, points={"a": (0.0, 0.0, 0.0), "b": tuple(L * d)},
        members=(Member(name="m", start="a", end="b", section=bar, material=Material(name="s", E=2e11, nu=0.3, rho=0.0),
                        elements=5, orientation=(0.2, -0.4, 1.0)),),
        supports=(Support(name="a", point="a", dofs=("ux", "uy", "uz", "rx", "ry", "rz")),),
        loads=(PointLoad(name="F", point="b", force=tuple(F), moment=(0.0, 0.0, 0.0)),), gravity=(0.0, 0.0, 0.0),
    )
    system = assemble_structure(s)
    u = solve_static(system.K, system.loads, system.constraints).u
    f = system.element_section_forces(u)
    root = f[0, :6]
    assert abs(root[0]) < 1e-9 * 250 and abs(root[3]) < 1e-9 * 250 * L       # no axial force, no torque
    assert math.hypot(root[1], root[2]) == pytest.approx(250.0, rel=1e-10)   # |V| = |F|
    assert math.hypot(root[4], root[5]) == pytest.approx(250.0 * L, rel=1e-10)  # |M| = |F| L at the root
    tip = f[-1, 6:]
    assert math.hypot(tip[4], tip[5]) < 1e-8 * 250 * L                       # free end: no moment


def test_directory_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="is a directory"):
        load_toml(tmp_path)
    with pytest.raises(FileNotFoundError):
        load_toml(tmp_path / "none.toml")

"""Sections and materials: properties against hand formulas, and a clear error for each bad input."""

from __future__ import annotations

import math
from typing import Any

import pytest

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.library import parse_materials, parse_sections
from flexdyn.model.material import Material
from flexdyn.model.sections import CircleSection, HollowRectangleSection, ISection, RectangleSection


def _sections(tables: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    c = ProblemCollector()
    out = parse_sections(tables, c)
    return out, c.problems


def _materials(tables: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    c = ProblemCollector()
    out = parse_materials(tables, c)
    return out, c.problems


def test_every_section_type_reads_with_units() -> None:
    tables = {
        "rod": {"type": "circle", "diameter": "20 mm"},
        "tube": {"type": "hollow_circle", "outer_radius": "16.7 mm", "inner_radius": "13.3 mm"},
        "tube_t": {"type": "hollow_circle", "outer_diameter": "33.4 mm", "thickness": "3.4 mm"},
        "bar": {"type": "rectangle", "height": "40 mm", "width": "2 cm"},
        "box": {"type": "hollow_rectangle", "height": "100 mm", "width": "50 mm", "thickness": "4 mm"},
        "ipe": {"type": "i_section", "height": "200 mm", "width": "100 mm", "web_thickness": "5.6 mm",
                "flange_thickness": "8.5 mm"},
        "gen": {"type": "generic", "A": "10 cm^2", "Iy": "100 cm^4", "Iz": "200 cm^4", "J": "50 cm^4",
                "c_y": "5 cm", "c_z": "4 cm"},
    }
    out, problems = _sections(tables)
    assert problems == []
    assert out["rod"].A == pytest.approx(math.pi * 0.01**2)
    ro, ri = 0.0167, 0.0133
    for key in ("tube", "tube_t"):
        assert out[key].A == pytest.approx(math.pi * (ro**2 - ri**2))
        assert out[key].Iz == pytest.approx(math.pi * (ro**4 - ri**4) / 4)
        assert out[key].J == pytest.approx(math.pi * (ro**4 - ri**4) / 2)
    assert out["bar"].Iz == pytest.approx(0.02 * 0.04**3 / 12)
    assert out["bar"].Iy == pytest.approx(0.04 * 0.02**3 / 12)
    assert out["box"].A == pytest.approx(0.1 * 0.05 - 0.092 * 0.042)
    assert out["ipe"].Iz == pytest.approx((0.1 * 0.2**3 - (0.1 - 0.0056) * 0.183**3) / 12)
    assert out["gen"].Iz == pytest.approx(200e-8) and out["gen"].A == pytest.approx(1e-3)
    assert len(out["gen"].points) == 4


def test_rectangle_torsion_constant_tends_to_thin_strip_and_square_values() -> None:
    # Thin strip: J -> a b^3 / 3; square: J = 0.1406 a^4 (Timoshenko & Goodier table)
    strip = RectangleSection(name="strip", height=1.0, width=0.01)
    assert strip.J == pytest.approx(1.0 * 0.01**3 / 3, rel=0.01)
    square = RectangleSection(name="sq", height=1.0, width=1.0)
    assert square.J == pytest.approx(0.1406, rel=0.005)


def test_thin_tube_properties_agree_between_circle_and_bredt() -> None:
    # Bredt for a thin circular tube: J = 4 Am^2 t / perimeter = 2 pi r^3 t
    r, t = 0.1, 0.001
    tube = CircleSection(name="t", outer_radius=r + t / 2, inner_radius=r - t / 2)
    assert tube.J == pytest.approx(2 * math.pi * r**3 * t, rel=1e-4)


@pytest.mark.parametrize(
    "table, message",
    [
        ({"type": "circle", "radius": "-5 mm"}, "sections.s.radius = '-5 mm' (-0.005 m) must be positive"),
        ({"type": "circle", "radius": "5 kg"}, "sections.s.radius: '5 kg' has dimension [mass], expected length"),
        ({"type": "circle"}, "sections.s: missing the size; give 'radius' or 'diameter'"),
        ({"type": "circle", "radius": 1, "diameter": 2}, "give only one of 'radius' or 'diameter'"),
        ({"type": "hollow_circle", "outer_radius": "10 mm", "inner_radius": "12 mm"},
         "section 's' (circle): inner radius 0.012 m must be below the outer radius 0.01 m"),
        ({"type": "hollow_circle", "outer_radius": "10 mm", "thickness": "12 mm"},
         "sections.s.thickness: wall thickness 0.012 m must be below the outer radius 0.01 m"),
        ({"type": "hollow_circle", "outer_radius": "10 mm", "thickness": "0 mm"},
         "sections.s.thickness = '0 mm' (0 m) must be positive"),
        ({"type": "hollow_rectangle", "height": "100 mm", "width": "50 mm", "thickness": "30 mm"},
         "section 's' (hollow rectangle): two webs of 0.03 m must be thinner than the width 0.05 m"),
        ({"type": "i_section", "height": "100 mm", "width": "50 mm", "web_thickness": "60 mm",
          "flange_thickness": "5 mm"},
         "section 's' (I-section): web thickness 0.06 m must be below the flange width 0.05 m"),
        ({"type": "i_section", "height": "10 mm", "width": "50 mm", "web_thickness": "6 mm",
          "flange_thickness": "5 mm"},
         "section 's' (I-section): two flanges of 0.005 m must be thinner than the height 0.01 m"),
        ({"type": "generic", "A": 1e-3, "Iy": 0, "Iz": 1e-6, "J": 1e-6}, "sections.s.Iy = 0 m^4 must be positive"),
        ({"type": "generic", "A": 1e-3, "Iy": 1e-6, "Iz": 1e-6, "J": 1e-6, "c_y": 0.1},
         "sections.s: give both c_y and c_z"),
        ({"type": "tube", "radius": 1}, "sections.s.type = 'tube' must be one of"),
        ({"type": "rectangle", "height": 0.1, "widht": 0.1},
         "sections.s.widht: unknown key; did you mean 'width'?"),
        ({"type": "rectangle", "height": 0.1, "width": "0.1 m^2"}, "sections.s.width: '0.1 m^2' has dimension"),
    ],
)
def test_bad_section_input_gives_a_clear_message(table: dict[str, Any], message: str) -> None:
    out, problems = _sections({"s": table})
    assert "s" not in out
    assert any(message in p for p in problems), problems


@pytest.mark.parametrize(
    "table, message",
    [
        ({"E": "-1 GPa", "nu": 0.3, "rho": 7850}, "materials.m.E = '-1 GPa' (-1e+09 Pa) must be positive"),
        ({"E": "200 GPa", "nu": 0.5, "rho": 7850}, "materials.m.nu = 0.5 must be at most 0.499999"),
        ({"E": "200 GPa", "nu": 0.3, "rho": "-1 kg/m^3"}, "materials.m.rho = '-1 kg/m^3' (-1 kg/m^3) must be non-negative"),
        ({"E": "200 GPa", "nu": 0.3}, "materials.m.rho: missing; expected a quantity in kg/m^3"),
        ({"E": "200 mm", "nu": 0.3, "rho": 1}, "materials.m.E: '200 mm' has dimension [length], expected pressure"),
        ({"E": "200 GPa", "nu": "0.3", "rho": 1}, "materials.m.nu = '0.3': expected a finite number"),
        ({"E": "200 GPa", "nu": 0.3, "rho": 1, "yield": "1 MPa"}, "materials.m.yield: unknown key; did you mean 'yield_stress'?"),
    ],
)
def test_bad_material_input_gives_a_clear_message(table: dict[str, Any], message: str) -> None:
    out, problems = _materials({"m": table})
    assert "m" not in out
    assert any(message in p for p in problems), problems


def test_all_problems_are_collected_at_once() -> None:
    _, problems = _sections({"a": {"type": "circle", "radius": -1}, "b": {"type": "rectangle", "height": 0}})
    assert len(problems) == 3  # a.radius, b.height, b.width missing


def test_material_and_section_objects_validate_directly() -> None:
    assert Material(name="al", E=70e9, nu=0.33, rho=2700).G == pytest.approx(70e9 / 2.66)
    with pytest.raises(ModelError, match=r"material 'x': nu = 0.6 must lie in \(-1, 0.5\)"):
        Material(name="x", E=1.0, nu=0.6, rho=1.0)
    with pytest.raises(ModelError, match=r"section 'h' \(hollow rectangle\): web_thickness = -0.01 m must be positive"):
        HollowRectangleSection(name="h", height=0.1, width=0.1, web_thickness=-0.01, flange_thickness=0.01)
    with pytest.raises(ModelError, match=r"section 'i' \(I-section\): height = nan m must be positive"):
        ISection(name="i", height=math.nan, width=0.1, web_thickness=0.01, flange_thickness=0.01)

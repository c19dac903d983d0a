"""Units at the boundary: conversion to SI and the errors a user sees."""

import math

import pytest

from flexdyn.errors import ModelError
from flexdyn.units import to_si


@pytest.mark.parametrize(
    ("text", "dimension", "expected"),
    [
        ("661 mm", "length", 0.661),
        ("200 GPa", "pressure", 200e9),
        ("300 t", "mass", 300e3),
        ("35 deg", "angle", math.radians(35)),
        ("7850 kg/m^3", "density", 7850.0),
        ("35 mm/s", "velocity", 0.035),
        ("100 N*m", "torque", 100.0),
        ("0.15 m^3", "volume", 0.15),
        ("2 Hz", "frequency", 2.0),
        ("1000 MPa", "pressure", 1e9),
    ],
)
def test_strings_convert_to_si(text: str, dimension: str, expected: float) -> None:
    assert to_si(text, dimension, "f") == pytest.approx(expected, rel=1e-12)


def test_bare_numbers_are_si() -> None:
    assert to_si(3, "length", "f") == 3.0
    assert to_si(2.5e9, "pressure", "f") == 2.5e9


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        ("12 kg", "expected length"),
        ("twelve", "cannot read"),
        (True, "boolean"),
        ([1, 2], "expected a number"),
        (float("nan"), "not finite"),
        ("1e999 m", "not finite"),
        ("x" * 300, "at most 200"),
        ("__import__('os') m", "cannot read"),
    ],
)
def test_bad_values_name_field_and_unit(value: object, fragment: str) -> None:
    with pytest.raises(ModelError) as info:
        to_si(value, "length", "sections.arm.outer_radius")
    message = str(info.value)
    assert "sections.arm.outer_radius" in message
    assert fragment in message

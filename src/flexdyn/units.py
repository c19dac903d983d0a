"""Physical quantities at the boundary: model files and the command line.

Inside flexdyn everything is SI (m, kg, s, N, Pa, rad). A model file may write a bare number,
which is taken in SI, or a string with a unit such as ``"661 mm"``, ``"200 GPa"`` or ``"300 t"``.
pint parses the string with its own tokenizer (never Python's ``eval``) and checks its
dimension; any problem becomes a `ModelError` naming the field, the value and the expected unit.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

from flexdyn.errors import ModelError

# dimension name -> (pint dimensionality string, SI unit shown in messages)
DIMENSIONS: dict[str, tuple[str, str]] = {
    "dimensionless": ("", "1"),
    "length": ("[length]", "m"),
    "area": ("[length] ** 2", "m^2"),
    "volume": ("[length] ** 3", "m^3"),
    "second_moment": ("[length] ** 4", "m^4"),
    "mass": ("[mass]", "kg"),
    "mass_inertia": ("[mass] * [length] ** 2", "kg m^2"),
    "time": ("[time]", "s"),
    "frequency": ("1 / [time]", "Hz"),
    "velocity": ("[length] / [time]", "m/s"),
    "acceleration": ("[length] / [time] ** 2", "m/s^2"),
    "angle": ("", "rad"),
    "angular_velocity": ("1 / [time]", "rad/s"),
    "force": ("[mass] * [length] / [time] ** 2", "N"),
    "torque": ("[mass] * [length] ** 2 / [time] ** 2", "N m"),
    "pressure": ("[mass] / [length] / [time] ** 2", "Pa"),
    "density": ("[mass] / [length] ** 3", "kg/m^3"),
    "stiffness": ("[mass] / [time] ** 2", "N/m"),
    "linear_density": ("[mass] / [length]", "kg/m"),
}


@lru_cache(maxsize=1)
def registry() -> Any:
    """The one pint registry (built lazily: it takes a fraction of a second)."""
    import pint

    return pint.UnitRegistry()


def si_unit(dimension: str) -> str:
    """The SI unit flexdyn uses inside for ``dimension``."""
    return DIMENSIONS[dimension][1]


def to_si(value: Any, dimension: str, field: str) -> float:
    """Convert a model-file value to an SI float.

    Parameters
    ----------
    value
        A number (taken as SI) or a string ``"<number> <unit>"``.
    dimension
        A key of `DIMENSIONS`, e.g. ``"length"``.
    field
        The dotted name of the field, used in error messages (``"sections.arm.outer_radius"``).

    Raises
    ------
    ModelError
        If the value is not a number or a quantity of the right dimension, or is not finite.
    """
    unit = si_unit(dimension)
    if isinstance(value, bool):
        raise ModelError(f"{field}: expected a number or a quantity in {unit}, got the boolean {value!r}")
    if isinstance(value, (int, float)):
        number = float(value)
    elif isinstance(value, str):
        number = _parse_string(value, dimension, field)
    else:
        raise ModelError(
            f"{field}: expected a number (in {unit}) or a string such as \"12 mm\", got {type(value).__name__} {value!r}"
        )
    if not math.isfinite(number):
        raise ModelError(f"{field}: value {value!r} is not finite (unit {unit})")
    return number


def _parse_string(text: str, dimension: str, field: str) -> float:
    unit = si_unit(dimension)
    if len(text) > 200:
        raise ModelError(f"{field}: quantity string is {len(text)} characters long; at most 200 allowed")
    ureg = registry()
    try:
        quantity = ureg.Quantity(text.strip())
    except Exception as exc:  # pint raises many types for malformed input
        raise ModelError(f"{field}: cannot read {text!r} as a quantity in {unit} ({type(exc).__name__})") from None
    if not hasattr(quantity, "to"):
        return float(quantity)
    wanted = DIMENSIONS[dimension][0]
    try:
        if dimension == "angle":
            return float(quantity.to("radian").magnitude)
        if dimension == "angular_velocity":
            return float(quantity.to("radian / second").magnitude)
        if dimension == "frequency":
            return float(quantity.to("hertz").magnitude)
        if wanted == "":
            return float(quantity.to("dimensionless").magnitude)
        return float(quantity.to_base_units().to(_base_unit_expression(dimension)).magnitude)
    except Exception:
        raise ModelError(
            f"{field}: {text!r} has dimension {quantity.dimensionality}, expected {dimension} (unit {unit})"
        ) from None


def _base_unit_expression(dimension: str) -> str:
    return {
        "length": "meter",
        "area": "meter ** 2",
        "volume": "meter ** 3",
        "second_moment": "meter ** 4",
        "mass": "kilogram",
        "mass_inertia": "kilogram * meter ** 2",
        "time": "second",
        "velocity": "meter / second",
        "acceleration": "meter / second ** 2",
        "force": "newton",
        "torque": "newton * meter",
        "pressure": "pascal",
        "density": "kilogram / meter ** 3",
        "stiffness": "newton / meter",
        "linear_density": "kilogram / meter",
    }[dimension]

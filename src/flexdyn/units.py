"""Physical quantities at the boundary: model files and the command line.

Inside flexdyn everything is SI (m, kg, s, N, Pa, rad). A model file may write a bare number,
which is taken in SI, or a string with a unit such as ``"661 mm"``, ``"200 GPa"``, ``"N m^2"``
or ``"3 rad/s^2"``. pint parses the string with its own tokenizer (never Python's ``eval``) and
converts it to the field's SI unit; any unit pint knows is accepted when its dimension fits.

Cycles and radians
------------------
pint treats the radian as a dimensionless unit, so on its own it reads ``"1 Hz"`` as 1 rad/s (a
2 pi error). flexdyn keeps angles apart: every field says whether it measures an angle (rad,
rad/s, rad/s^2: *angular*), counts cycles (Hz: *cycles*) or neither. Written in hertz, an
angular field reads cycles per second (``"1 Hz"`` = 2 pi rad/s, the same as ``"360 deg/s"`` or
``"60 rpm"``); an angle unit written for a cycles field converts at 2 pi rad per cycle
(``"6.283 rad/s"`` = 1 Hz); an angle unit in any other field is an error.

Limits
------
A quantity string has at most `MAX_TEXT` characters, and every power in it is a plain number of
magnitude at most `MAX_POWER` (``"m^2"``, ``"s**-1"``): a nested or huge power such as
``10^(9^9)`` would make pint compute for ever, so it is refused before pint sees it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from flexdyn.errors import ModelError

MAX_TEXT = 200
MAX_POWER = 12


@dataclass(frozen=True, slots=True)
class Dimension:
    """What a field measures: its SI unit (pint syntax), the unit shown in messages and its angle kind.

    ``angle`` is ``"angular"`` (the unit holds one radian), ``"cycles"`` (counts cycles, Hz) or
    ``""`` (no angle).
    """

    name: str
    si: str
    shown: str
    angle: str = ""

    def per_time(self, power: int) -> Dimension:
        """This dimension divided by s^power (a signal's rate, acceleration, a polynomial coefficient)."""
        if power == 0:
            return self
        if self.si == "dimensionless":
            return Dimension(f"{self.name}/s^{power}", f"second ** -{power}", f"1/s^{power}" if power > 1 else "1/s")
        shown = f"{self.shown}/s^{power}" if power > 1 else f"{self.shown}/s"
        return Dimension(f"{self.name}/s^{power}", f"({self.si}) / second ** {power}", shown, self.angle)


_DIMENSIONS = (
    Dimension("dimensionless", "dimensionless", "1"),
    Dimension("length", "meter", "m"),
    Dimension("area", "meter ** 2", "m^2"),
    Dimension("volume", "meter ** 3", "m^3"),
    Dimension("second_moment", "meter ** 4", "m^4"),
    Dimension("mass", "kilogram", "kg"),
    Dimension("mass_inertia", "kilogram * meter ** 2", "kg m^2"),
    Dimension("mass_moment_per_length", "kilogram * meter", "kg m"),
    Dimension("time", "second", "s"),
    Dimension("frequency", "hertz", "Hz", "cycles"),
    Dimension("per_time", "1 / second", "1/s"),
    Dimension("velocity", "meter / second", "m/s"),
    Dimension("acceleration", "meter / second ** 2", "m/s^2"),
    Dimension("angle", "radian", "rad", "angular"),
    Dimension("angular_velocity", "radian / second", "rad/s", "angular"),
    Dimension("angular_acceleration", "radian / second ** 2", "rad/s^2", "angular"),
    Dimension("force", "newton", "N"),
    Dimension("torque", "newton * meter", "N m"),
    Dimension("bending_stiffness", "newton * meter ** 2", "N m^2"),
    Dimension("pressure", "pascal", "Pa"),
    Dimension("density", "kilogram / meter ** 3", "kg/m^3"),
    Dimension("stiffness", "newton / meter", "N/m"),
    Dimension("damping", "newton * second / meter", "N s/m"),
    Dimension("linear_density", "kilogram / meter", "kg/m"),
)
DIMENSIONS: dict[str, Dimension] = {d.name: d for d in _DIMENSIONS}
"""Every named dimension a model field may have."""

_POWER = re.compile(r"(\*\*|\^)\s*")
_PLAIN_POWER = re.compile(r"(\(\s*)?[-+]?\s*(\d+\.?\d*|\.\d+)(\s*\))?")


@lru_cache(maxsize=1)
def registry() -> Any:
    """The one pint registry, built lazily. Its parsed definitions are kept in the user's cache
    folder (pint's ``cache_folder=":auto:"``, keyed by the definitions' hash): 0.04 s instead of
    0.24 s a process, every model load; where that folder cannot be used, it is built as before."""
    import pint

    try:
        return pint.UnitRegistry(cache_folder=":auto:")
    except Exception:  # noqa: BLE001 - the cache is only a shortcut: any failure of it builds afresh
        return pint.UnitRegistry()


def dimension(dim: str | Dimension) -> Dimension:
    """The `Dimension` named ``dim`` (or ``dim`` itself)."""
    return dim if isinstance(dim, Dimension) else DIMENSIONS[dim]


def si_unit(dim: str | Dimension) -> str:
    """The SI unit flexdyn uses inside for ``dim``, as shown in messages."""
    return dimension(dim).shown


def to_si(value: Any, dim: str | Dimension, field: str) -> float:
    """Convert a model-file value to an SI float.

    Parameters
    ----------
    value
        A number (taken as SI) or a string ``"<number> <unit>"``.
    dim
        A key of `DIMENSIONS` (e.g. ``"length"``) or a `Dimension`.
    field
        The dotted name of the field, used in error messages (``"sections.arm.outer_radius"``).

    Raises
    ------
    ModelError
        If the value is not a number or a quantity of the right dimension, or is not finite.
    """
    d = dimension(dim)
    if isinstance(value, bool):
        raise ModelError(f"{field}: expected a number or a quantity in {d.shown}, got the boolean {value!r}")
    if isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
    elif isinstance(value, str):
        number = _parse_string(value, d, field)
    else:
        raise ModelError(
            f"{field}: expected a number (in {d.shown}) or a string such as \"12 mm\", got {type(value).__name__} {value!r}"
        )
    if not math.isfinite(number):
        raise ModelError(f"{field}: value {value!r} is not finite (unit {d.shown})")
    return number


def check_quantity_text(text: str, field: str) -> None:
    """Refuse a quantity string pint could spend unbounded time on (too long, nested or huge powers)."""
    if len(text) > MAX_TEXT:
        raise ModelError(f"{field}: quantity string is {len(text)} characters long; at most {MAX_TEXT} allowed")
    for match in _POWER.finditer(text):
        plain = _PLAIN_POWER.match(text, match.end())
        rest = text[plain.end():].lstrip() if plain else ""
        if plain is None or rest.startswith(("**", "^")) or abs(float(plain.group(2))) > MAX_POWER:
            raise ModelError(
                f"{field}: {text!r}: every power in a unit must be a plain number of magnitude at most {MAX_POWER} "
                f"(at position {match.start()})"
            )


def _parse_string(text: str, d: Dimension, field: str) -> float:
    check_quantity_text(text, field)
    ureg = registry()
    try:
        quantity = ureg.Quantity(text.strip())
    except Exception as exc:  # pint raises many types for malformed input
        raise ModelError(f"{field}: cannot read {text!r} as a quantity in {d.shown} ({type(exc).__name__})") from None
    if not hasattr(quantity, "to"):
        try:
            return float(quantity)
        except (TypeError, ValueError, OverflowError):
            raise ModelError(f"{field}: cannot read {text!r} as a quantity in {d.shown}") from None
    try:
        magnitude = float(quantity.to(d.si).magnitude)
    except Exception:
        raise ModelError(
            f"{field}: {text!r} has dimension {quantity.dimensionality}, expected {d.name} (unit {d.shown})"
        ) from None
    return magnitude * _angle_factor(quantity, text, d, field)


def _angle_factor(quantity: Any, text: str, d: Dimension, field: str) -> float:
    """Factor between pint's conversion (radian = 1) and the field's angle kind (see the module docstring)."""
    radians = quantity.to_root_units().units._units.get("radian", 0)
    hertz = sum(power for name, power in quantity.units._units.items() if name.endswith("hertz"))
    if d.angle == "angular":
        if radians == 0 and hertz:
            return float((2.0 * math.pi) ** hertz)  # hertz counts cycles of 2 pi rad
        if radians in (0, 1):
            return 1.0
    elif d.angle == "cycles":
        if radians == 0:
            return 1.0
        if radians == 1:
            return 1.0 / (2.0 * math.pi)  # rad/s -> cycles/s
    elif radians == 0:
        return 1.0
    raise ModelError(
        f"{field}: {text!r} holds an angle unit to the power {radians}; expected {d.name} in {d.shown}"
        + (" (angles and cycles are kept apart: write the angle in rad or deg only where one belongs)" if d.angle == "" else "")
    )

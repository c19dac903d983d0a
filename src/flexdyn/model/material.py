"""Linear elastic, isotropic materials."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from flexdyn.errors import ModelError


@dataclass(frozen=True, slots=True, kw_only=True)
class Material:
    """A linear elastic isotropic material.

    Parameters
    ----------
    name
        Name used in messages.
    E
        Young's modulus, Pa.
    nu
        Poisson's ratio, 1. Must lie in (-1, 0.5).
    rho
        Density, kg/m^3.
    yield_stress
        Optional yield stress, Pa, used to report utilisation.
    """

    name: str
    E: float
    nu: float
    rho: float
    yield_stress: float | None = None
    G: float = field(init=False)

    def __post_init__(self) -> None:
        problems = []
        if not (math.isfinite(self.E) and self.E > 0):
            problems.append(f"material '{self.name}': E = {self.E!r} Pa must be positive")
        if not (math.isfinite(self.nu) and -1.0 < self.nu < 0.5):
            problems.append(f"material '{self.name}': nu = {self.nu!r} must lie in (-1, 0.5)")
        if not (math.isfinite(self.rho) and self.rho >= 0):
            problems.append(f"material '{self.name}': rho = {self.rho!r} kg/m^3 must be non-negative")
        if self.yield_stress is not None and not (math.isfinite(self.yield_stress) and self.yield_stress > 0):
            problems.append(f"material '{self.name}': yield_stress = {self.yield_stress!r} Pa must be positive")
        if problems:
            raise ModelError(problems)
        object.__setattr__(self, "G", self.E / (2.0 * (1.0 + self.nu)))


STEEL = Material(name="steel", E=206e9, nu=0.3, rho=7850.0)

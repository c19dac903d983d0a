"""One damping specification for the flexible methods on a mechanism (issue 12).

Three parts, each optional, that add up:

* ``modal_ratio`` zeta_0 (1): every mode's damping ratio;
* Rayleigh ``rayleigh_alpha`` (1/s) and ``rayleigh_beta`` (s): ``C = alpha M + beta K``, i.e. a
  mode at ``omega_i`` gets ``zeta_i = alpha / (2 omega_i) + beta omega_i / 2``;
* ``cylinder`` (N s/m): a viscous dashpot in parallel with each flexible cylinder's oil column
  (``cylinders`` per cylinder name, replacing ``cylinder`` for that one).

Where it comes from: a mechanism file's ``[damping]`` table (docs/model-format.md) sets the
model's; a method's options (`flexdyn.ked.options.KedOptions`,
`flexdyn.nonlinear.options.NonlinearOptions`) replace any part they give (`overridden`).
How each method applies it: KED (`flexdyn.ked.simulate`) exactly per mode for the modal ratio
and Rayleigh; the cylinders' dashpots are not proportional, and the modal solver keeps their
diagonal modal projection and reports the largest off-diagonal term; the nonlinear method
(`flexdyn.nonlinear.method`) applies Rayleigh and the dashpots exactly and the modal ratio as
stiffness-proportional damping matched at the first mode at the start.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError

FloatArray = NDArray[np.float64]

__all__ = ["Damping", "NO_DAMPING"]


def _ok(value: float) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value >= 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Damping:
    """Damping of a mechanism's elastic motion (see the module docstring for the parts)."""

    modal_ratio: float = 0.0
    rayleigh_alpha: float = 0.0
    rayleigh_beta: float = 0.0
    cylinder: float = 0.0
    cylinders: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        problems = []
        if not (_ok(self.modal_ratio) and self.modal_ratio < 1.0):
            problems.append(f"damping: modal_ratio = {self.modal_ratio!r} must lie in [0, 1) (under-critical)")
        for key, unit in (("rayleigh_alpha", "1/s"), ("rayleigh_beta", "s"), ("cylinder", "N s/m")):
            if not _ok(getattr(self, key)):
                problems.append(f"damping: {key} = {getattr(self, key)!r} {unit} must be a non-negative number")
        for name, c in self.cylinders.items():
            if not _ok(c):
                problems.append(f"damping: cylinders.{name} = {c!r} N s/m must be a non-negative number")
        if problems:
            raise ModelError(problems)

    @property
    def rayleigh(self) -> bool:
        return self.rayleigh_alpha > 0 or self.rayleigh_beta > 0

    @property
    def any(self) -> bool:
        return self.modal_ratio > 0 or self.rayleigh or self.cylinder > 0 or any(c > 0 for c in self.cylinders.values())

    def cylinder_damping(self, name: str) -> float:
        """Dashpot of cylinder ``name``, N s/m."""
        return float(self.cylinders.get(name, self.cylinder))

    def modal_ratios(self, omega: ArrayLike) -> FloatArray:
        """``zeta_0 + alpha / (2 omega) + beta omega / 2`` per mode (``omega`` rad/s, > 0)."""
        w = np.asarray(omega, dtype=float)
        with np.errstate(divide="ignore"):
            alpha_part = np.where(w > 0, self.rayleigh_alpha / (2.0 * np.where(w > 0, w, 1.0)), np.inf if self.rayleigh_alpha > 0 else 0.0)
        return np.asarray(self.modal_ratio + alpha_part + 0.5 * self.rayleigh_beta * w)

    def overridden(self, *, modal_ratio: float | None = None, rayleigh_alpha: float | None = None,
                   rayleigh_beta: float | None = None, cylinder: float | None = None) -> Damping:
        """This specification with the parts a method's options give (None: keep the model's); a
        given ``cylinder`` value applies to every cylinder."""
        changes: dict[str, object] = {k: v for k, v in (("modal_ratio", modal_ratio), ("rayleigh_alpha", rayleigh_alpha),
                                                        ("rayleigh_beta", rayleigh_beta), ("cylinder", cylinder)) if v is not None}
        if cylinder is not None:
            changes["cylinders"] = {}
        return replace(self, **changes) if changes else self  # type: ignore[arg-type]

    def overridden_by(self, options: object) -> Damping:
        """`overridden` by a method's options (`KedOptions`, `NonlinearOptions`): their
        ``damping_ratio``, ``rayleigh_alpha``, ``rayleigh_beta`` and ``cylinder_damping``."""
        return self.overridden(modal_ratio=getattr(options, "damping_ratio", None),
                               rayleigh_alpha=getattr(options, "rayleigh_alpha", None),
                               rayleigh_beta=getattr(options, "rayleigh_beta", None),
                               cylinder=getattr(options, "cylinder_damping", None))


#: no damping (the default of a mechanism)
NO_DAMPING = Damping()

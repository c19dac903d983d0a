"""The registry behind ``flexdyn validate``.

A validation case is a function returning a list of `Check`. Cases live in the modules
``flexdyn.validation.cases_*`` and register themselves with `@case`; `all_cases` imports every
such module, so adding a module is all it takes to add cases.
"""

from __future__ import annotations

import importlib
import math
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass

import flexdyn.validation as _pkg


@dataclass(frozen=True, slots=True, kw_only=True)
class Check:
    """One compared quantity.

    The relative error is ``|computed - reference| / max(|reference|, scale)``; ``scale`` lets a
    quantity whose reference is zero be judged against a meaningful magnitude (state it in the
    quantity's name or the case's docstring).
    """

    case: str
    quantity: str
    computed: float
    reference: float
    tolerance: float
    scale: float = 0.0

    @property
    def rel_error(self) -> float:
        denominator = max(abs(self.reference), self.scale)
        if denominator == 0.0:
            return abs(self.computed - self.reference)
        return abs(self.computed - self.reference) / denominator

    @property
    def passed(self) -> bool:
        return bool(math.isfinite(self.computed) and self.rel_error <= self.tolerance)

    def as_dict(self) -> dict[str, object]:
        """Plain Python values (cases may compute with numpy scalars), ready for JSON; a
        non-finite number becomes ``None``."""

        def number(value: float) -> float | None:
            f = float(value)
            return f if math.isfinite(f) else None

        return {
            "case": str(self.case),
            "quantity": str(self.quantity),
            "computed": number(self.computed),
            "reference": number(self.reference),
            "rel_error": number(self.rel_error),
            "tolerance": number(self.tolerance),
            "passed": bool(self.passed),
        }


CaseFunction = Callable[[], list[Check]]
_CASES: dict[str, CaseFunction] = {}


def case(name: str) -> Callable[[CaseFunction], CaseFunction]:
    """Register a validation case under ``name``."""

    def register(func: CaseFunction) -> CaseFunction:
        if name in _CASES and _CASES[name] is not func:
            raise ValueError(f"validation case '{name}' registered twice")
        _CASES[name] = func
        return func

    return register


def all_cases() -> dict[str, CaseFunction]:
    """Every registered case, after importing all ``flexdyn.validation.cases_*`` modules."""
    for info in pkgutil.iter_modules(_pkg.__path__):
        if info.name.startswith("cases_"):
            importlib.import_module(f"flexdyn.validation.{info.name}")
    return dict(sorted(_CASES.items()))

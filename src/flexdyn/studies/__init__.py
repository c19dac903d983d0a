"""The seed case studies and public benchmarks, as data plus thin drivers.

Each study module defines ``STUDY_NAME`` (its command-line name) and
``run_study(out_dir, *, quick=False) -> dict`` returning its summary.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import ModuleType


def discover_studies() -> dict[str, ModuleType]:
    """Map each study's command-line name to its module."""
    found: dict[str, ModuleType] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        name = getattr(module, "STUDY_NAME", None)
        if isinstance(name, str) and callable(getattr(module, "run_study", None)):
            found[name] = module
    return found

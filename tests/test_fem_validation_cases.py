"""The FE validation cases run fast and pass (each check compares against a closed form)."""

from __future__ import annotations

import time

import pytest

from flexdyn.validation.registry import all_cases

FEM_CASES = ("cantilever-2d", "cantilever-3d", "cantilever-tip-mass", "cantilever-static", "free-free-rigid-modes",
             "hydraulic-stiffness")


@pytest.mark.parametrize("name", FEM_CASES)
def test_case_passes_quickly(name: str) -> None:
    cases = all_cases()
    start = time.perf_counter()
    checks = cases[name]()
    assert time.perf_counter() - start < 5.0
    assert checks and all(c.case == name for c in checks)
    failed = [c.as_dict() for c in checks if not c.passed]
    assert not failed, failed
    # every tolerance is below 1e-3: the cases are sharp enough to catch a wrong matrix entry
    assert max(c.tolerance for c in checks) < 1e-3

"""``flexdyn validate``: the table, the JSON list and the exit code."""

import json

import numpy as np
import pytest

from flexdyn.cli.main import main
from flexdyn.validation import registry
from flexdyn.validation.registry import Check


def test_json_has_the_issue_keys_and_plain_values(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["validate", "--json", "--case", "hydraulic-stiffness", "--case", "ked-sdof-step"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows and {r["case"] for r in rows} == {"hydraulic-stiffness", "ked-sdof-step"}
    for row in rows:
        assert set(row) == {"case", "quantity", "computed", "reference", "rel_error", "tolerance", "passed"}
        assert row["passed"] is True


def test_numpy_values_serialise() -> None:
    check = Check(case="c", quantity="q", computed=np.float64(1.0), reference=np.float64(1.0), tolerance=1e-9)
    row = check.as_dict()
    assert row["passed"] is True and isinstance(row["computed"], float)
    json.dumps(row)


def test_a_failing_case_makes_the_exit_code_non_zero(monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    def broken() -> list[Check]:
        return [Check(case="broken", quantity="x", computed=2.0, reference=1.0, tolerance=0.1)]

    monkeypatch.setitem(registry._CASES, "broken", broken)
    assert main(["validate", "--case", "broken"]) == 1
    out = capsys.readouterr().out
    assert "NO" in out and "0 passed, 1 failed" in out


def test_unknown_case_is_named(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["validate", "--case", "no-such-case"]) == 2
    assert "no-such-case" in capsys.readouterr().err


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_computed_fails(value: float) -> None:
    assert not Check(case="c", quantity="q", computed=value, reference=1.0, tolerance=1.0).passed

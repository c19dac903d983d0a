"""TableReader: quantities with units, rules, unknown keys, TOML syntax errors."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.fields import TableReader, load_toml


def test_quantities_convert_to_si_and_rules_are_reported_with_path_value_unit() -> None:
    c = ProblemCollector()
    r = TableReader({"L": "661 mm", "E": "-200 GPa", "n": 0, "kind": "tubee", "m": "3 kg"}, "members.arm", c)
    assert r.quantity("L", "length", positive=True) == pytest.approx(0.661)
    assert math.isnan(r.quantity("E", "pressure", positive=True))
    assert r.integer("n", min=1) is None
    assert r.string("kind", ("tube", "bar")) is None
    assert math.isnan(r.quantity("m", "length"))
    assert math.isnan(r.quantity("missing", "force"))
    assert r.quantity("optional", "force", default=2.0) == 2.0
    text = "\n".join(c.problems)
    assert "members.arm.E = '-200 GPa' (-2e+11 Pa) must be positive" in text
    assert "members.arm.n = 0 must be at least 1" in text
    assert "members.arm.kind = 'tubee' must be one of 'tube', 'bar' (did you mean 'tube'?)" in text
    assert "members.arm.m" in text and "expected length" in text
    assert "members.arm.missing: missing; expected a quantity in N" in text
    assert len(c.problems) == 5


def test_unknown_keys_suggest_the_closest_known_key() -> None:
    c = ProblemCollector()
    r = TableReader({"outer_radus": "1 mm", "height": 1.0}, "sections.s", c)
    r.optional_quantity("outer_radius", "length")
    r.quantity("height", "length")
    assert r.unknown_keys() == ["outer_radus"]
    assert "sections.s.outer_radus: unknown key; did you mean 'outer_radius'?" in c.problems[0]


def test_vectors_names_and_booleans() -> None:
    c = ProblemCollector()
    r = TableReader({"at": [0, "250 mm"], "bad": [1, 2, 3, 4], "to": ["a", "b"], "flag": "yes"}, "points", c)
    assert r.vector("at", "length") == [0.0, 0.25]
    assert r.vector("bad", "length") is None
    assert r.names("to", known=["a"]) == ["a", "b"]
    assert r.boolean("flag", default=False) is False
    text = "\n".join(c.problems)
    assert "points.bad" in text and "expected a list of 2 or 3 quantities in m" in text
    assert "points.to = 'b' is not defined" in text
    assert "points.flag = 'yes': expected true or false" in text


def test_toml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('[materials.steel]\nE = "200 GPa"\nnu = = 0.3\n')
    with pytest.raises(ModelError, match=r"bad\.toml: TOML syntax error: .*line 3"):
        load_toml(path)


def test_not_a_table_is_reported() -> None:
    c = ProblemCollector()
    TableReader([1, 2], "sections.x", c)
    assert c.problems == ["sections.x: expected a table, got list [1, 2]"]

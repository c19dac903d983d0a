"""Property tests of the mechanism loader against malformed and hostile model files.

Whatever a file holds, loading gives either a complete `Mechanism` or one `ModelError` listing
clear problems: never another exception (a traceback), never a partial result. A mechanism
that loads can be simulated, and the simulation fails, if at all, with a `KinematicsError`.

Values are drawn from TOML's domain: 64-bit integers, floats including nan and inf, strings,
booleans, arrays and tables.
"""

from __future__ import annotations

import copy
import os
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexdyn.errors import KinematicsError, ModelError
from flexdyn.model.mechanism import Mechanism
from flexdyn.model.mechanism_loader import load_mechanism, mechanism_from_dict
from flexdyn.rigid.simulate import simulate_rigid
from flexdyn.validation.cases_mechanism import BOOM_L0, boom_dict, fourbar_dict, rotating_guide_dict, slider_crank_dict

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

BASES = [
    fourbar_dict(t_end=0.1, dt=0.05),
    slider_crank_dict(t_end=0.1, dt=0.05, with_force=True),
    boom_dict({"lift": {"kind": "sine_ramp", "start": BOOM_L0, "delta": 0.2, "duration": 0.1}}, t_end=0.1, dt=0.05),
    boom_dict(None, t_end=0.1, dt=0.05),
    rotating_guide_dict(t_end=0.1, dt=0.05),
]

INT64 = st.integers(min_value=-(2**63), max_value=2**63 - 1)
HOSTILE_TEXT = st.sampled_from([
    "", " ", "ground", "A", "B", "C", "P", "lift", "c1", "rigid", "member", "pin", "slider", "sine_ramp",
    "table", "expression", "-5 mm", "1e999 mm", "5 kg", "nan m", "inf", "3 furlongs", "10 GPa", "0 s",
    "t^t^t^t^t^t", "(((((((((t", "exp(exp(exp(t)))", "__import__('os').system('true')", "1/0",
    "sin(" * 30 + "t" + ")" * 30, "x" * 5000, "\x00", "é", "300 t",
])
SCALARS = st.one_of(
    st.booleans(),
    INT64,
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e308, -1e308, 1e-320, 2**63 - 1]),
    HOSTILE_TEXT,
    st.text(max_size=20),
)
VALUES = st.recursive(
    SCALARS,
    lambda children: st.one_of(st.lists(children, max_size=4), st.dictionaries(st.text(max_size=8), children, max_size=3)),
    max_leaves=8,
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _mutate(data: dict, path: tuple, op: str, value: Any, key: str) -> dict:
    data = copy.deepcopy(data)
    if not path:
        return data if op != "replace" else ({"mechanism": value} if op == "replace" else data)
    parent = data
    for step in path[:-1]:
        parent = parent[step]
    last = path[-1]
    if op == "delete":
        del parent[last]
    elif op == "replace":
        parent[last] = value
    elif op == "add" and isinstance(parent[last], dict):
        parent[last][key] = value
    elif op == "add" and isinstance(parent[last], list):
        parent[last].append(value)
    else:
        parent[last] = value
    return data


def _check_outcome(data: Any) -> Mechanism | None:
    try:
        mech = mechanism_from_dict(data, source="fuzz.toml")
    except ModelError as exc:
        assert exc.problems, "a ModelError must carry at least one problem"
        for problem in exc.problems:
            assert isinstance(problem, str) and problem.strip()
            assert "Traceback" not in problem
        return None
    assert isinstance(mech, Mechanism)
    assert mech.cases and mech.bodies  # complete: every case and body was built
    return mech


def _simulate_every_case(mech: Mechanism) -> None:
    for name, case in mech.cases.items():
        if len(case.times()) > 400:
            continue
        try:
            simulate_rigid(mech, name)
        except KinematicsError as exc:
            assert str(exc)


@pytest.mark.parametrize("index", range(len(BASES)))
def test_bases_load_and_run(index):
    mech = _check_outcome(BASES[index])
    assert mech is not None
    _simulate_every_case(mech)


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_models_fail_cleanly(data):
    base = data.draw(st.sampled_from(BASES))
    paths = _paths(base)
    path = data.draw(st.sampled_from(paths))
    op = data.draw(st.sampled_from(["delete", "replace", "replace", "add"]))
    value = data.draw(VALUES)
    key = data.draw(st.sampled_from(["extra", "points", "mass", "kind", "bodies", "drive", "locked", "typo"]))
    mutated = _mutate(base, path, op, value, key)
    mech = _check_outcome(mutated)
    if mech is not None:
        _simulate_every_case(mech)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_several_mutations_at_once(data):
    mutated = copy.deepcopy(data.draw(st.sampled_from(BASES)))
    for _ in range(data.draw(st.integers(2, 5))):
        paths = _paths(mutated)
        path = data.draw(st.sampled_from(paths))
        mutated = _mutate(mutated, path, data.draw(st.sampled_from(["delete", "replace"])), data.draw(SCALARS), "x")
    _check_outcome(mutated)


@settings(max_examples=40, deadline=None)
@given(VALUES)
def test_any_top_level_value(value):
    _check_outcome(value)
    _check_outcome({"mechanism": value, "points": value, "bodies": value, "cases": value})


def test_deeply_nested_values_are_refused():
    deep: Any = 1.0
    for _ in range(5000):
        deep = [deep]
    data = copy.deepcopy(BASES[0])
    data["points"]["A"] = deep
    assert _check_outcome(data) is None


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_corrupted_toml_text(data):
    text = (EXAMPLES / "fourbar.toml").read_text()
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text) - 1))
        replacement = data.draw(st.sampled_from(["", "=", "[", "]", '"', "\n", "x", "-", "1e999", "{", "#"]))
        text = text[:i] + replacement + text[i + 1:]
    fd, name = tempfile.mkstemp(suffix=".toml")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
        try:
            mech = load_mechanism(name)
        except ModelError as exc:
            assert exc.problems
            return
        assert isinstance(mech, Mechanism)
    finally:
        os.unlink(name)


def test_forging_example_text_round_trip():
    data = tomllib.loads((EXAMPLES / "forging_dds.toml").read_text())
    mech = _check_outcome(data)
    assert mech is not None and set(mech.cases) == {"lifting", "leaning"}

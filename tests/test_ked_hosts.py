"""A self-check level computes its attachments' host DOFs only (`KedRun.hosts`) and makes the full
fields again on first use (`ElasticFields`): the same numbers as a full run.

The host columns come from the same modal samples as the full run's, projected on fewer rows of
the modes (BLAS may then sum the 45 products of each entry in another order: ~1e-15 of the
peak), and each piece starts from the solver's last full state instead of the last output row
(the same sample, computed as a matrix-vector instead of a matrix-matrix product). Tolerance:
1e-10 of the peak displacement, the compiled loop's own against the per-segment path
(tests/test_ked_modal_run.py); a wrong row, column or continuation moves them by 1e-3 or more.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from flexdyn.errors import ModelError, SolverError
from flexdyn.ked.integrate import integrate
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import point_deviations, run_ked, run_ked_checked, to_result
from flexdyn.ked.system import ConstantSystem, SegmentMatrices
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.validation.cases_ked_mechanisms import load_example

REL = 1e-10
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def fourbar():  # type: ignore[no-untyped-def]
    mech, case = load_example("flexible_fourbar", t_end=0.2)
    return mech, case, solve_rigid_motion(mech, case.name)


@pytest.fixture(scope="module")
def lift():  # type: ignore[no-untyped-def]
    # a boom lifted by a sine ramp that stops with an acceleration step at 3 s: the jump makes
    # pieces (`_run`), each continued from the one before's `end`; gravity gives it a sag
    mech = load_mechanism(EXAMPLES / "hydraulic_boom.toml")
    case = mech.case("lifting")
    return mech, case, solve_rigid_motion(mech, case.name)


def _checked_and_full(mech: Any, case: Any, rigid: Any, **options: Any) -> tuple[Any, Any]:
    o = KedOptions(reactions=False, n_segments=40, check="warn", **options)
    with warnings.catch_warnings():  # the self-check may warn at 40 segments: not what is tested
        warnings.simplefilter("ignore", RuntimeWarning)
        checked = run_ked_checked(mech, case.name, o, rigid=rigid)
    full = run_ked(mech, case.name, o, rigid=rigid)
    return checked, full


def _close(a: np.ndarray, b: np.ndarray, name: str) -> None:
    # exact where the reference is zero (no sag under gravity: the four-bar lies in the plane)
    assert float(np.max(np.abs(a - b))) <= REL * float(np.max(np.abs(b))), name


@pytest.mark.parametrize("options", [
    {},
    {"initial_state": "undeformed"},
    {"damping_ratio": 0.05, "initial_state": "undeformed"},
    {"frame": "global"},
    {"solver": "newmark"},  # the per-segment path of the template, sliced
])
def test_hosts_give_the_full_runs_points(fourbar, options: dict[str, Any]) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid = fourbar
    checked, full = _checked_and_full(mech, case, rigid, **options)
    assert checked.hosts and not checked.elastic.made  # the levels computed their host DOFs only
    assert len(checked.host_rows) < checked.structure.n_dof
    for field in ("z", "z_static"):
        a, b = point_deviations(checked, field), point_deviations(full, field)
        for p in b:
            _close(a[p], b[p], f"{field} {p}")
    # the state a following integration starts from: the full run's last row
    assert checked.end is not None
    _close(checked.end[0], full.elastic["z"][-1], "end z")
    _close(checked.end[1], full.elastic["zdot"][-1], "end zdot")


def test_full_fields_are_made_on_first_use(fourbar) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid = fourbar
    checked, full = _checked_and_full(mech, case, rigid)
    z = checked.elastic["z"]  # the run again, every DOF and the rates
    assert checked.elastic.made
    for name in ("z", "zdot", "zddot", "z_static"):
        np.testing.assert_array_equal(checked.elastic[name], full.elastic[name])
    assert checked.elastic["z"] is z  # made once
    np.testing.assert_array_equal(checked.z, full.z)


def test_a_lift_in_pieces_and_its_result(lift) -> None:  # type: ignore[no-untyped-def]
    mech, case, rigid = lift
    checked, full = _checked_and_full(mech, case, rigid)
    assert len(checked.options["acceleration_jumps_s"]) >= 1  # more than one piece
    a, b = to_result(checked, fields=False), to_result(full, fields=False)
    for name in b.signals:
        _close(a[name], b[name], name)
    assert not checked.elastic.made  # the result needed the hosts and the end state only
    assert b.end_state
    for part, state in b.end_state.items():
        _close(a.end_state[part].displacement, state.displacement, f"end displacement {part}")
        _close(a.end_state[part].velocity, state.velocity, f"end velocity {part}")


def test_integrate_rows() -> None:
    M = np.diag([1.0, 2.0, 3.0])
    K = np.array([[4.0, -1.0, 0.0], [-1.0, 5.0, -2.0], [0.0, -2.0, 6.0]])
    P = np.array([1.0, 0.5, -0.25])
    t = np.linspace(0.0, 2.0, 9)
    t_eval = np.linspace(0.0, 2.0, 41)
    for solver in ("modal", "newmark"):
        whole = integrate(ConstantSystem(M=M, K=K, load=P), t, "undeformed", solver=solver, t_eval=t_eval)
        part = integrate(ConstantSystem(M=M, K=K, load=P), t, "undeformed", solver=solver, t_eval=t_eval, rows=[0, 2])
        np.testing.assert_allclose(part.z, whole.z[:, [0, 2]], rtol=0, atol=REL * np.max(np.abs(whole.z)))
        assert part.zdot.shape == (len(t_eval), 0) and part.n_dof == 3
        np.testing.assert_allclose(part.end[0], whole.z[-1], rtol=0, atol=REL * np.max(np.abs(whole.z)))
        np.testing.assert_allclose(part.end[1], whole.zdot[-1], rtol=0, atol=REL * np.max(np.abs(whole.zdot)))
    for bad in ([2, 0], [0, 3], [-1], [[0, 1]]):
        with pytest.raises(ModelError, match="rows must be increasing DOF indices"):
            integrate(ConstantSystem(M=M, K=K, load=P), t, "undeformed", t_eval=t_eval, rows=bad)


class _Poisoned:
    """A system whose load turns non-finite from ``t_bad`` on (built unchecked, as KED's own are)."""

    n_dof = 3

    def __init__(self, t_bad: float, dof: int) -> None:
        self.t_bad, self.dof = t_bad, dof

    def matrices(self, t: float) -> SegmentMatrices:
        P = np.zeros(3)
        if t >= self.t_bad:
            P[self.dof] = np.nan
        return SegmentMatrices.unchecked(M=np.eye(3), K=np.diag([4.0, 5.0, 6.0]), P=P)


@pytest.mark.parametrize("rows", [None, [0, 2]])
@pytest.mark.parametrize("solver", ["modal", "newmark"])
def test_non_finite_outputs_are_an_error_with_or_without_rows(rows: list[int] | None, solver: str) -> None:
    t = np.linspace(0.0, 1.0, 5)
    # the poisoned DOF 1 is not among the rows (the products spread its NaN to them, and the end
    # state is checked as well)
    with pytest.raises(SolverError, match="produced non-finite values"):
        integrate(_Poisoned(0.5, 1), t, np.zeros(3), np.zeros(3), solver=solver, rows=rows)

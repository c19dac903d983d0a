"""Validation of a mechanism's given initial state (issue 12), KED and the nonlinear method.

The held boom of `flexdyn.validation.cases_damping` (one elastic DOF, hand-calculated
``omega``) starts from a given state file: twice its static deflection, at rest. It then swings
about the static sag with the amplitude of the extra deflection (the sag itself) and the period
``2 pi / omega``. And a run's written end state, read back by a case that starts there,
continues it: the second half equals the same span of one long run.

Tolerances. Release, KED: the Duhamel steps are exact for the constant held structure; the hand
``omega`` leaves out the geometric stiffness (~5e-5 on omega) and the sampled extremes miss the
amplitude by up to ``(pi f dt)^2 / 2 = 2.7e-4``: 1e-3. Nonlinear: plus the period error of the
step ``(omega h)^2 / 12 = 2e-4`` and the geometric nonlinearity of a few-mm swing: 2e-3.
Continuation: KED restarts exactly (the state is the full elastic state, written to 17 digits):
1e-9 of the amplitude; the nonlinear restart at rho_inf = 1 carries no algorithmic acceleration
state, so it is exact to Newton's tolerance (1e-8 of the longest beam on the increments): 1e-6.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.validation.cases_damping import DT, EXAMPLE, _hand
from flexdyn.validation.registry import Check, case

T_HALF = 0.3  # s: the continuation's restart time


def _period(t: np.ndarray, x: np.ndarray) -> float:
    """Mean period from the upward zero crossings of ``x`` (linear interpolation)."""
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return float(np.mean(np.diff(tc)))


def _held(mech: Any, t_start: float, t_end: float, state_file: str | None = None, name: str = "holding") -> Any:
    base = mech.case("holding")
    return dataclasses.replace(base, name=name, t_start=t_start, t_end=t_end, dt=DT, state_file=state_file)


@case("given-initial-state")
def given_initial_state() -> list[Check]:
    """Release from a given deflection (period, amplitude vs closed form) and continuation from
    a written end state, KED and the nonlinear method, on the held boom."""
    from flexdyn.ked.given_state import write_ked_state
    from flexdyn.ked.options import KedOptions
    from flexdyn.ked.simulate import run_ked_checked, simulate_ked
    from flexdyn.model.mechanism_loader import load_mechanism
    from flexdyn.model.state_file import write_state_csv
    from flexdyn.nonlinear import method
    from flexdyn.nonlinear.given_state import part_states, reference_configuration
    from flexdyn.nonlinear.options import NonlinearOptions

    base = load_mechanism(EXAMPLE)
    omega, _, _ = _hand(base)
    period = 2 * math.pi / omega
    checks: list[Check] = []
    ked_opts: dict[str, Any] = dict(flexible="cylinders", check="off", reactions=False, fields=False)
    nl_opts: dict[str, Any] = dict(substeps=1, rho_inf=1.0, flexible="cylinders")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        # -- release from twice the static deflection ---------------------------------------
        mech = dataclasses.replace(base, cases={**base.cases, "holding": _held(base, 0.0, 2 * T_HALF)})
        static = run_ked_checked(mech, "holding", KedOptions(**ked_opts))
        z0 = 2.0 * static.z_static[0]
        write_ked_state(d / "ked_start.csv", static.structure, z0, np.zeros_like(z0))
        ked = simulate_ked(mech, "holding", KedOptions(state_file=str(d / "ked_start.csv"), **ked_opts))
        _, system, _ = method.convert(mech, mech.case("holding"), flexible="cylinders")
        at_rest = method.run(mech, mech.case("holding"), NonlinearOptions(initial_state="static", **nl_opts))
        q_ref = reference_configuration(system)
        q_s = np.asarray(at_rest.meta["final_state"][0])
        write_state_csv(d / "nl_start.csv", part_states(system, q_ref + 2.0 * (q_s - q_ref), np.zeros_like(q_s)))
        nl = method.run(mech, mech.case("holding"), NonlinearOptions(state_file=str(d / "nl_start.csv"), **nl_opts))
        for name, res, tol in (("KED", ked, 1e-3), ("nonlinear", nl, 2e-3)):
            sag = np.asarray(res["static_deviation:T"])[:, 1]
            x = np.asarray(res["deviation:T"])[:, 1] - sag
            checks.append(Check(case="given-initial-state", quantity=f"{name} release: period [s]",
                                computed=_period(res.time, x), reference=period, tolerance=tol))
            checks.append(Check(case="given-initial-state", quantity=f"{name} release: amplitude / static sag",
                                computed=0.5 * float(np.ptp(x)) / abs(float(sag[0])), reference=1.0, tolerance=tol))
        # -- continuation: a run's end state read back by a case starting there ------------
        whole = dataclasses.replace(mech, cases={**mech.cases, "first": _held(mech, 0.0, T_HALF, name="first"),
                                                 "second": _held(mech, T_HALF, 2 * T_HALF, str(d / "ked_mid.csv"), "second")})
        first = run_ked_checked(whole, "first", KedOptions(initial_state="undeformed", **ked_opts))
        write_ked_state(d / "ked_mid.csv", first.structure, first.z[-1], first.zdot[-1])
        second = simulate_ked(whole, "second", KedOptions(**ked_opts))
        one = simulate_ked(mech, "holding", KedOptions(initial_state="undeformed", **ked_opts))
        nl_whole = dataclasses.replace(mech, cases={**mech.cases, "first": _held(mech, 0.0, T_HALF, name="first"),
                                                    "second": _held(mech, T_HALF, 2 * T_HALF, str(d / "nl_mid.csv"), "second")})
        nl_first = method.run(nl_whole, nl_whole.case("first"), NonlinearOptions(initial_state="undeformed", **nl_opts))
        assert nl_first.end_state is not None
        write_state_csv(d / "nl_mid.csv", dict(nl_first.end_state))
        nl_second = method.run(nl_whole, nl_whole.case("second"), NonlinearOptions(**nl_opts))
        nl_one = method.run(mech, mech.case("holding"), NonlinearOptions(initial_state="undeformed", **nl_opts))
        for name, two, single, tol in (("KED", second, one, 1e-9), ("nonlinear", nl_second, nl_one, 1e-6)):
            k = np.searchsorted(single.time, two.time[0] - 1e-12)
            ref = np.asarray(single["deviation:T"])[k:k + len(two.time)]
            amp = float(np.max(np.abs(ref)))
            diff = float(np.max(np.abs(np.asarray(two["deviation:T"]) - ref)))
            checks.append(Check(case="given-initial-state", quantity=f"{name} continuation: tip deviation vs one run "
                                f"(/ its amplitude)", computed=diff / amp, reference=0.0, tolerance=tol, scale=1.0))
    return checks

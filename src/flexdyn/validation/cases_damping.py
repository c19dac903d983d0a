"""Validation of the one damping specification (issue 12): damped free decay, KED and nonlinear
against the closed-form logarithmic decrement.

``examples/hydraulic_boom.toml`` held at rest with only the cylinder flexible is one elastic
DOF: the rigid arm turning about O on the oil column. Released undeformed under gravity, the tip
rings about its static sag and decays. Hand calculation from the model's data (not from either
method's assembly): ``J_O`` = the arm's inertia about its centre plus ``m d^2``, plus the rod mass
at C and the payload at T; the lever of the cylinder line F-C about O, ``r = |OC x e|``; the oil
column's ``k`` at its length; ``omega = sqrt(k r^2 / J_O)``. Each part of the damping then gives

    modal ratio:   zeta = zeta_0
    Rayleigh:      zeta = alpha / (2 omega) + beta omega / 2
    dashpot c:     zeta = c r^2 / (2 J_O omega)

and the decrement between successive maxima ``delta = 2 pi zeta / sqrt(1 - zeta^2)``. The decay
is measured by a least-squares line through the log of the (parabola-refined) maxima of the
tip's vertical deviation about its static sag.

Tolerances. KED: with the matrices constant the Duhamel steps are exact, what is left is the
geometric stiffness the hand formula leaves out (the preloaded cylinder's F/L across the line
and the gravity terms, ~1e-4 of k r^2, so ~5e-5 on omega and on the Rayleigh and dashpot
ratios) and the peak refinement (< 1e-4): 1e-3. Nonlinear: the same, plus its modal ratio
applied as stiffness-proportional damping matched at the first mode (exact for this single
mode), no numerical damping (rho_inf = 1) and the period error (omega h)^2 / 12 = 2e-4 at
h = 0.5 ms, which enters the decrement per period likewise: 2e-3. Measured (docs/validation.md):
KED 1e-7 to 3e-5, nonlinear 3.2e-4 to 3.6e-4.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.validation.registry import Check, case

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "hydraulic_boom.toml"
DT, T_END = 5e-4, 0.6  # s: ~9 periods of the 14.8 Hz mode, 135 samples per period

#: the three parts of the specification, each alone (KedOptions / NonlinearOptions keywords)
VARIANTS: dict[str, dict[str, Any]] = {
    "modal ratio 0.03": {"damping_ratio": 0.03},
    "Rayleigh alpha 2/s, beta 4e-4 s": {"rayleigh_alpha": 2.0, "rayleigh_beta": 4e-4},
    "cylinder dashpot": {"cylinder_damping": 0.0},  # set from the hand calculation below
}


def _hand(mech: Any) -> tuple[float, float, float]:
    """``(omega rad/s, J_O kg m^2, r m)`` of the held boom, cylinder flexible, arm rigid."""
    arm, cyl = mech.body("arm"), mech.cylinder("lift")
    p = {k: np.asarray(v, dtype=float) for k, v in mech.points.items()}
    com = np.asarray(arm.com, dtype=float)
    J = arm.inertia + arm.mass * float(np.sum((com - p["O"]) ** 2))
    J += cyl.rod_mass * float(np.sum((p["C"] - p["O"]) ** 2))
    J += sum(pl.mass * float(np.sum((p[pl.point] - p["O"]) ** 2)) for pl in mech.payloads)
    axis = p["C"] - p["F"]
    length = float(np.linalg.norm(axis))
    e = axis / length
    oc = p["C"] - p["O"]
    r = abs(oc[0] * e[1] - oc[1] * e[0])
    k = float(np.asarray(cyl.stiffness(length)).reshape(-1)[0])
    return math.sqrt(k * r * r / J), J, r


def decrement(t: np.ndarray, x: np.ndarray) -> float:
    """Logarithmic decrement of a decaying oscillation ``x(t)``: least-squares slope of the log
    of its maxima (each refined by the parabola through three samples) per period."""
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    i = i[x[i] > 0]
    a, b, c = x[i - 1], x[i], x[i + 1]
    denom = a - 2 * b + c
    shift = np.where(denom != 0, 0.5 * (a - c) / denom, 0.0)
    peak = b - 0.25 * (a - c) * shift
    slope = np.polyfit(np.arange(len(peak)), np.log(peak), 1)[0]
    return float(-slope)


@case("damping-free-decay")
def damping_free_decay() -> list[Check]:
    """One damping specification (modal ratio, Rayleigh, cylinder dashpot) in KED and the
    nonlinear method against the closed-form logarithmic decrement of the held boom."""
    from flexdyn.ked.options import KedOptions
    from flexdyn.ked.simulate import simulate_ked
    from flexdyn.model.mechanism_loader import load_mechanism
    from flexdyn.nonlinear import method
    from flexdyn.nonlinear.options import NonlinearOptions

    mech = load_mechanism(EXAMPLE)
    held = dataclasses.replace(mech.case("holding"), dt=DT, t_end=T_END)
    mech = dataclasses.replace(mech, cases={**mech.cases, "holding": held})
    omega, J, r = _hand(mech)
    c_dash = 2 * 0.04 * J * omega / r**2  # a dashpot giving zeta = 0.04
    variants = dict(VARIANTS)
    variants["cylinder dashpot"] = {"cylinder_damping": c_dash}
    checks: list[Check] = []
    for label, spec in variants.items():
        zeta = (spec.get("damping_ratio", 0.0) + spec.get("rayleigh_alpha", 0.0) / (2 * omega)
                + spec.get("rayleigh_beta", 0.0) * omega / 2 + spec.get("cylinder_damping", 0.0) * r**2 / (2 * J * omega))
        delta = 2 * math.pi * zeta / math.sqrt(1 - zeta**2)
        ked = simulate_ked(mech, "holding", KedOptions(flexible="cylinders", initial_state="undeformed", check="off",
                                                       reactions=False, fields=False, **spec))
        nl = method.run(mech, held, NonlinearOptions(substeps=1, rho_inf=1.0, flexible="cylinders",
                                                     initial_state="undeformed", **spec))
        for name, res, tol in (("KED", ked, 1e-3), ("nonlinear", nl, 2e-3)):
            x = np.asarray(res["deviation:T"])[:, 1] - np.asarray(res["static_deviation:T"])[:, 1]
            checks.append(Check(case="damping-free-decay", quantity=f"{name} log decrement, {label}",
                                computed=decrement(res.time, x), reference=delta, tolerance=tol))
    return checks

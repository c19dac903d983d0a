"""Validation of the nonlinear method's hydraulic cylinders (oil springs) against closed forms.

A ram of mass ``m`` on a vertical guide hangs on one vertical double-acting cylinder from the
ground (`RAM_MODEL`): a single degree of freedom whose stiffness is the oil column's,
``k(l) = beta (A1^2/V1 + A2^2/V2)`` (`flexdyn.model.hydraulics`). Closed forms: static sag
``m g / k(l)``, natural frequency ``sqrt(k/m)``, and with modal damping ``zeta`` (read by the
nonlinear method as stiffness-proportional damping ``2 zeta / omega_1``) a logarithmic decrement
``2 pi zeta / sqrt(1 - zeta^2)``. The model goes through the mechanism conversion
(`flexdyn.nonlinear.method`), so the checks cover the whole path a user's file takes.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from flexdyn.validation.registry import Check, case

MASS = 2000.0  # kg
G = 9.81

RAM_MODEL: dict[str, Any] = {
    "mechanism": {"name": "ram_on_oil"},
    "points": {"F": [0.0, 0.0], "R": [0.0, 1.5]},
    "bodies": {"ram": {"type": "rigid", "points": ["R"], "mass": MASS, "com": [0.0, 1.5], "inertia": 10.0}},
    "joints": {"guide": {"type": "slider", "point": "R", "bodies": ["ram"], "direction": [0, 1]}},
    "cylinders": {"lift": {"from": "F", "to": "R", "bore": "100 mm", "rod": "60 mm", "min_length": "1000 mm",
                           "stroke": "1000 mm", "dead_volume_cap": "0.5 l", "dead_volume_rod": "0.5 l",
                           "bulk_modulus": "1000 MPa"}},
    "signals": {"up": {"kind": "sine_ramp", "start": "1500 mm", "delta": "300 mm", "duration": "10 s"}},
    "cases": {
        "hold": {"t_end": "0.3 s", "dt": "1.5 ms", "end_effector": "R", "locked": ["lift"]},
        "lift": {"t_end": "10 s", "dt": "0.05 s", "end_effector": "R", "drive": {"lift": "up"}},
    },
}


def _ram() -> Any:
    from flexdyn.model.mechanism_loader import mechanism_from_dict

    return mechanism_from_dict(RAM_MODEL, source="ram_on_oil")


def _run(mech: Any, case_name: str, **options: Any) -> Any:
    from flexdyn.nonlinear import method

    from flexdyn.nonlinear.options import NonlinearOptions

    return method.run(mech, mech.case(case_name), NonlinearOptions(substeps=5, rho_inf=0.9, flexible="all", **options))


def _extrema(t: np.ndarray, y: np.ndarray, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of the local maxima of ``sign * y`` by a parabola through three samples."""
    z = sign * y
    k = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:])) + 1
    a, b, c = z[k - 1], z[k], z[k + 1]
    shift = 0.5 * (a - c) / (a - 2 * b + c)
    h = t[1] - t[0]
    return t[k] + shift * h, sign * (b - 0.25 * (a - c) * shift)


@case("nonlinear-cylinder-oil-spring")
def cylinder_oil_spring() -> list[Check]:
    """Static sag, frequency and damping of a mass on an oil column (nonlinear method)."""
    mech = _ram()
    cyl = mech.cylinder("lift")
    k = float(cyl.stiffness(1.5))
    sag = MASS * G / k
    omega = math.sqrt(k / MASS)
    checks = []
    # static start: the equilibrium N = k (l - l_p) = -m g is solved exactly (the line stays
    # vertical), so only the Newton tolerance (1e-10 of the length) separates it: tolerance 1e-6
    static = _run(mech, "hold", initial_state="static")
    checks.append(Check(case="nonlinear-cylinder-oil-spring", quantity="static sag m g / k(1.5 m) [mm]",
                        computed=-1e3 * float(static["deviation:R"][0, 1]), reference=1e3 * sag, tolerance=1e-6))
    # undeformed start: y = -sag (1 - cos omega t). Period from the minima (parabolic
    # interpolation). h = 0.3 ms = T/198: the period error of the second-order scheme is
    # ~(omega h)^2/12 = 8.4e-5 (trapezoidal rule's elongation); tolerance 1e-3. Amplitude 2 sag within 1 % (numerical damping O((omega h)^3) per cycle).
    free = _run(mech, "hold", initial_state="undeformed")
    tm, ym = _extrema(free.time, free["deviation:R"][:, 1], -1.0)
    checks.append(Check(case="nonlinear-cylinder-oil-spring", quantity="oil-spring period [ms]",
                        computed=1e3 * float(np.mean(np.diff(tm))), reference=1e3 * 2 * math.pi / omega, tolerance=1e-3))
    checks.append(Check(case="nonlinear-cylinder-oil-spring", quantity="peak deflection from undeformed start [mm]",
                        computed=-1e3 * float(ym.min()), reference=2e3 * sag, tolerance=0.01))
    # modal damping ratio zeta = 0.02 (the same --damping KED reads): decrement of the free
    # vibration about the sag, 2 pi zeta / sqrt(1 - zeta^2) per cycle; numerical damping adds
    # O((omega h)^3) ~ 3e-5 to zeta (0.15 %): tolerance 1 % on the decrement
    zeta = 0.02
    damped = _run(mech, "hold", initial_state="undeformed", damping_ratio=zeta)
    _, yd = _extrema(damped.time, damped["deviation:R"][:, 1] + sag, -1.0)
    dec = float(np.mean(np.log(yd[:-1] / yd[1:])))
    checks.append(Check(case="nonlinear-cylinder-oil-spring", quantity="log decrement with zeta = 0.02",
                        computed=dec, reference=2 * math.pi * zeta / math.sqrt(1 - zeta**2), tolerance=0.01))
    # slow lift 1.5 -> 1.8 m in 10 s: the stiffness changes with the piston position, the static
    # sag follows m g / k(l_p(t)) (solved at 201 instants, cubic spline between: 1e-6 relative)
    lift = _run(mech, "lift", initial_state="static")
    lp = np.array([float(mech.cases["lift"].drivers["lift"].evaluate(t)[0][0]) for t in lift.time])
    ref = MASS * G / np.asarray(cyl.stiffness(lp))
    err = float(np.max(np.abs(-lift["static_deviation:R"][:, 1] - ref)) / ref.max())
    checks.append(Check(case="nonlinear-cylinder-oil-spring", quantity="max |static sag - m g / k(l_p)| / max sag",
                        computed=err, reference=0.0, tolerance=1e-5, scale=1.0))
    # the dynamic part is the response to the ramp's acceleration (at most dl/2 (pi/tau)^2, a step
    # at t = 0): at most twice the quasi-static m a / k_min for a step, undamped
    a_max = 0.15 * (math.pi / 10.0) ** 2
    bound = 2 * MASS * a_max / float(np.asarray(cyl.stiffness(lp)).min())
    checks.append(Check(case="nonlinear-cylinder-oil-spring", quantity="max |dynamic deviation| / (2 m a_max / k_min)",
                        computed=float(np.abs(lift["dynamic_deviation:R"][:, 1]).max()) / bound, reference=0.0,
                        tolerance=1.0, scale=1.0))
    return checks



#: the same ram as a nonlinear ``[system]`` file: the oil column read from the same geometry
#: keys in ``[cylinders.lift]``, the guide a free ``[sliders.guide]``
RAM_SYSTEM: dict[str, Any] = {
    "system": {"name": "ram_on_oil_system", "dim": 2, "gravity": [0, -G]},
    "bodies": {"ram": {"mass": MASS, "inertia": 10.0, "position": [0.0, 1.5]}},
    "sliders": {"guide": {"b": "ram", "point": [0.0, 1.5], "direction": [0, 1]}},
    "cylinders": {"lift": {"b": "ram", "ground_point": [0.0, 0.0],
                           **{k: v for k, v in RAM_MODEL["cylinders"]["lift"].items() if k not in ("from", "to")}}},
    "outputs": {"R": {"at": "ram"}},
    "simulation": {"t_end": 0.3, "dt": 3e-4},
}


def oil_column_by_hand(length: float) -> float:
    """k(l) of RAM_MODEL's cylinder written out (not through `flexdyn.model.hydraulics`), N/m."""
    a1 = math.pi * 0.1**2 / 4
    a2 = a1 - math.pi * 0.06**2 / 4
    x = length - 1.0
    return 1e9 * (a1**2 / (a1 * x + 0.5e-3) + a2**2 / (a2 * (1.0 - x) + 0.5e-3))


@case("nonlinear-system-cylinder-geometry")
def system_cylinder_geometry() -> list[Check]:
    """A [system] file's cylinder from its oil-column geometry: sag and frequency (closed form)."""
    from flexdyn.model.nonlinear_loader import flexible_system_from_dict
    from flexdyn.nonlinear.simulate import simulate

    model, _ = flexible_system_from_dict(RAM_SYSTEM, source="ram_on_oil [system]")
    k = oil_column_by_hand(1.5)
    sag, omega = MASS * G / k, math.sqrt(k / MASS)
    name = "nonlinear-system-cylinder-geometry"
    checks = [Check(case=name, quantity="k(1.5 m) read from the geometry [N/m]",
                    computed=model.cylinders[0].stiffness_at(1.5), reference=k, tolerance=1e-12)]
    # the same tolerances and reasons as the mechanism case above: the static equilibrium is
    # exact up to the Newton tolerance (1e-6); the period of the second-order scheme at
    # h = T/198 is off by ~(omega h)^2/12 = 8.4e-5 (1e-3); the peak within 1 %
    for length in (1.5, 1.8):  # the stiffness follows the piston position: 0.88 and 1.17 mm
        data = copy.deepcopy(RAM_SYSTEM)
        data["bodies"]["ram"]["position"] = data["sliders"]["guide"]["point"] = [0.0, length]
        at_length, _ = flexible_system_from_dict(data, source="ram_on_oil [system]")
        static = simulate(at_length, t_end=0.003, dt=3e-4, initial_state="static")
        checks.append(Check(case=name, quantity=f"static sag m g / k({length} m) [mm]",
                            computed=1e3 * (length - float(static["point:R"][0, 1])),
                            reference=1e3 * MASS * G / oil_column_by_hand(length), tolerance=1e-6))
    free = simulate(model, t_end=0.3, dt=3e-4, initial_state="undeformed")
    y = free["point:R"][:, 1] - 1.5
    tm, ym = _extrema(free.time, y, -1.0)
    checks.append(Check(case=name, quantity="oil-spring period [ms]", computed=1e3 * float(np.mean(np.diff(tm))),
                        reference=1e3 * 2 * math.pi / omega, tolerance=1e-3))
    checks.append(Check(case=name, quantity="peak deflection from undeformed start [mm]",
                        computed=-1e3 * float(ym.min()), reference=2e3 * sag, tolerance=0.01))
    # the free slider keeps the ram on its guide (the constraint to the Newton tolerance, 1e-8
    # of the 1.5 m scale): 1e-8 m
    checks.append(Check(case=name, quantity="max |x_ram| on the vertical guide / 1e-8 m",
                        computed=float(np.abs(free["point:R"][:, 0]).max()) / 1e-8, reference=0.0, tolerance=1.0,
                        scale=1.0))
    return checks

"""A slider-crank with an elastic connecting rod, written twice: as a mechanism file (converted
by `flexdyn.nonlinear.method`, rod a beam member) and as a nonlinear ``[system]`` file (rod two
beams welded at its midpoint, piston on a ``[sliders]`` guide). Both are the same discrete model
(the conversion splits the rod at its output point M), so they must agree to the Newton
tolerance; the rigid method gives the crank torque the elastic linkage needs up to the inertia
of its vibration, and the piston's position (a free slider) up to what the rod's change of
length explains.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flexdyn.validation.registry import Check, case

XP = math.sqrt(0.25**2 - 0.06**2)  # piston on the guide y = 20 mm with |BP| = 250 mm exactly
XM, YM = 0.5 * XP, 0.05
STEEL = {"E": "206 GPa", "nu": 0.3, "rho": "7850 kg/m^3"}
BAR = {"type": "rectangle", "height": "12 mm", "width": "6 mm"}
GAS = {"kind": "table", "times": [0, 0.25, 0.5], "values": [0, 1, 1], "interpolation": "linear"}
T_END, DT, SUBSTEPS = 0.3, 0.002, 10

MECHANISM: dict[str, Any] = {
    "mechanism": {"name": "elastic_slider_crank"},
    "points": {"O": [0, 0], "B": [0, 0.08], "P": [XP, 0.02], "M": [XM, YM]},
    "materials": {"steel": STEEL},
    "sections": {"bar": BAR},
    "bodies": {
        "crank": {"points": ["O", "B"], "mass": 1.5, "com": [0, 0.04], "inertia": 0.002},
        "rod": {"type": "member", "points": ["B", "P", "M"], "segments": [["B", "P"]], "section": "bar",
                "material": "steel", "elements": 4},
        "piston": {"points": ["P"], "mass": 0.6, "com": "P", "inertia": 0.0003},
    },
    "joints": {
        "O": {"point": "O", "bodies": ["crank"], "reference": "B"},
        "B": {"point": "B", "bodies": ["crank", "rod"]},
        "P": {"point": "P", "bodies": ["rod", "piston"]},
        "guide": {"type": "slider", "point": "P", "bodies": ["piston"], "direction": [1, 0]},
    },
    "forces": {"gas": {"point": "P", "body": "piston", "vector": [-200, 0], "scale": GAS}},
    "cases": {"spin_up": {"t_end": T_END, "dt": DT, "end_effector": "P",
                          "drive": {"O": {"kind": "cubic", "coefficients": [math.pi / 2, 0.0, 40.0, -20.0]}}}},
}

SYSTEM: dict[str, Any] = {
    "system": {"name": "elastic_slider_crank", "dim": 2, "gravity": [0, -9.81]},
    "materials": {"steel": STEEL},
    "sections": {"bar": BAR},
    "beams": {
        "rod_a": {"start": [0, 0.08], "end": [XM, YM], "section": "bar", "material": "steel", "n_elements": 2},
        "rod_b": {"start": [XM, YM], "end": [XP, 0.02], "section": "bar", "material": "steel", "n_elements": 2},
    },
    "bodies": {"crank": {"mass": 1.5, "inertia": 0.002, "position": [0, 0.04]},
               "piston": {"mass": 0.6, "inertia": 0.0003, "position": [XP, 0.02]}},
    "joints": {
        "O": {"kind": "revolute", "b": {"body": "crank", "offset": [0, -0.04]},
              "drive": {"type": "angle", "signal": {"kind": "cubic", "coefficients": [0.0, 0.0, 40.0, -20.0]}}},
        "B": {"kind": "revolute", "b": "rod_a.start", "a": {"body": "crank", "offset": [0, 0.04]}},
        "M": {"kind": "clamp", "b": "rod_b.start", "a": "rod_a.end"},
        "P": {"kind": "revolute", "b": "piston", "a": "rod_b.end"},
    },
    "sliders": {"guide": {"b": "piston", "point": [XP, 0.02], "direction": [1, 0]}},
    "loads": {"gas": {"at": "piston", "force": [-200, 0], "scale": GAS}},
    "outputs": {"P": {"at": "piston"}, "M": {"at": "rod_a.end"}},
    "simulation": {"t_end": T_END, "dt": DT / SUBSTEPS},
}


def run_both() -> tuple[Any, Any, Any]:
    """(mechanism run, [system] run, rigid run) of the elastic slider-crank."""
    from flexdyn.model.mechanism_loader import mechanism_from_dict
    from flexdyn.model.nonlinear_loader import flexible_system_from_dict
    from flexdyn.nonlinear import method
    from flexdyn.nonlinear.options import NonlinearOptions
    from flexdyn.nonlinear.simulate import simulate
    from flexdyn.rigid.simulate import simulate_rigid

    mech = mechanism_from_dict(MECHANISM, source="elastic slider-crank")
    res_m = method.run(mech, mech.case("spin_up"), NonlinearOptions(substeps=SUBSTEPS, initial_state="undeformed"))
    model, _ = flexible_system_from_dict(SYSTEM, source="elastic slider-crank [system]")
    res_s = simulate(model, t_end=T_END, dt=DT / SUBSTEPS, output_every=SUBSTEPS)
    return res_m, res_s, simulate_rigid(mech, "spin_up")


@case("nonlinear-slider-crank-elastic-rod")
def slider_crank_elastic_rod() -> list[Check]:
    """The same elastic slider-crank as a mechanism file and as a [system] file."""
    res_m, res_s, rigid = run_both()
    n = min(len(res_m.time), len(res_s.time))
    dev = np.abs(res_m["deviation:M"]).max()
    # the same discrete model: positions agree to the Newton tolerance (1e-8 of the 0.25 m rod
    # per DOF, a few steps' accumulation): 1e-8 m on the piston, 1e-2 of the rod's elastic deviation
    checks = [
        Check(case="nonlinear-slider-crank-elastic-rod", quantity="max |x_P mechanism - x_P [system]| / 1e-8 m",
              computed=float(np.abs(res_m["point:P"][:n, 0] - res_s["point:P"][:n, 0]).max()) / 1e-8, reference=0.0,
              tolerance=1.0, scale=1.0),
        Check(case="nonlinear-slider-crank-elastic-rod", quantity="max |M mechanism - M [system]| / max elastic deviation of M",
              computed=float(np.abs(res_m["point:M"][:n] - res_s["point:M"][:n]).max()) / dev, reference=0.0,
              tolerance=1e-2, scale=1.0),
    ]
    tau_m, tau_s, tau_r = res_m["joint_torque:O"][:n], res_s["joint_torque:O"][:n], rigid["joint_torque:O"][:n]
    peak = float(np.abs(tau_r).max())
    checks.append(Check(case="nonlinear-slider-crank-elastic-rod", quantity="max |tau mechanism - tau [system]| / peak",
                        computed=float(np.abs(tau_m - tau_s).max()) / peak, reference=0.0, tolerance=1e-3, scale=1.0))
    # against the rigid method, after t = 0 (the first sample holds the start's multipliers, not
    # the drive's inertia torque): the drive's acceleration step sets the rod vibrating at its
    # first frequency omega_1, whose inertia force m_rod omega_1^2 |dev_M| acts on the crank pin
    # with the crank's lever 0.08 m; tolerance twice that over the peak torque (the measured
    # midpoint deviation includes the quasi-static part)
    m_rod = 7850.0 * 0.012 * 0.006 * 0.25
    omega1 = 2 * math.pi * float(res_m.meta["frequency_1_hz_start"])
    bound = 2 * m_rod * omega1**2 * float(np.linalg.norm(res_m["deviation:M"], axis=1).max()) * 0.08 / peak
    checks.append(Check(case="nonlinear-slider-crank-elastic-rod", quantity="max |tau nonlinear - tau rigid| / peak, t > 0",
                        computed=float(np.abs(tau_m - tau_r)[1:].max()) / peak, reference=0.0, tolerance=bound, scale=1.0))
    # the free slider (the piston's position is not driven): the piston stays on its guide to
    # the Newton tolerance (1e-8 of the 0.25 m rod: 2.5e-9 m), and its departure from the rigid
    # method's piston is what the rod's elasticity explains. With the crank rigid and driven
    # exactly, the loop x_P = x_B + sqrt(l^2 - (y_B - e)^2) moves the piston by dl / cos(beta)
    # for a change dl of the rod's chord (its stretch and the foreshortening of its bending),
    # up to second-order terms ~ dl / l ~ 2e-5 relative: tolerance 1e-3 of the piston's deviation
    P, B, P_rigid = res_m["point:P"][:n], res_m["point:B"][:n], rigid["point:P"][:n]
    checks.append(Check(case="nonlinear-slider-crank-elastic-rod", quantity="max |y_P - guide| (free slider) / 2.5e-9 m",
                        computed=float(np.abs(P[:, 1] - 0.02).max()) / 2.5e-9, reference=0.0, tolerance=1.0, scale=1.0))
    chord = np.linalg.norm(P - B, axis=1)
    explained = (chord - 0.25) * chord / (P[:, 0] - B[:, 0])
    dx = P[:, 0] - P_rigid[:, 0]
    checks.append(Check(case="nonlinear-slider-crank-elastic-rod",
                        quantity="max |x_P - x_P rigid - dl/cos(beta)| / max |x_P - x_P rigid|",
                        computed=float(np.abs(dx - explained).max() / np.abs(dx).max()), reference=0.0, tolerance=1e-3,
                        scale=1.0))
    return checks

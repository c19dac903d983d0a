"""Validation of attachments anywhere on a member in the nonlinear method (and KED beside it).

A steel box cantilever O-T (length ``L``), clamped at O by a held motor, carries a bracket point
P at ``(a, h)``: above the axis, inside the segment. A horizontal force ``F`` acts at P. The
member is split at the foot (a, 0) and P is a rigid offset ``h`` from it, so the beam sees an
axial force ``F`` on ``[0, a]`` and a moment ``M = -F h`` at ``a``. Hand calculation (Euler-
Bernoulli and bar; a pure moment causes no shear strain):

    v(a) = M a^2 / (2 EI),  theta(a) = M a / EI,  v(L) = v(a) + theta(a) (L - a)
    u_P = F a / (EA) - theta(a) h                  (P turns with the section at a)

The nonlinear beam's one-point element is exact for constant curvature (nodal rotations linear,
zero shear strain), so the only difference is geometric nonlinearity: the force at P keeps its
line while the section at a drops by v(a), changing the moment's lever h by v(a) (relative
v(a)/h = 4e-5 here; with 100x the force it was 0.2 % measured, 0.4 % estimated).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexdyn.validation.registry import Check, case

L, A_FOOT, H, FORCE = 3.0, 1.2, 0.25, 200.0  # m, m, m, N

CANTILEVER: dict[str, Any] = {
    "mechanism": {"name": "bracket_cantilever"},
    "points": {"O": [0.0, 0.0], "T": [L, 0.0], "P": [A_FOOT, H]},
    "materials": {"steel": {"E": "206 GPa", "nu": 0.3, "rho": "7850 kg/m^3"}},
    "sections": {"box": {"type": "hollow_rectangle", "height": "200 mm", "width": "100 mm", "thickness": "8 mm"}},
    "bodies": {"beam": {"type": "member", "points": ["O", "T", "P"], "segments": [["O", "T"]], "section": "box",
                        "material": "steel", "elements": 10}},
    "joints": {"O": {"point": "O", "bodies": ["beam"], "reference": "T"}},
    "forces": {"push": {"point": "P", "body": "beam", "vector": [FORCE, 0.0]}},
    "cases": {"held": {"t_end": "0.002 s", "dt": "0.001 s", "end_effector": "T", "gravity": [0.0, 0.0],
                       "drive": {"O": {"kind": "constant", "value": 0.0}}}},
}


def _hand(mech: Any) -> tuple[float, float, float]:
    beam = mech.body("beam")
    EI = beam.material.E * beam.section.Iz
    EA = beam.material.E * beam.section.A
    M = -FORCE * H
    v_a, th_a = M * A_FOOT**2 / (2 * EI), M * A_FOOT / EI
    return v_a + th_a * (L - A_FOOT), FORCE * A_FOOT / EA - th_a * H, v_a


@case("nonlinear-offset-attachment")
def offset_attachment() -> list[Check]:
    """Tip deflection and bracket-point displacement of a cantilever loaded at an off-axis point."""
    from flexdyn.ked.options import KedOptions
    from flexdyn.ked.simulate import simulate_ked
    from flexdyn.model.mechanism_loader import mechanism_from_dict
    from flexdyn.nonlinear import method

    mech = mechanism_from_dict(CANTILEVER, source="bracket_cantilever")
    v_tip, u_p, v_a = _hand(mech)
    from flexdyn.nonlinear.options import NonlinearOptions

    nl = method.run(mech, mech.case("held"), NonlinearOptions(substeps=1, rho_inf=0.9, flexible="all", initial_state="static"))
    # without geometric stiffness: the hand formula is first-order (no P-delta of the axial force)
    ked = simulate_ked(mech, "held", KedOptions(flexible="all", geometric=False))
    # the nonlinear element is exact for the constant curvature; geometric nonlinearity (the
    # lever h changes by v(a)) is what is left: tolerance 2 |v(a)| / h
    tol = 2 * abs(v_a) / H
    checks = [
        Check(case="nonlinear-offset-attachment", quantity="nonlinear tip deflection [mm]",
              computed=1e3 * float(nl["deviation:T"][0, 1]), reference=1e3 * v_tip, tolerance=tol),
        Check(case="nonlinear-offset-attachment", quantity="nonlinear bracket point P horizontal [mm]",
              computed=1e3 * float(nl["deviation:P"][0, 0]), reference=1e3 * u_p, tolerance=tol),
    ]
    # KED (Hermite elements, P rigidly offset from its nearest node, here the node at the foot:
    # 0.3 m spacing) is linear and exact for nodal loads: round-off, tolerance 1e-9
    checks.append(Check(case="nonlinear-offset-attachment", quantity="KED tip deflection [mm]",
                        computed=1e3 * float(np.asarray(ked["deviation:T"])[0, 1]), reference=1e3 * v_tip,
                        tolerance=1e-9))
    return checks

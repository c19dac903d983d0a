"""The forging study's ``report.md``: tables, and each of seed 000's conclusions put to a number.

A conclusion the reconstructed machine does not bear out is reported as such: the numbers are
what this model finds, not targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from flexdyn.model.mechanism import Mechanism
from flexdyn.studies.forging_cross_check import render_cross_check


@dataclass(frozen=True, slots=True)
class Verdict:
    """One of the seed's conclusions, tested."""

    claim: str
    holds: bool | None  # None: partly
    evidence: str

    @property
    def word(self) -> str:
        return {True: "holds", False: "does not hold", None: "partly holds"}[self.holds]


MAINLY = 1.5


def _slope(xs: list[float], ys: list[float]) -> float:
    """Least-squares slope of log y against log x."""
    lx = [math.log(x) for x in xs]
    ly = [math.log(max(y, 1e-300)) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def verdicts(summary: dict[str, Any]) -> list[Verdict]:
    """Test the five conclusions of seed 000 on the study's summary."""
    lifts = summary["lifting"]
    leans = summary["leaning"]
    out = []

    ratios = [lift["by_member"]["cylinders"] / max(lift["by_member"]["links"], 1e-300) for lift in lifts]
    total_ratios = [
        lift["by_member_max_dev_mm"]["cylinders"] / max(lift["by_member_max_dev_mm"]["links"], 1e-300) for lift in lifts
    ]
    out.append(
        Verdict(
            "The hydraulic cylinders matter more than the links (lazy arm IG, linkage JC).",
            all(r > 1 for r in ratios) and all(r > 1 for r in total_ratios),
            "With only the cylinders flexible the dynamic tong deviation is "
            + ", ".join(f"{r:.0f}x" for r in ratios)
            + " that with only the links flexible (tau = "
            + ", ".join(f"{lift['tau_s']:g}" for lift in lifts)
            + " s); the total deviation (static sag included) is "
            + ", ".join(f"{r:.0f}x" for r in total_ratios)
            + ".",
        )
    )

    fast = lifts[0]
    static_early = fast["max_dynamic_dev_first_half_mm"] > fast["max_dynamic_dev_second_half_mm"]
    und = fast["undeformed_start"]
    dam = fast["undeformed_start_damped"]
    damped_early = dam["max_dynamic_dev_first_half_mm"] > dam["max_dynamic_dev_second_half_mm"]
    out.append(
        Verdict(
            "The effect is largest at the initial stage of lifting.",
            (True if static_early else None) if damped_early else static_early,
            f"From static equilibrium (the physical start) the dynamic deviation of the tau = {fast['tau_s']:g} s lift "
            f"peaks at {fast['max_dynamic_dev_mm']:.3g} mm at t = {fast['time_of_max_dynamic_dev_s']:.3g} s "
            f"(first half {fast['max_dynamic_dev_first_half_mm']:.3g} mm, second half "
            f"{fast['max_dynamic_dev_second_half_mm']:.3g} mm): both ends of the sine ramp start and stop with a jump "
            f"of acceleration, and the second one meets a softer machine. From an undeformed start the 700 t load "
            f"drops onto the springs: {und['max_dynamic_dev_mm']:.3g} mm of ringing which, undamped, lasts the whole "
            f"lift (first half {und['max_dynamic_dev_first_half_mm']:.3g} mm, second half "
            f"{und['max_dynamic_dev_second_half_mm']:.3g} mm); with {dam['damping_ratio']:.0%} modal damping it is "
            f"{dam['max_dynamic_dev_first_half_mm']:.3g} mm in the first half and "
            f"{dam['max_dynamic_dev_second_half_mm']:.3g} mm in the second. The seed's 'initial stage' effect is "
            "therefore what an undeformed start gives on a damped machine, not a property of the lift.",
        )
    )

    taus = [lift["tau_s"] for lift in lifts]
    dyn = [lift["max_dynamic_dev_mm"] for lift in lifts]
    monotone = all(a > b for a, b in zip(dyn, dyn[1:]))
    out.append(
        Verdict(
            "The faster the lift, the larger the effect.",
            monotone,
            "Maximum dynamic tong deviation "
            + ", ".join(f"{d:.3g} mm (tau = {t:g} s)" for d, t in zip(dyn, taus))
            + f": it falls as tau^{_slope(taus, dyn):.2f} (the inertial load of the sine ramp falls as tau^-2). "
            f"The total deviation hardly changes ({lifts[0]['max_dev_mm']:.1f} to {lifts[-1]['max_dev_mm']:.1f} mm): "
            "it is the static sag, which does not depend on speed.",
        )
    )

    h_dyn = fast["max_dynamic_dev_horizontal_mm"]
    v_dyn = fast["max_dynamic_dev_vertical_mm"]
    h_tot = fast["max_dev_horizontal_mm"]
    v_tot = fast["max_dev_vertical_mm"]
    # "mainly" read as: the horizontal peak at least MAINLY times the vertical one
    total_h = h_tot >= MAINLY * v_tot
    dynamic_h = h_dyn >= MAINLY * v_dyn
    out.append(
        Verdict(
            "The error is mainly horizontal.",
            True if total_h and dynamic_h else (None if total_h or dynamic_h else False),
            f"tau = {fast['tau_s']:g} s: total deviation {h_tot:.3g} mm horizontal against {v_tot:.3g} mm vertical "
            f"(the static sag is mostly vertical: the oil columns of c1 carry the weight); dynamic part "
            f"{h_dyn:.3g} mm horizontal against {v_dyn:.3g} mm vertical (ratio {h_dyn / max(v_dyn, 1e-300):.2f}; "
            f"'mainly' is taken as a ratio of at least {MAINLY:g}). The horizontal buffer cylinders c2 carry "
            "little load while the hangers hang near the vertical, so their compliance shows only through the "
            "horizontal inertia of the 700 t carrier.",
        )
    )

    lean_dyn = [lean["max_dynamic_dev_mm"] for lean in leans]
    small = max(lean_dyn) < 0.1 * fast["max_dynamic_dev_mm"]
    second = [lean["max_dynamic_dev_second_half_mm"] > lean["max_dynamic_dev_first_half_mm"] for lean in leans]
    out.append(
        Verdict(
            "Leaning shows a small effect, mostly in its second half.",
            (True if all(second) else None) if small else False,
            "Maximum dynamic deviation while leaning: "
            + ", ".join(f"{lean['position']} {lean['max_dynamic_dev_mm']:.3g} mm" for lean in leans)
            + f", against {fast['max_dynamic_dev_mm']:.3g} mm for the fastest lift. First half / second half: "
            + ", ".join(
                f"{lean['position']} {lean['max_dynamic_dev_first_half_mm']:.3g} / {lean['max_dynamic_dev_second_half_mm']:.3g} mm"
                for lean in leans
            )
            + ". The constant-velocity leaning signal has no acceleration except its start and stop steps, so "
            "neither half is favoured.",
        )
    )
    return out


def _lifting_table(summary: dict[str, Any]) -> str:
    rows = [
        "| tau (s) | max deviation (mm) | horizontal (mm) | vertical (mm) | static sag at start (mm) | max static sag (mm) "
        "| max dynamic (mm) | at t (s) | dynamic, cylinders only | dynamic, links only |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for lift in summary["lifting"]:
        rows.append(
            f"| {lift['tau_s']:g} | {lift['max_dev_mm']:.2f} | {lift['max_dev_horizontal_mm']:.2f} | "
            f"{lift['max_dev_vertical_mm']:.2f} | {lift['static_sag_mm']:.2f} | {lift['static_sag_max_mm']:.2f} | "
            f"{lift['max_dynamic_dev_mm']:.4f} | {lift['time_of_max_dynamic_dev_s']:.3g} | "
            f"{lift['by_member']['cylinders']:.4f} | {lift['by_member']['links']:.5f} |"
        )
    return "\n".join(rows)


def _initial_state_table(summary: dict[str, Any]) -> str:
    rows = [
        "| tau (s) | static start: max dynamic (mm) | first half / second half (mm) | undeformed: max dynamic (mm) "
        "| first half / second half (mm) | undeformed, damped: first half / second half (mm) |",
        "|---|---|---|---|---|---|",
    ]
    for lift in summary["lifting"]:
        u, d = lift["undeformed_start"], lift["undeformed_start_damped"]
        rows.append(
            f"| {lift['tau_s']:g} | {lift['max_dynamic_dev_mm']:.4f} | {lift['max_dynamic_dev_first_half_mm']:.4f} / "
            f"{lift['max_dynamic_dev_second_half_mm']:.4f} | {u['max_dynamic_dev_mm']:.2f} | "
            f"{u['max_dynamic_dev_first_half_mm']:.2f} / {u['max_dynamic_dev_second_half_mm']:.2f} | "
            f"{d['max_dynamic_dev_first_half_mm']:.2f} / {d['max_dynamic_dev_second_half_mm']:.3f} |"
        )
    return "\n".join(rows)


def _leaning_table(summary: dict[str, Any]) -> str:
    rows = [
        "| position | max deviation (mm) | static sag at start (mm) | max dynamic (mm) | at t (s) | first / second half (mm) |",
        "|---|---|---|---|---|---|",
    ]
    for lean in summary["leaning"]:
        rows.append(
            f"| {lean['position']} | {lean['max_dev_mm']:.2f} | {lean['static_sag_mm']:.2f} | "
            f"{lean['max_dynamic_dev_mm']:.4f} | {lean['time_of_max_dynamic_dev_s']:.3g} | "
            f"{lean['max_dynamic_dev_first_half_mm']:.4f} / {lean['max_dynamic_dev_second_half_mm']:.4f} |"
        )
    return "\n".join(rows)


def _frequency_table(summary: dict[str, Any]) -> str:
    freqs = summary["natural_frequencies_hz"]
    n = max(len(v) for v in freqs.values())
    rows = ["| position | " + " | ".join(f"f{k + 1} (Hz)" for k in range(n)) + " |", "|---" * (n + 1) + "|"]
    for position, values in freqs.items():
        rows.append(f"| {position} | " + " | ".join(f"{v:.2f}" for v in values) + " |")
    return "\n".join(rows)


def _geometric_table(summary: dict[str, Any]) -> str:
    rows = [
        "| case | max deviation with / without (mm) | change | static sag at start with / without (mm) "
        "| max dynamic with / without (mm) | first frequency at start with / without (Hz) |",
        "|---|---|---|---|---|---|",
    ]
    for g in summary.get("geometric_stiffness", []):
        change = 100.0 * (g["max_dev_mm_with_mm"] - g["max_dev_mm_without_mm"]) / g["max_dev_mm_without_mm"]
        rows.append(
            f"| {g['case']} | {g['max_dev_mm_with_mm']:.3f} / {g['max_dev_mm_without_mm']:.3f} | {change:+.2f} % | "
            f"{g['static_sag_mm_with_mm']:.3f} / {g['static_sag_mm_without_mm']:.3f} | "
            f"{g['max_dynamic_dev_mm_with_mm']:.4f} / {g['max_dynamic_dev_mm_without_mm']:.4f} | "
            f"{g['first_frequency_with_hz']:.4f} / {g['first_frequency_without_hz']:.4f} |"
        )
    return "\n".join(rows)


def render_report(summary: dict[str, Any], figures: list[str], mechanism: Mechanism) -> str:
    """The study's report as Markdown."""
    checks = verdicts(summary)
    lines = [
        "# DDS forging manipulator: what flexibility does to the tong",
        "",
        f"Model: `{mechanism.name}`, the reconstructed lifting mechanism of seed 000 (geometry from FORGING.md; "
        "every value the seed does not give is marked CHOSEN in `examples/forging_dds.toml`). Method: KED "
        "(partially flexible kineto-elastodynamics), modal superposition with piecewise-exact Duhamel steps, "
        "starting from static equilibrium unless stated. The deviation is flexible minus rigid at the tong "
        "centre A; its *static* part is the sag under gravity and the payload at each configuration, its "
        "*dynamic* part the rest.",
        "",
        f"Runtime of the whole study: {summary['runtime_s']:.1f} s"
        + (" (quick, reduced resolution)." if summary.get("quick") else "."),
        "",
        "## The seed's conclusions, tested",
        "",
    ]
    for v in checks:
        lines += [f"- **{v.claim}** {v.word.capitalize()}. {v.evidence}", ""]
    lines += [
        "## Lifting (c1 drives, c2 and c3 locked), all parts flexible",
        "",
        _lifting_table(summary),
        "",
        "## Initial state: static equilibrium against undeformed",
        "",
        "An undeformed start (what a naive model does) drops the load onto the hydraulic springs. Undamped, "
        "the ringing never decays; with modal damping it is confined to the start of the lift.",
        "",
        _initial_state_table(summary),
        "",
        "## Leaning (c3 drives at 35 mm/s, c1 held, c2 locked), all parts flexible",
        "",
        _leaning_table(summary),
        "",
        "## Natural frequencies (all parts flexible) at the lowest, middle and highest position of the lift",
        "",
        _frequency_table(summary),
        "",
        "## Geometric stiffness: with against without (all parts flexible)",
        "",
        "Every figure and number above is computed with the geometric stiffness of the rigid kineto-static "
        "forces (members' axial forces, cylinder preloads, the pendulum stiffness of the hanging parts; "
        "`flexdyn.ked.geometric`). Without it (the seed's structure):",
        "",
        _geometric_table(summary),
        "",
        "KED's self-check (the changes against half and a quarter of the segments, `flexdyn.ked.selfcheck`): "
        f"largest estimated error of any run {100 * summary.get('ked_error_estimate_max', float('nan')):.2g} % of "
        "its peak deviation or of its peak dynamic deviation (the deviation minus the static sag, checked "
        "against its own peak), whichever is the worse (per run in summary.json, `ked_error_estimates`).",
        "",
    ]
    if "cross_check" in summary:
        lines += [render_cross_check(summary["cross_check"]), ""]
    lines += ["## Figures", ""]
    lines += [f"- `{name}`" for name in figures]
    lines += [
        "",
        "## Limits of this model",
        "",
        "- The geometry is a reconstruction; masses, sections and cylinder sizes are estimates (CHOSEN).",
        "- KED includes the geometric stiffness of the kineto-static forces (see the table above) but leaves "
        "out the Coriolis coupling of the elastic motion, its feedback on the rigid one, and any damping unless stated.",
        "- The cylinders are springs of oil columns (two chambers, dead and hose volumes); barrel, rod and seal "
        "compliance and the valve and pump dynamics are left out.",
        "",
    ]
    return "\n".join(lines)

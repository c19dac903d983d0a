"""Seed 001's percussion robot: does link flexibility spoil the strike on the steel pan?

``flexdyn study percussion [--out DIR]`` runs the 4-DOF arm of ``examples/percussion_arm.toml``
from note G#4 to note D4 in 0.238 s, holds the joints and continues to 0.4 s (gravity -z, no
damping), and writes:

- rigid analysis: tip path and displacement, joint torques (RNEA, cross-checked against the
  Lagrangian computation), the pan with its notes and the path, an animation (GIF);
- flexible analysis (the nonlinear 3D engine, `flexdyn.nonlinear.spatial`): every link a
  geometrically exact beam, joints prescribed by their laws then held, the positioning error
  ``E = delta_rigid - delta_flexible`` after the move in the X-Z, X-Y, Y-Z planes and on the note
  surface, von Mises stress per link, the first natural frequencies at the start pose;
- ``summary.json`` and ``report.md`` answering the seed's question and testing its claim that
  "the greatest deviation occurs when joint accelerations are at their minimum".

By default the flexible arm starts from the undeformed pose at rest (as a multibody model started
from its CAD geometry does, the seed's case), so it also sags under gravity from t = 0; the study
repeats the run from static equilibrium under gravity and reports both.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError
from flexdyn.io import atomic_output_dir, atomic_write_csv, atomic_write_json, atomic_write_text
from flexdyn.kinematics.serial import forward_kinematics
from flexdyn.model.fields import load_toml
from flexdyn.model.serial_arm import SerialArm
from flexdyn.model.serial_loader import serial_arm_from_dict
from flexdyn.post.figures import save_figure
from flexdyn.results import SimulationResult
from flexdyn.rigid.serial_dynamics import inverse_dynamics_lagrange, inverse_dynamics_rnea
from flexdyn.nonlinear.serial_arm import (
    FlexibleSettings,
    build_flexible_model,
    flexible_analysis,
    parse_flexible_settings,
    start_frequencies,
)
from flexdyn.studies.steel_pan import PanSetup, parse_pan

FloatArray = NDArray[np.float64]

STUDY_NAME = "percussion"
GIF_EXAGGERATION = 10.0
"""The animation draws the flexible arm's deflection from the rigid one magnified this much."""
EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "percussion_arm.toml"

__all__ = [
    "STUDY_NAME",
    "run_study",
    "load_percussion_model",
    "rigid_analysis",
    "FlexibleSettings",
    "build_flexible_model",
    "flexible_analysis",
    "RigidMove",
]


# ---------------------------------------------------------------------------------------------
# model
# ---------------------------------------------------------------------------------------------


def load_percussion_model(path: str | Path | None = None) -> tuple[SerialArm, PanSetup, FlexibleSettings]:
    """The arm, the placed pan and the flexible settings of a percussion model file."""
    file = Path(path) if path is not None else EXAMPLE
    data = load_toml(file)
    arm = serial_arm_from_dict(data, source=str(file), extra_tables=("pan", "flexible"))
    if "pan" not in data:
        raise ModelError("pan: missing; the percussion study needs a [pan] table", source=str(file))
    pan = parse_pan(data["pan"], source=str(file))
    settings = parse_flexible_settings(data.get("flexible"), arm.n_joints, source=str(file))
    return arm, pan, settings


# ---------------------------------------------------------------------------------------------
# rigid analysis
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class RigidMove:
    """Rigid-body motion of the arm on a time grid (SI).

    ``q, qd, qdd, torque``: (n_t, n); ``origins``: D-H frame origins 0..n, (n_t, n + 1, 3) m;
    ``tip``: tool tip, (n_t, 3) m; ``delta``: tip displacement from t = 0, (n_t, 3) m;
    ``lagrange_torque_difference``: max |tau_RNEA - tau_Lagrange| along the move, N m.
    """

    time: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    torque: FloatArray
    origins: FloatArray
    tip: FloatArray
    delta: FloatArray
    lagrange_torque_difference: float


def rigid_analysis(arm: SerialArm, time: FloatArray) -> RigidMove:
    """Kinematics and RNEA torques of the rigid arm following its joint laws at ``time`` (s)."""
    q, qd, qdd = arm.joint_motion(time)
    frames = forward_kinematics(arm.dh, q)
    origins = frames[..., :3, 3]
    tip = frames[:, -1, :3, :3] @ arm.tool + frames[:, -1, :3, 3]
    torque = inverse_dynamics_rnea(arm, q, qd, qdd)
    lagrange = inverse_dynamics_lagrange(arm, q, qd, qdd)
    return RigidMove(
        time=np.asarray(time, dtype=float), q=q, qd=qd, qdd=qdd, torque=torque, origins=origins, tip=tip,
        delta=tip - tip[0], lagrange_torque_difference=float(np.abs(torque - lagrange).max()),
    )


# ---------------------------------------------------------------------------------------------
# flexible analysis (nonlinear 3D engine)
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------


def _note_frame(pan: PanSetup, name: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Centre, radial (outward, tangent), circumferential (tangent) and normal unit vectors of a note."""
    centre, normal = pan.note(name)
    radial = centre - pan.placement.origin
    radial = radial - (radial @ normal) * normal
    radial /= np.linalg.norm(radial)
    return centre, radial, np.cross(normal, radial), normal


def _strike_angle(origins: FloatArray, normal: FloatArray) -> float:
    """Angle (deg) between the last link (origin n-1 -> tip) and the inward note normal."""
    stick = origins[-1] - origins[-2]
    cos = float(-(stick @ normal) / np.linalg.norm(stick))
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def _bowl_profile(pan: PanSetup) -> tuple[FloatArray, FloatArray]:
    """Section of the bowl through the pan axis, as (signed distance, base-frame z), m."""
    s = np.linspace(-pan.layout.rim_radius, pan.layout.rim_radius, 201)
    return s, pan.placement.origin[2] + pan.layout.surface_height(np.abs(s))


def _converged_frequencies(arm: SerialArm, settings: FlexibleSettings, *, extrapolate: bool) -> FloatArray:
    """Lowest natural frequencies (Hz) at the start pose; with ``extrapolate``, Richardson-
    extrapolated from the study's mesh and one with twice the elements per link.

    The element's frequencies converge as O(h^2): on the percussion arm the sixth frequency is
    144.650 / 143.378 / 143.063 / 142.985 Hz with 1 / 2 / 4 / 8 times the default elements
    (differences 1.27, 0.315, 0.078: ratio 4.0). The default mesh alone is up to 1.2 % high; the
    extrapolation from 1x and 2x (142.954 Hz) agrees with that from 4x and 8x (142.959 Hz) to
    4e-5, for a fraction of the cost of the finer meshes (the eigenproblem grows as n^3).
    """
    coarse = start_frequencies(arm, settings)
    if not extrapolate:
        return coarse
    fine = start_frequencies(arm, FlexibleSettings(elements_per_link=tuple(2 * n for n in settings.elements_per_link),
                                                   time_step=settings.time_step, rho_inf=settings.rho_inf,
                                                   start=settings.start))
    return np.asarray((4.0 * fine - coarse) / 3.0)


def _claim_test(time: FloatArray, deviation: FloatArray, qdd: FloatArray, move_time: float) -> dict[str, Any]:
    """Where is the deviation largest, and how large are the joint accelerations there?"""
    k = int(np.argmax(deviation))
    during = time <= move_time
    k_move = int(np.argmax(np.where(during, deviation, -np.inf)))
    acc_norm = np.linalg.norm(qdd, axis=1)
    acc_move = acc_norm[during]
    t_move = time[during]
    return {
        "t_max_deviation_s": float(time[k]),
        "max_deviation_mm": float(deviation[k] * 1e3),
        "joint_acceleration_norm_there_rad_s2": float(acc_norm[k]),
        "t_max_deviation_during_move_s": float(time[k_move]),
        "max_deviation_during_move_mm": float(deviation[k_move] * 1e3),
        "joint_acceleration_norm_there_during_move_rad_s2": float(acc_norm[k_move]),
        "t_min_joint_acceleration_during_move_s": float(t_move[int(np.argmin(acc_move))]),
        "t_max_joint_acceleration_during_move_s": float(t_move[int(np.argmax(acc_move))]),
        "max_joint_acceleration_norm_rad_s2": float(acc_move.max()),
        "deviation_at_min_acceleration_mm": float(deviation[during][int(np.argmin(acc_move))] * 1e3),
    }


def run_study(out_dir: Path, *, quick: bool = False, model_path: Path | None = None, flexible: bool = True,
              mesh: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run the percussion study and write its figures, GIF, CSV, summary.json and report.md.

    Parameters
    ----------
    out_dir
        Output directory (replaced atomically when everything is written).
    quick
        Coarse flexible model (1 element per link, 2 ms step) and a short, small animation, for
        tests and a first look.
    model_path
        Model file; default ``examples/percussion_arm.toml``.
    flexible
        Run the flexible analysis (set ``False`` for the rigid part only).
    mesh
        Keywords of `flexdyn.post.field_outputs.write_field_outputs` (``vtk``, ``animate``,
        ``magnification``, ``max_instants``): the flexible run's mesh (undeformed start) as a
        ParaView series / animation in ``<out_dir>/mesh/`` (``flexdyn study percussion --vtk --animate``).
    """
    from flexdyn.post import percussion_plots as pp

    start_clock = _time.perf_counter()
    arm, pan, settings = load_percussion_model(model_path)
    if quick:
        settings = FlexibleSettings(elements_per_link=(1,) * arm.n_joints, time_step=max(settings.time_step, 2e-3),
                                    rho_inf=settings.rho_inf, start=settings.start)
    n_dt = int(round(arm.end_time / settings.time_step))
    time = np.linspace(0.0, n_dt * settings.time_step, n_dt + 1)
    rigid = rigid_analysis(arm, time)
    names = [law.name for law in arm.joint_laws]
    note_names, note_centres, note_normals = pan.notes_in_base()
    g_centre, _ = pan.note(pan.start_note)
    d_centre, _ = pan.note(pan.end_note)
    k_move = int(np.searchsorted(time, arm.move_time - 1e-12))
    clearance = pan.clearance(rigid.tip[: k_move + 1])

    flex: SimulationResult | None = None
    flex_other: SimulationResult | None = None
    other_start = ""
    flex_reason = ""
    freqs: FloatArray | None = None
    if flexible:
        # a failing solver raises with its diagnosis: the study's directory is then not written
        flex = flexible_analysis(arm, settings, progress=True)
        other_start = "static" if settings.start == "undeformed" else "undeformed"
        flex_other = flexible_analysis(arm, settings, start=other_start, progress=True)
        freqs = _converged_frequencies(arm, settings, extrapolate=not quick)
    else:
        flex_reason = "flexible analysis not requested"

    summary: dict[str, Any] = {
        "model": str(model_path or EXAMPLE),
        "move_time_s": arm.move_time,
        "end_time_s": arm.end_time,
        "note_size_mm": pan.layout.note_size * 1e3,
        "max_joint_torque_Nm": np.abs(rigid.torque).max(axis=0).tolist(),
        "max_joint_torque_Nm_source": "rigid model, RNEA",
        "rigid": {
            "tip_move_distance_mm": float(np.linalg.norm(rigid.tip[k_move] - rigid.tip[0]) * 1e3),
            "tip_path_length_mm": float(np.sum(np.linalg.norm(np.diff(rigid.tip[: k_move + 1], axis=0), axis=1)) * 1e3),
            "tip_start_to_note_mm": {pan.start_note: float(np.linalg.norm(rigid.tip[0] - g_centre) * 1e3)},
            "tip_end_to_note_mm": {pan.end_note: float(np.linalg.norm(rigid.tip[k_move] - d_centre) * 1e3)},
            "min_clearance_above_bowl_mm": float(np.nanmin(clearance) * 1e3),
            "max_clearance_above_bowl_mm": float(np.nanmax(clearance) * 1e3),
            "min_clearance_time_s": float(time[int(np.nanargmin(clearance))]),
            "min_clearance_to_end_note_mm": float(np.linalg.norm(rigid.tip[int(np.nanargmin(clearance))] - d_centre) * 1e3),
            "stick_angle_to_note_normal_deg": {
                pan.start_note: _strike_angle(rigid.origins[0], pan.note(pan.start_note)[1]),
                pan.end_note: _strike_angle(rigid.origins[k_move], pan.note(pan.end_note)[1]),
            },
            "max_tip_speed_m_s": float(np.linalg.norm(np.gradient(rigid.tip, time, axis=0), axis=1).max()),
            "max_abs_torque_difference_RNEA_vs_Lagrange_Nm": rigid.lagrange_torque_difference,
            "link_masses_kg": arm.link_masses().tolist(),
        },
        "flexible": {"available": flex is not None, "reason": flex_reason},
        "max_abs_error_after_move_mm": None,
        "error_to_note_ratio": None,
        "max_von_mises_MPa_by_link": None,
        "first_frequencies_hz_at_start": None,
    }

    E = None
    delta_flex = None
    if flex is not None:
        tip_f = np.asarray(flex["point:tip"])
        delta_flex = tip_f - tip_f[0]
        E = rigid.delta - delta_flex
        after = time >= arm.move_time - 1e-12
        Ea = np.abs(E[after])
        summary["max_abs_error_after_move_mm"] = {
            "x": float(Ea[:, 0].max() * 1e3), "y": float(Ea[:, 1].max() * 1e3), "z": float(Ea[:, 2].max() * 1e3),
            "total": float(np.linalg.norm(E[after], axis=1).max() * 1e3),
        }
        summary["error_to_note_ratio"] = summary["max_abs_error_after_move_mm"]["total"] / (pan.layout.note_size * 1e3)
        summary["max_von_mises_MPa_by_link"] = [float(np.max(flex[f"stress_vm_max:{link.name}"]) / 1e6) for link in arm.links]
        summary["first_frequencies_hz_at_start"] = [float(f) for f in (freqs if freqs is not None else [])]
        summary["first_frequencies_method"] = (
            "Richardson extrapolation (O(h^2)) of the study's mesh and one with twice the elements per link"
            if not quick else "the study's mesh")
        summary["max_joint_torque_flexible_Nm"] = [float(np.abs(flex[f"joint_torque:{n}"]).max()) for n in names]
        deviation = np.abs(np.linalg.norm(rigid.delta, axis=1) - np.linalg.norm(delta_flex, axis=1))
        assert flex_other is not None
        tip_o = np.asarray(flex_other["point:tip"])
        E_other = rigid.delta - (tip_o - tip_o[0])
        E_static, E_undeformed = (E_other, E) if other_start == "static" else (E, E_other)
        tip_static = tip_o if other_start == "static" else tip_f
        summary["start_states"] = {
            "used_for_the_main_results": settings.start,
            "static_sag_of_the_tip_at_t0_mm": float(np.linalg.norm(tip_static[0] - rigid.tip[0]) * 1e3),
            "max_abs_error_after_move_mm": {
                "undeformed": float(np.linalg.norm(E_undeformed[after], axis=1).max() * 1e3),
                "static": float(np.linalg.norm(E_static[after], axis=1).max() * 1e3),
            },
        }
        summary["claim_greatest_deviation_at_minimum_acceleration"] = {
            "deviation": "| |delta_rigid| - |delta_flexible| | (the seed's Fig. 8)",
            **_claim_test(time, deviation, rigid.qdd, arm.move_time),
            "error_norm": _claim_test(time, np.linalg.norm(E, axis=1), rigid.qdd, arm.move_time),
            "error_norm_from_static_start": _claim_test(time, np.linalg.norm(E_static, axis=1), rigid.qdd, arm.move_time),
        }
        summary["flexible"].update({
            "elements_per_link": list(settings.elements_per_link), "time_step_s": settings.time_step,
            "rho_inf": settings.rho_inf, "steps": flex.stats.steps, "newton_iterations": flex.stats.newton_iterations,
            "max_joint_angle_tracking_error_rad": float(max(np.abs(flex[f"joint_angle:{n}"] - rigid.q[:, j]).max() for j, n in enumerate(names))),
        })

    with atomic_output_dir(out_dir) as work:
        def save(fig: Any, name: str) -> None:
            save_figure(fig, work / name, dpi=110)

        save(pp.plot_tip_displacement(time, rigid.delta, delta_flex, move_time=arm.move_time), "tip_displacement.png")
        save(pp.plot_joint_torques(time, rigid.torque, rigid.qdd, names, move_time=arm.move_time,
                                   flexible_torques=None if flex is None else np.column_stack([flex[f"joint_torque:{n}"] for n in names])),
             "joint_torques.png")
        save(pp.plot_pan(note_names, note_centres, note_normals, pan.placement.origin, pan.layout.rim_radius,
                         pan.layout.note_size, rigid.tip[: k_move + 1], highlight=(pan.start_note, pan.end_note),
                         base_origin=np.zeros(3), bowl_profile=_bowl_profile(pan)), "pan_layout.png")
        flex_points = None
        if flex is not None:
            flex_points = np.stack([np.broadcast_to(np.zeros(3), (len(time), 3))] + [np.asarray(flex[f"point:{link.name}.end"]) for link in arm.links], axis=1)
            flex_points = rigid.origins + GIF_EXAGGERATION * (flex_points - rigid.origins)
            assert E is not None
            save(pp.plot_error_planes(time, E, note_size=pan.layout.note_size, move_time=arm.move_time), "error_planes.png")
            centre, radial, circ, normal = _note_frame(pan, pan.end_note)
            after = time >= arm.move_time - 1e-12
            Et = np.column_stack([E[after] @ radial, E[after] @ circ])
            save(pp.plot_error_locus_on_note(Et, E[after] @ normal, note_size=pan.layout.note_size, note_name=pan.end_note), "error_locus_on_note.png")
            stresses = {link.name: np.asarray(flex[f"stress_vm_max:{link.name}"]) for link in arm.links}
            yield_stress = arm.links[0].material.yield_stress if arm.links[0].material is not None else None
            save(pp.plot_von_mises(time, stresses, move_time=arm.move_time, yield_stress=yield_stress), "von_mises.png")
        pp.animate_arm(work / "arm_motion.gif", time, rigid.origins, note_centres, pan.placement.origin, pan.layout.rim_radius,
                       flexible_points=flex_points, n_frames=12 if quick else 41, dpi=60 if quick else 80,
                       flexible_label=f"flexible arm (deflection x{GIF_EXAGGERATION:g})")
        header = ["time_s"] + [f"q_{n} [rad]" for n in names] + [f"tau_{n} [N m]" for n in names] + ["tip_x [m]", "tip_y [m]", "tip_z [m]"]
        cols = [time] + [rigid.q[:, j] for j in range(arm.n_joints)] + [rigid.torque[:, j] for j in range(arm.n_joints)] + [rigid.tip[:, k] for k in range(3)]
        if E is not None and delta_flex is not None:
            header += ["delta_flex_x [m]", "delta_flex_y [m]", "delta_flex_z [m]", "E_x [m]", "E_y [m]", "E_z [m]"]
            cols += [delta_flex[:, k] for k in range(3)] + [E[:, k] for k in range(3)]
        atomic_write_csv(work / "time_histories.csv", header, cols)
        if mesh:
            if flex is None:
                raise ModelError("--vtk / --animate: the percussion study's mesh outputs need its flexible analysis")
            from flexdyn.post.field_outputs import write_field_outputs

            summary["mesh_outputs"] = write_field_outputs(flex, work / "mesh", title=f"{arm.name} (nonlinear, {settings.start} start)",
                                                          **mesh)
        summary["runtime_s"] = _time.perf_counter() - start_clock
        atomic_write_json(work / "summary.json", summary)
        atomic_write_text(work / "report.md", _report(summary, arm, pan))
    return summary


def _fmt(values: Any, digits: int = 3) -> str:
    return ", ".join(f"{v:.{digits}g}" for v in values)


def _report(s: dict[str, Any], arm: SerialArm, pan: PanSetup) -> str:
    r = s["rigid"]
    lines = [
        "# Percussion robot (seed 001): rigid against flexible links",
        "",
        f"Model: `{s['model']}`. Move {pan.start_note} -> {pan.end_note} in {s['move_time_s']:g} s, joints then held, "
        f"run to {s['end_time_s']:g} s, gravity -z, no damping.",
        "",
        "## Rigid arm",
        "",
        f"- The rigid tip moves {r['tip_move_distance_mm']:.1f} mm (path length {r['tip_path_length_mm']:.1f} mm, peak speed "
        f"{r['max_tip_speed_m_s']:.2f} m/s); it starts {r['tip_start_to_note_mm'][pan.start_note]:.3f} mm from the centre of "
        f"{pan.start_note} and ends {r['tip_end_to_note_mm'][pan.end_note]:.3f} mm from that of {pan.end_note}.",
        f"- Height of the tip above the bowl during the move: {r['min_clearance_above_bowl_mm']:.2f} to "
        f"{r['max_clearance_above_bowl_mm']:.1f} mm."
        + (f" A negative height is below the bowl's surface: at t = {r['min_clearance_time_s']:.3f} s, "
           f"{1e3 * (s['move_time_s'] - r['min_clearance_time_s']):.0f} ms before the end of the move and "
           f"{r['min_clearance_to_end_note_mm']:.1f} mm from the centre of {pan.end_note}, the seed's joint laws bring the "
           "rigid tip in at a grazing angle that passes under the spherical bowl before rising to the note; a real "
           "stick would touch the bowl there, early. The study keeps the seed's laws and the pan placement (chosen so "
           "that the tip starts and ends on the note centres); a pan lower by that depth (the strikes then end that "
           "much short of the notes) or a joint law that lifts the tip before the strike would remove it." if r["min_clearance_above_bowl_mm"] < 0 else "")
        + f" The stick meets {pan.start_note} at "
        f"{r['stick_angle_to_note_normal_deg'][pan.start_note]:.1f} deg and {pan.end_note} at "
        f"{r['stick_angle_to_note_normal_deg'][pan.end_note]:.1f} deg from the note normal.",
        f"- Peak joint torques (RNEA, gravity included): {_fmt(s['max_joint_torque_Nm'])} N m for "
        f"{', '.join(law.name for law in arm.joint_laws)}; the independent Lagrangian computation agrees to "
        f"{r['max_abs_torque_difference_RNEA_vs_Lagrange_Nm']:.2e} N m.",
        "",
        "## Flexible arm",
        "",
    ]
    if not s["flexible"]["available"]:
        lines += [
            f"**Not computed**: {s['flexible']['reason']}. The seed's question (does flexibility spoil the strike?) and its",
            "claim about joint accelerations can therefore not be answered by this run; the rigid results above stand.",
            "",
        ]
        return "\n".join(lines)
    e = s["max_abs_error_after_move_mm"]
    ratio = s["error_to_note_ratio"]
    c = s["claim_greatest_deviation_at_minimum_acceleration"]
    half = s["note_size_mm"] / 2
    if ratio < 0.1:
        verdict = "does not spoil the strike: the error is negligible against the note"
    elif e["total"] < half:
        verdict = (f"does not spoil the strike, but the error is not negligible: the tip stays within {e['total']:.1f} mm of "
                   f"the note centre, {e['total'] / half * 100:.0f} % of the note's half-width of {half:.1f} mm")
    else:
        verdict = f"spoils the strike: the tip can leave the note (half-width {half:.1f} mm)"
    f = s["flexible"]
    g = s["start_states"]
    cm = c["error_norm_from_static_start"]
    lines += [
        f"Nonlinear 3D engine: geometrically exact beams, {f['elements_per_link']} elements per link, step "
        f"{f['time_step_s'] * 1e3:g} ms, generalized-alpha rho_inf = {f['rho_inf']:g}; {f['steps']} steps. Joint-angle "
        f"tracking error {f['max_joint_angle_tracking_error_rad']:.1e} rad.",
        "",
        f"- First natural frequencies at the start pose (joints locked): {_fmt(s['first_frequencies_hz_at_start'])} Hz "
        f"({s.get('first_frequencies_method', 'the study mesh')}).",
        f"- Positioning error after {s['move_time_s']:g} s, max |E|: x {e['x']:.3f} mm, y {e['y']:.3f} mm, z {e['z']:.3f} mm, "
        f"total {e['total']:.3f} mm, i.e. {ratio * 100:.2f} % of the {s['note_size_mm']:.0f} mm note.",
        f"- Peak von Mises stress per link: {_fmt(s['max_von_mises_MPa_by_link'])} MPa "
        f"(yield of the chosen 6061-T6: 276 MPa).",
        f"- Peak joint torques of the flexible model's drives: {_fmt(s['max_joint_torque_flexible_Nm'])} N m "
        "(the rigid ones above plus the elastic vibration the drives hold back).",
        f"- Start state: the main results start {g['used_for_the_main_results']} at rest. Under gravity the tip sags "
        f"{g['static_sag_of_the_tip_at_t0_mm']:.2f} mm statically; max |E| after the move is "
        f"{g['max_abs_error_after_move_mm']['undeformed']:.2f} mm from the undeformed start and "
        f"{g['max_abs_error_after_move_mm']['static']:.2f} mm from static equilibrium.",
        "",
        "## Answer to the seed's question",
        "",
        f"With these links the flexibility **{verdict}**. The largest positioning error after the move is "
        f"{e['total']:.2f} mm against a {s['note_size_mm']:.0f} mm note (ratio {ratio:.3f}); the seed, with its own (unknown) "
        "link sections, called the error negligible. The error grows like 1/E I of the links (see the "
        "percussion-rigid-limit validation case), so stiffer sections of the same mass shrink it.",
        "",
        "## The seed's claim: \"the greatest deviation occurs when joint accelerations are at their minimum\"",
        "",
        f"Deviation = {c['deviation']}. Its maximum over the run, {c['max_deviation_mm']:.3f} mm, occurs at "
        f"t = {c['t_max_deviation_s']:.4f} s, where the joint-acceleration norm is {c['joint_acceleration_norm_there_rad_s2']:.1f} rad/s^2 "
        f"(during the move the norm ranges from 0 at t = {c['t_min_joint_acceleration_during_move_s']:.3f} s to "
        f"{c['max_joint_acceleration_norm_rad_s2']:.1f} rad/s^2 at t = {c['t_max_joint_acceleration_during_move_s']:.3f} s; after "
        f"the move it is 0). During the move the largest deviation, {c['max_deviation_during_move_mm']:.3f} mm, is at "
        f"t = {c['t_max_deviation_during_move_s']:.4f} s (acceleration norm {c['joint_acceleration_norm_there_during_move_rad_s2']:.1f} rad/s^2); "
        f"at the instant of minimum acceleration the deviation is {c['deviation_at_min_acceleration_mm']:.3f} mm.",
        "",
        f"The same test on |E| of the run started from static equilibrium (no gravity release): maximum "
        f"{cm['max_deviation_mm']:.3f} mm at t = {cm['t_max_deviation_s']:.4f} s (acceleration norm "
        f"{cm['joint_acceleration_norm_there_rad_s2']:.1f} rad/s^2); during the move maximum {cm['max_deviation_during_move_mm']:.3f} mm at "
        f"t = {cm['t_max_deviation_during_move_s']:.4f} s; at the minimum-acceleration instant {cm['deviation_at_min_acceleration_mm']:.3f} mm.",
        "",
        _claim_verdict(c),
        "",
        f"Runtime of the study: {s.get('runtime_s', float('nan')):.1f} s.",
        "",
    ]
    return "\n".join(lines)


def _claim_verdict(c: dict[str, Any]) -> str:
    """Verdict on the seed's claim from the Fig. 8 deviation and the error of the run from static equilibrium."""
    def holds(d: dict[str, Any]) -> bool:
        # the peak during the move lies within 20 ms of the minimum-acceleration instant, or the
        # deviation there is at least 90 % of that peak
        near = abs(d["t_max_deviation_during_move_s"] - d["t_min_joint_acceleration_during_move_s"]) < 0.02
        return near or d["deviation_at_min_acceleration_mm"] >= 0.9 * d["max_deviation_during_move_mm"]

    fig8, motion = holds(c), holds(c["error_norm_from_static_start"])
    if fig8 and motion:
        head = "**The claim holds** for this arm: the deviation peaks when the joint accelerations are smallest."
    elif not fig8 and not motion:
        head = ("**The claim does not hold** for this arm: during the move the deviation peaks where the joint "
                "accelerations are large (the start of the move), not at their minimum in mid-move; from the "
                "undeformed and from the static start alike.")
    else:
        head = ("**The claim holds only in part**: " + ("the Fig. 8 deviation" if fig8 else "the error from the static start")
                + " peaks near minimum acceleration, the other (" + ("static start" if fig8 else "Fig. 8 deviation") + ") does not.")
    tail = ""
    if c["t_max_deviation_s"] > 0.238:
        tail = (" Over the whole run the largest deviation comes after the joints stop, where the accelerations are "
                "zero but have just jumped: it is the response to that jump.")
    return head + tail

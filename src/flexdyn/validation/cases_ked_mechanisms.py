"""Validation of KED on fast mechanisms (issue 11): the flexible-coupler four-bar and Simeon's
slider-crank (examples/flexible_fourbar.toml, examples/simeon_slider_crank.toml).

KED at its defaults is compared with the geometrically exact nonlinear method, converged in
elements (4 and 8 linear Reissner elements per segment, extrapolated at the measured order 2:
the peak changes by 0.047, 0.012, 0.003 mm from 4 to 8, 16, 32 elements per segment on the
four-bar, and the 4/8 extrapolation, 1.8515 mm, is within 0.02 % of the 32-element 1.8512 mm;
slider-crank 1.5967 against 1.5944 mm, 0.14 %) and step (10 sub-steps per output step; 20
change the peak by 1e-4 relative), and with Newmark on the same frozen matrices. The quantity is the coupler's (rod's) mid-span
deflection: the mid-span point's deviation, minus the mean of the end points', across the
rigid chord. The cases run up to just past the peak (four-bar 0.12 s, its peak at 0.10 s;
slider-crank 0.08 s, peak at 0.062 s; the full runs are in benchmarks/ked_mechanisms.py).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from flexdyn.ked.resolution import fastest_rate
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.model.mechanism import BeamMember, LoadCase, Mechanism
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.nonlinear.method import run as run_nonlinear
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.results import SimulationResult
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.validation.registry import Check, case

FloatArray = NDArray[np.float64]

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
#: (model, chord start, mid-span point, chord end, member, t_end of the validation case in s)
MECHANISMS = {
    "flexible_fourbar": ("B", "M", "C", "coupler", 0.12),
    "simeon_slider_crank": ("B", "M", "P", "rod", 0.08),
}


def midspan_deflection(result: SimulationResult, a: str, m: str, b: str) -> FloatArray:
    """Deviation of ``m`` minus the mean of ``a``'s and ``b``'s, across the rigid chord a-b, (n_t,) m."""
    s = result.signals
    e = s[f"rigid_point:{b}"] - s[f"rigid_point:{a}"]
    e = e / np.linalg.norm(e, axis=1)[:, None]
    d = s[f"deviation:{m}"] - 0.5 * (s[f"deviation:{a}"] + s[f"deviation:{b}"])
    return np.asarray(d[:, 1] * e[:, 0] - d[:, 0] * e[:, 1])


def load_example(name: str, t_end: float | None = None, elements: int | None = None) -> tuple[Mechanism, LoadCase]:
    """An issue-11 example, its members' elements per segment and its case's end time replaced."""
    mech = load_mechanism(EXAMPLES / f"{name}.toml")
    if elements is not None:
        bodies = tuple(dataclasses.replace(b, n_elements=elements) if isinstance(b, BeamMember) else b for b in mech.bodies)
        mech = dataclasses.replace(mech, bodies=bodies)
    case_obj = mech.case(None)
    if t_end is not None:
        case_obj = dataclasses.replace(case_obj, t_end=t_end)
        mech = dataclasses.replace(mech, cases={**mech.cases, case_obj.name: case_obj})
    return mech, case_obj


def nonlinear_reference(
    name: str, t_end: float | None, elements: tuple[int, int] = (4, 8), substeps: int = 10
) -> tuple[FloatArray, FloatArray, float, SimulationResult]:
    """Mid-span deflection of the nonlinear method extrapolated in elements (order 2), its time
    grid, the extrapolation's size relative to the peak (the reference's own error estimate),
    and the finer run itself."""
    a, m, b, _, _ = MECHANISMS[name]
    runs = []
    for n_el in elements:
        mech, case_obj = load_example(name, t_end, n_el)
        res = run_nonlinear(mech, case_obj, NonlinearOptions(substeps=substeps))
        runs.append((res, midspan_deflection(res, a, m, b)))
    (_, coarse), (fine_run, fine) = runs
    extrapolated = fine + (fine - coarse) / 3.0
    return fine_run.time, extrapolated, float(np.max(np.abs(fine - coarse)) / 3.0 / np.max(np.abs(extrapolated))), fine_run


def first_frequency(result: SimulationResult) -> float:
    """Lowest natural angular frequency along the run, rad/s."""
    return float(2 * np.pi * np.min(result.signals["frequency:1"]))


def ked_vs_nonlinear(name: str, t_end: float | None) -> list[Check]:
    a, m, b, member, _ = MECHANISMS[name]
    label = f"ked-{name.replace('_', '-')}"
    mech, case_obj = load_example(name, t_end)
    rigid = solve_rigid_motion(mech, case_obj.name)
    t_ref, d_ref, ref_error, nl = nonlinear_reference(name, t_end)
    ked = simulate_ked(mech, case_obj, rigid=rigid)
    d = midspan_deflection(ked, a, m, b)
    peak_ref = float(np.max(np.abs(d_ref)))
    d_at = np.interp(ked.time, t_ref, d_ref)
    seed = simulate_ked(mech, case_obj, KedOptions(geometric=False, frame="global", mode_cutoff=50.0, check="warn"), rigid=rigid)
    d_seed = midspan_deflection(seed, a, m, b)
    # KED leaves out the Coriolis coupling 2 Omega x z' of the member's frame, relative size
    # 2 Omega / omega_1 against the elastic force: a bound for the time history's difference
    omega_member = float(np.max(np.abs(rigid.body_state(member)[1][:, 2])))
    coriolis = 2.0 * omega_member / first_frequency(ked)
    # Newmark (average acceleration) on the same segments and matrices: the phase error
    # omega_1 T (omega_1 h)^2 / 12 over the run, plus the modes the modal run leaves to z_s,
    # whose dynamic part is below (1 / cutoff)^2 = 4e-4 of the deflection
    substeps = 20
    nm = simulate_ked(mech, case_obj, KedOptions(solver="newmark", substeps=substeps, n_segments=int(ked.meta["n_segments"]), check="off"), rigid=rigid)
    h = (case_obj.t_end - case_obj.t_start) / int(ked.meta["n_segments"]) / substeps
    w1 = first_frequency(ked)
    newmark_bound = w1 * (case_obj.t_end - case_obj.t_start) * (w1 * h) ** 2 / 12 + 4e-4
    d_nm = midspan_deflection(nm, a, m, b)
    # drive torque, KED (rigid + elastic inertia) and rigid against the nonlinear method's
    driver = next(iter(case_obj.drivers))
    tau_nl = np.asarray(nl.signals[f"joint_torque:{driver}"])
    tau_ked = np.interp(nl.time, ked.time, ked.signals[f"joint_torque:{driver}"])
    tau_rigid = np.interp(nl.time, rigid.time, rigid.motor_torque(driver))
    torque_ratio = float(np.max(np.abs(tau_ked - tau_nl)) / np.max(np.abs(tau_rigid - tau_nl)))
    return [
        # the elastic inertia KED adds must bring the drive torque closer to the nonlinear one
        Check(case=label, quantity="drive torque: max error KED / max error rigid, vs nonlinear (<= 1)", computed=torque_ratio, reference=0.0, tolerance=1.0, scale=1.0),
        # the change the extrapolation makes (the 8-element run's error estimate; the extrapolated
        # value is far better: 0.02 % / 0.14 % against 32 elements) must be well inside the 3 %
        # asked of KED: half of it
        Check(case=label, quantity="nonlinear reference: element-extrapolation change / peak", computed=ref_error, reference=0.0, tolerance=0.015, scale=1.0),
        Check(case=label, quantity="KED peak mid-span deflection vs nonlinear (issue 11: 3 %), m", computed=float(np.max(np.abs(d))), reference=peak_ref, tolerance=0.03),
        Check(case=label, quantity="KED max |d - d_nonlinear| / peak vs Coriolis bound 2 Omega/omega_1", computed=float(np.max(np.abs(d - d_at)) / peak_ref), reference=0.0, tolerance=coriolis, scale=1.0),
        # the seed's formulation (global axes, no geometric stiffness, here with the mode cut-off
        # so that it does not diverge) over-predicts; geometric stiffness must remove most of it
        Check(case=label, quantity="|peak error| with geometric stiffness / without (<= 0.5)", computed=abs(float(np.max(np.abs(d))) - peak_ref) / abs(float(np.max(np.abs(d_seed))) - peak_ref), reference=0.0, tolerance=0.5, scale=1.0),
        Check(case=label, quantity="KED self-check error estimate (<= its tolerance 0.01)", computed=float(ked.meta["error_estimate"]), reference=0.0, tolerance=0.01, scale=1.0),
        Check(case=label, quantity=f"Newmark (h = {h:.3g} s) on the same matrices: max |d - d_modal| / peak", computed=float(np.max(np.abs(d_nm - d)) / peak_ref), reference=0.0, tolerance=newmark_bound, scale=1.0),
    ]


@case("ked-flexible-fourbar")
def flexible_fourbar() -> list[Check]:
    """Four-bar with a slender steel coupler, crank run up to 100 rad/s: KED vs nonlinear and Newmark."""
    return ked_vs_nonlinear("flexible_fourbar", MECHANISMS["flexible_fourbar"][4])


@case("ked-simeon-slider-crank")
def simeon_slider_crank() -> list[Check]:
    """Simeon's slider-crank (crank 0.15 m at 150 rad/s, steel rod 0.30 m, 8 x 8 mm): KED vs
    nonlinear and Newmark."""
    return ked_vs_nonlinear("simeon_slider_crank", MECHANISMS["simeon_slider_crank"][4])


def segment_errors(name: str, segments: tuple[int, ...], reference_segments: int, t_end: float | None = None) -> list[float]:
    """Max mid-span deflection error / peak of KED with ``segments`` against ``reference_segments``."""
    a, m, b, _, _ = MECHANISMS[name]
    mech, case_obj = load_example(name, t_end)
    rigid = solve_rigid_motion(mech, case_obj.name)

    def deflection(n: int) -> FloatArray:
        return midspan_deflection(simulate_ked(mech, case_obj, KedOptions(n_segments=n, check="off"), rigid=rigid), a, m, b)

    ref = deflection(reference_segments)
    peak = float(np.max(np.abs(ref)))
    return [float(np.max(np.abs(deflection(n) - ref)) / peak) for n in segments]


@case("ked-segment-convergence")
def segment_convergence() -> list[Check]:
    """Simeon's slider-crank, 12, 25 and 50 segments against 300 (one per two grid intervals):
    the midpoint-held recursion converges at order 2 (observed order ``log2(e_N / e_2N)``
    within 2 +- 0.5: the segment counts do not halve exactly, 12 -> 25)."""
    errors = segment_errors("simeon_slider_crank", (12, 25, 50), 300)
    orders = [float(np.log2(errors[i] / errors[i + 1])) for i in range(len(errors) - 1)]
    return [
        Check(case="ked-segment-convergence", quantity=f"observed order {n1} -> {n2} segments", computed=p, reference=2.0, tolerance=0.25)
        for p, n1, n2 in zip(orders, (12, 25), (25, 50))
    ]

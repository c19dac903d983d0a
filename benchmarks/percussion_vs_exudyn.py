"""flexdyn's 3D nonlinear engine against Exudyn on the seed-001 percussion arm (issue 15).

    .venv/bin/python benchmarks/percussion_vs_exudyn.py [--repeats 3] [--quick]

The arm of ``examples/percussion_arm.toml`` (4 hollow aluminium links, cubic joint laws over
0.238 s then held, gravity -z, no damping, undeformed start at rest), 0.4 s, at the two
resolutions of the issue: elements (6, 1, 6, 3) at h = 0.5 ms and (24, 4, 24, 12) at
h = 0.125 ms. Exudyn is built from flexdyn's own discretisation (`System3D`: the same nodes,
section frames, element lengths, stiffnesses [EA, GAy, GAz, GJ, EIy, EIz], rotary inertias,
lumped masses and nodal gravity forces), with its 3D geometrically exact beam
(`ObjectBeamGeometricallyExact`, two nodes, Lie-group rotation-vector nodes
`NodeRigidBodyRotVecLG`: the element type closest to flexdyn's `beam3d`), each joint a
`GenericJoint` whose relative rotation about the joint axis follows the joint law through a
Python user function (index 3; the table counts those calls and estimates their Python cost),
generalized-alpha with rho_inf = 0.9 in both codes, modified Newton in both.

Both codes are timed interleaved in this process (median of ``--repeats``). Accuracy: max over
time of |tip - tip_ref| (mm), against a converged flexdyn reference (twice the finest element
count, half its step) and, as a cross-check, against Exudyn's own run at that resolution; the
same table gives flexdyn against Exudyn at equal resolution. Exudyn is optional
(``pip install flexdyn[bench]``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _exudyn_common import exudyn_settings, timed  # noqa: E402

from flexdyn.model.serial_loader import load_serial_arm  # noqa: E402
from flexdyn.nonlinear.serial_arm import FlexibleSettings, build_flexible_model  # noqa: E402
from flexdyn.nonlinear.spatial.rotations import log_so3  # noqa: E402
from flexdyn.nonlinear.spatial.simulate3d import simulate  # noqa: E402
from flexdyn.nonlinear.spatial.system3d import System3D  # noqa: E402

try:
    import exudyn as exu
    from exudyn import itemInterface as ei
except ImportError:  # pragma: no cover - optional
    exu = None

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "percussion_arm.toml"
T_END = 0.4
RHO_INF = 0.9
CASES = (((6, 1, 6, 3), 0.5e-3), ((24, 4, 24, 12), 0.125e-3))
# Exudyn's Newton: relative tolerance 1e-8 of the residual (its default) with an absolute floor:
# the arm starts at rest, where a relative test on a round-off residual never passes
EXU_ABS_TOL = 1e-6


def arm_model(elements: tuple[int, ...]) -> Any:
    arm = load_serial_arm(EXAMPLE, extra_tables=("pan", "flexible"))
    return build_flexible_model(arm, FlexibleSettings(elements_per_link=elements))


def flexdyn_run(elements: tuple[int, ...], dt: float) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """Times (s), tip positions (n_t, 3) m and solver counters of flexdyn's run."""
    res = simulate(arm_model(elements), t_end=T_END, dt=dt)
    st = res.stats
    return np.asarray(res.time), np.asarray(res["point:tip"]), {
        "it/step": st.newton_iterations / st.steps, "LU/step": st.factorizations / st.steps}


def _section_inertia(system: System3D) -> np.ndarray:
    """[rhoA, rhoJ, rhoIy, rhoIz] of every element, as System3D computes its mass."""
    out = np.empty((len(system.L0), 4))
    for beam in system.model.beams:
        p = beam.props
        rj = p.rhoJ if p.rhoJ > 0 else p.rhoIy + p.rhoIz
        out[system.beam_elements[beam.name]] = (p.rhoA, rj, p.rhoIy, p.rhoIz)
    return out


def exudyn_run(elements: tuple[int, ...], dt: float, *, sparse: bool) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """The same discretised arm in Exudyn (documented Python API); see the module docstring."""
    system = System3D(arm_model(elements))
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(ei.ObjectGround())
    nodes = [mbs.AddNode(ei.NodeRigidBodyRotVecLG(referenceCoordinates=list(system.x0[k]) + list(log_so3(system.R0[k]))))
             for k in range(system.n_nodes)]
    rho = _section_inertia(system)
    calls = [0]  # Python calls of the joint-law user functions (Exudyn calls back per evaluation)
    for e, (i, j) in enumerate(system.conn):
        sec = exu.BeamSection()
        sec.stiffnessMatrix = np.diag(np.concatenate((system.CG[e], system.CK[e])))
        sec.massPerLength = float(rho[e, 0])
        sec.inertia = np.diag(rho[e, 1:])
        mbs.AddObject(ei.ObjectBeamGeometricallyExact(nodeNumbers=[nodes[i], nodes[j]], length=float(system.L0[e]),
                                                      sectionData=sec))
    for pm in system.model.point_masses:  # the lumped motor masses (no rotary inertia in this arm)
        assert pm.inertia == 0.0, pm
        node = int(system.beam_nodes[pm.at.body][0 if pm.at.end == "start" else -1])
        mbs.AddObject(ei.ObjectMassPoint(nodeNumber=nodes[node], mass=pm.mass))
    for k in range(system.n_nodes):  # gravity as flexdyn's nodal forces M g (consistent mass, point masses)
        f = system.f_gravity[6 * k:6 * k + 3]
        if np.any(f != 0.0):
            mbs.AddLoad(ei.LoadForceVector(markerNumber=mbs.AddMarker(ei.MarkerNodePosition(nodeNumber=nodes[k])),
                                           loadVector=list(f)))
    for jc in system.joints:
        assert jc.kind == "revolute" and jc.signal is not None, jc.name
        p = system.x0[jc.node_b] + system.R0[jc.node_b] @ jc.d_b
        n = system.R0[jc.node_b] @ jc.n_b
        u = system.R0[jc.node_b] @ jc.u_b
        A = np.column_stack((u, np.cross(n, u), n))  # joint frame, z along the axis
        # marker frames = the joint frame, given in each node's (or the ground's) frame
        if jc.node_a is None:
            m0 = mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=ground, localHT=exu.HT(rotation=A, translation=p)))
        else:
            m0 = mbs.AddMarker(ei.MarkerNodeRigid(nodeNumber=nodes[jc.node_a], localHT=exu.HT(
                rotation=system.R0[jc.node_a].T @ A, translation=system.R0[jc.node_a].T @ (p - system.x0[jc.node_a]))))
        m1 = mbs.AddMarker(ei.MarkerNodeRigid(nodeNumber=nodes[jc.node_b], localHT=exu.HT(
            rotation=system.R0[jc.node_b].T @ A, translation=system.R0[jc.node_b].T @ (p - system.x0[jc.node_b]))))
        law = jc.signal

        def offset(mbs_: Any, t: float, item: int, params: Any, law: Any = law) -> list[float]:
            calls[0] += 1
            return [0.0, 0.0, 0.0, 0.0, 0.0, float(law(t)[0])]

        mbs.AddObject(ei.ObjectJointGeneric(markerNumbers=[m0, m1], constrainedAxes=[1] * 6, offsetUserFunction=offset))
    tip = int(system.beam_nodes[system.model.beams[-1].name][-1])
    sensor = mbs.AddSensor(ei.SensorNode(nodeNumber=nodes[tip], outputVariableType=exu.OutputVariableType.Position,
                                         storeInternal=True, writeToFile=False))
    mbs.Assemble()
    ss = exudyn_settings(exu, t_end=T_END, dt=dt, rho_inf=RHO_INF, modified_newton=True, abs_tol=EXU_ABS_TOL,
                         sparse=sparse)
    exu.SolveDynamic(mbs, ss)
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    return data[:, 0], data[:, 1:4], {"user-function calls": float(calls[0])}


def tip_error(t: np.ndarray, tip: np.ndarray, t_ref: np.ndarray, tip_ref: np.ndarray) -> float:
    """max over the reference's times of |tip - tip_ref| (m), ``tip`` interpolated linearly."""
    on = np.column_stack([np.interp(t_ref, t, tip[:, k]) for k in range(3)])
    return float(np.linalg.norm(on - tip_ref, axis=1).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="only the coarse case, the fine one as the reference")
    ap.add_argument("--case", nargs=2, metavar=("ELEMENTS", "H_MS"), default=None,
                    help="one case instead of the issue's two, e.g. '48,8,48,24 0.0625' (the 128-element arm); "
                         "its accuracy is then given against the issue's fine case (24,4,24,12 at 0.125 ms) and "
                         "flexdyn against Exudyn at equal resolution")
    args = ap.parse_args()
    have_exu = exu is not None
    if not have_exu:
        print("Exudyn is not installed (pip install flexdyn[bench]): flexdyn figures only")
    t0 = time.perf_counter()
    flexdyn_run((1, 1, 1, 1), 4e-3)  # load the compiled kernels (numba cache) outside the timings
    print(f"one-time start-up of the compiled kernels (cached): {time.perf_counter() - t0:.2f} s")
    cases = CASES[:1] if args.quick else CASES
    if args.case is not None:
        cases = ((tuple(int(n) for n in args.case[0].split(",")), float(args.case[1]) * 1e-3),)
    # the Python side of one Exudyn joint-law callback (the C++/Python crossing not included)
    law = System3D(arm_model((1, 1, 1, 1))).joints[0].signal
    assert law is not None
    c0 = time.perf_counter()
    for k in range(20000):
        [0.0, 0.0, 0.0, 0.0, 0.0, float(law(1e-5 * k)[0])]
    callback_cost = (time.perf_counter() - c0) / 20000
    fine_el, fine_dt = (CASES[-1] if args.quick or args.case is not None
                        else (tuple(2 * n for n in CASES[-1][0]), CASES[-1][1] / 2))
    c0 = time.perf_counter()
    ref = flexdyn_run(fine_el, fine_dt)
    print(f"reference: flexdyn, elements {fine_el}, h = {fine_dt * 1e3:g} ms ({time.perf_counter() - c0:.1f} s)")
    ref_ex = None
    if have_exu:
        c0 = time.perf_counter()
        ref_ex = exudyn_run(fine_el, fine_dt, sparse=True)
        print(f"cross-check: Exudyn, same resolution ({time.perf_counter() - c0:.1f} s); flexdyn vs Exudyn there: "
              f"{tip_error(ref_ex[0], ref_ex[1], ref[0], ref[1]) * 1e3:.2e} mm")
    deviation = float(np.linalg.norm(ref[1] - ref[1][0], axis=1).max())
    print(f"tip travel (max |tip - tip(0)|): {deviation * 1e3:.1f} mm\n")
    print("| elements | h ms | code | wall s (median) | min / max | CPU s | tip error mm (vs flexdyn ref) | "
          "(vs Exudyn ref) | flexdyn vs Exudyn, same resolution mm | notes |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for elements, dt in cases:
        sparse = sum(elements) > 20
        runs: dict[str, list[tuple[float, float]]] = {"flexdyn": [], "Exudyn": []}
        outs: dict[str, Any] = {}
        for _ in range(args.repeats):  # interleaved: both codes see the same machine load
            t, outs["flexdyn"] = timed(lambda: flexdyn_run(elements, dt))
            runs["flexdyn"].append(t)
            if have_exu:
                t, outs["Exudyn"] = timed(lambda: exudyn_run(elements, dt, sparse=sparse))
                runs["Exudyn"].append(t)
        med = {}
        for code, ts in runs.items():
            if not ts:
                continue
            tt, tip, info = outs[code]
            wall, cpu = [x[0] for x in ts], [x[1] for x in ts]
            med[code] = statistics.median(wall)
            e_ref = tip_error(tt, tip, ref[0], ref[1]) * 1e3
            e_ex = tip_error(tt, tip, ref_ex[0], ref_ex[1]) * 1e3 if ref_ex is not None else float("nan")
            other = outs.get("Exudyn" if code == "flexdyn" else "flexdyn")
            same = tip_error(tt, tip, other[0], other[1]) * 1e3 if other is not None else float("nan")
            notes = ", ".join(f"{k} {v:.2f}" for k, v in info.items())
            if code == "Exudyn":
                n_calls = info["user-function calls"]
                notes = (f"modified Newton, {'EigenSparse' if sparse else 'dense'} LU; {n_calls:.0f} Python calls of the "
                         f"joint laws, ~{n_calls * callback_cost:.2f} s")
            print(f"| {elements} | {dt * 1e3:g} | {code} | {med[code]:.2f} | {min(wall):.2f} / {max(wall):.2f} | "
                  f"{statistics.median(cpu):.2f} | {e_ref:.4f} | {e_ex:.4f} | {same:.1e} | {notes} |")
        if "Exudyn" in med:
            print(f"| {elements} | {dt * 1e3:g} | **ratio flexdyn / Exudyn (wall)** | **{med['flexdyn'] / med['Exudyn']:.2f}** "
                  "| | | | | | |")


if __name__ == "__main__":
    main()

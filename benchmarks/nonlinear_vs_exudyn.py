"""flexdyn's nonlinear engine against Exudyn on the planar benchmark mechanisms (issue 15).

    .venv/bin/python benchmarks/nonlinear_vs_exudyn.py [--family slider-crank|fourbar|all]
        [--repeats 3] [--quick]

For each family: the same element type (planar geometrically exact beam, linear interpolation,
one-point integration: flexdyn `beam2d`, Exudyn `ObjectBeamGeometricallyExact2D`), the same
element count and step, rho_inf = 0.9 in both. flexdyn and Exudyn are timed interleaved in the
same run (median of ``--repeats``) and the ratio flexdyn / Exudyn printed. Accuracy: the
transverse deflection of the flexible member's midpoint from the chord between its ends, max over
time of the difference to a converged reference (Exudyn with 4x the elements and half the step:
the element converges as 1/n^2 and the scheme as h^2, so the reference is ~1/16 of the
benchmark's element error away from the converged solution). Exudyn is optional
(``pip install flexdyn[bench]``); without it only flexdyn's figures are printed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _exudyn_common import exudyn_settings, timed  # noqa: E402
from _mechanisms2d import (  # noqa: E402
    FourBar, SliderCrank, fourbar_flexdyn, slider_crank_flexdyn, slider_crank_initial_velocity,
)

from flexdyn.nonlinear.integrator import simulate_problem  # noqa: E402
from flexdyn.nonlinear.simulate import build_system  # noqa: E402

try:
    import exudyn as exu
    from exudyn import itemInterface as ei
except ImportError:  # pragma: no cover - optional
    exu = None

RHO_INF = 0.9
ABS_TOL = 1e-5  # N per coordinate, Exudyn's residual floor


def midpoint_deflection(pa: np.ndarray, pm: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """Signed distance (m) of the midpoint ``pm`` from the chord ``pa``-``pb`` (n_t, 2 each)."""
    ch = pb - pa
    n = np.column_stack((-ch[:, 1], ch[:, 0])) / np.linalg.norm(ch, axis=1)[:, None]
    return np.sum((pm - 0.5 * (pa + pb)) * n, axis=1)


# ---- flexdyn ------------------------------------------------------------------------------------
def flexdyn_run(family: str, n_el: int, dt: float, reuse_steps: int = 4) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """flexdyn's run: its default modified Newton (a factorised matrix serves up to 4 steps,
    refreshed when an iteration contracts poorly), or full Newton with ``reuse_steps = 0``."""
    if family == "slider-crank":
        sc = SliderCrank()
        system = build_system(slider_crank_flexdyn(sc, n_el))
        system.initial_velocity = slider_crank_initial_velocity(sc, system)
        beam, t_end = "rod", sc.t_end
    else:
        fb = FourBar()
        system = build_system(fourbar_flexdyn(fb, n_el))
        beam, t_end = "coupler", fb.t_end
    traj = simulate_problem(system, t_end=t_end, dt=dt, rho_inf=RHO_INF, reuse_steps=reuse_steps)
    q = np.asarray(traj.q)
    nodes = system.beam_nodes[beam]
    pts = [q[:, 3 * k: 3 * k + 2] for k in (nodes[0], nodes[len(nodes) // 2], nodes[-1])]
    st = traj.stats
    return traj.time, midpoint_deflection(*pts), {"iterations/step": st.newton_iterations / st.steps,
                                                   "factorizations/step": st.factorizations / st.steps}


# ---- Exudyn ---------------------------------------------------------------------------------------
def _exudyn_beam(mbs: Any, start: np.ndarray, end: np.ndarray, n_el: int, section: Any,
                 velocity: Callable[[float], tuple[float, float, float]] | None = None) -> list[int]:
    """Nodes (NodeRigidBody2D) and ObjectBeamGeometricallyExact2D elements of a straight beam."""
    p = section.properties()
    ang = float(np.arctan2(end[1] - start[1], end[0] - start[0]))
    L = float(np.linalg.norm(end - start)) / n_el
    nodes = []
    for i in range(n_el + 1):
        x = start + (end - start) * i / n_el
        v = velocity(i / n_el) if velocity is not None else (0.0, 0.0, 0.0)
        nodes.append(mbs.AddNode(ei.NodeRigidBody2D(referenceCoordinates=[float(x[0]), float(x[1]), ang],
                                                    initialVelocities=list(v))))
    for i in range(n_el):
        mbs.AddObject(ei.ObjectBeamGeometricallyExact2D(
            nodeNumbers=[nodes[i], nodes[i + 1]], length=L, massPerLength=p.rhoA, crossSectionInertia=p.rhoIz,
            bendingStiffness=p.EIz, axialStiffness=p.EA, shearStiffness=p.GAy, includeReferenceRotations=True))
    return nodes


def _exudyn_rigid_bar(mbs: Any, centre: np.ndarray, angle: float, mass: float, inertia: float,
                      velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[int, int]:
    n = mbs.AddNode(ei.NodeRigidBody2D(referenceCoordinates=[float(centre[0]), float(centre[1]), angle],
                                       initialVelocities=list(velocity)))
    b = mbs.AddObject(ei.ObjectRigidBody2D(mass=mass, inertia=inertia, nodeNumber=n))
    return n, b


def _pin(mbs: Any, m0: int, m1: int) -> None:
    mbs.AddObject(ei.ObjectJointRevolute2D(markerNumbers=[m0, m1]))


def _body_point(mbs: Any, body: int, local: tuple[float, float]) -> int:
    return int(mbs.AddMarker(ei.MarkerBodyPosition(bodyNumber=body, localPosition=[local[0], local[1], 0.0])))


def _node_point(mbs: Any, node: int) -> int:
    return int(mbs.AddMarker(ei.MarkerNodePosition(nodeNumber=node)))


def exudyn_run(family: str, n_el: int, dt: float, *, modified_newton: bool = False
               ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """The same model in Exudyn (documented Python API), generalized-alpha, index 3."""
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(ei.ObjectGround())
    g_node = mbs.AddNode(ei.NodePointGround())
    g_coord = mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=g_node, coordinate=0))
    if family == "slider-crank":
        sc = SliderCrank()
        r, L = sc.crank, sc.rod
        n_crank, b_crank = _exudyn_rigid_bar(mbs, np.zeros(2), 0.0, sc.crank_mass, sc.crank_mass * r**2 / 3.0,
                                             (0.0, 0.0, sc.omega))
        w_rod = -sc.omega * r / L
        nodes = _exudyn_beam(mbs, np.array([r, 0.0]), np.array([r + L, 0.0]), n_el, sc.section,
                             lambda s: (0.0, sc.omega * r + w_rod * L * s, w_rod))
        n_sl, b_sl = _exudyn_rigid_bar(mbs, np.array([r + L, 0.0]), 0.0, sc.slider_mass, 1e-6)
        _pin(mbs, _body_point(mbs, ground, (0.0, 0.0)), _body_point(mbs, b_crank, (0.0, 0.0)))
        # the crank turns at the constant omega: a velocity-level coordinate constraint
        mbs.AddObject(ei.ObjectConnectorCoordinate(
            markerNumbers=[g_coord, mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=n_crank, coordinate=2))],
            offset=sc.omega, velocityLevel=True))
        _pin(mbs, _body_point(mbs, b_crank, (r, 0.0)), _node_point(mbs, nodes[0]))
        _pin(mbs, _node_point(mbs, nodes[-1]), _body_point(mbs, b_sl, (0.0, 0.0)))
        for coord in (1, 2):  # the slider block on the x axis, not rotating
            mbs.AddObject(ei.ObjectConnectorCoordinate(markerNumbers=[
                g_coord, mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=n_sl, coordinate=coord))]))
        t_end = sc.t_end
    else:
        fb = FourBar()
        O, A, B, D = fb.points()
        mc, Jc = fb.bar_mass(fb.crank)
        mr, Jr = fb.bar_mass(fb.rocker)
        ang_c = float(np.arctan2(A[1] - O[1], A[0] - O[0]))
        ang_r = float(np.arctan2(B[1] - D[1], B[0] - D[0]))
        n_crank, b_crank = _exudyn_rigid_bar(mbs, 0.5 * (O + A), ang_c, mc, Jc)
        n_rock, b_rock = _exudyn_rigid_bar(mbs, 0.5 * (D + B), ang_r, mr, Jr)
        nodes = _exudyn_beam(mbs, A, B, n_el, fb.section)
        hc, hr = 0.5 * fb.crank, 0.5 * fb.rocker
        _pin(mbs, _body_point(mbs, ground, (float(O[0]), float(O[1]))), _body_point(mbs, b_crank, (-hc, 0.0)))
        _pin(mbs, _body_point(mbs, b_crank, (hc, 0.0)), _node_point(mbs, nodes[0]))
        _pin(mbs, _node_point(mbs, nodes[-1]), _body_point(mbs, b_rock, (hr, 0.0)))
        _pin(mbs, _body_point(mbs, ground, (float(D[0]), float(D[1]))), _body_point(mbs, b_rock, (-hr, 0.0)))
        drive = fb.drive()

        def crank_angle(mbs_: Any, t: float, item: int, offset: float) -> float:
            return drive(t)[0]

        mbs.AddObject(ei.ObjectConnectorCoordinate(
            markerNumbers=[g_coord, mbs.AddMarker(ei.MarkerNodeCoordinate(nodeNumber=n_crank, coordinate=2))],
            offsetUserFunction=crank_angle))
        t_end = fb.t_end
    sensors = [mbs.AddSensor(ei.SensorNode(nodeNumber=nodes[k], outputVariableType=exu.OutputVariableType.Position,
                                           storeInternal=True, writeToFile=False))
               for k in (0, len(nodes) // 2, len(nodes) - 1)]
    mbs.Assemble()
    # the four-bar starts at rest: Exudyn's relative residual test never passes on a round-off
    # residual (~1e-9 N on a 1e7 N axial stiffness), so an absolute floor is needed
    ss = exudyn_settings(exu, t_end=t_end, dt=dt, rho_inf=RHO_INF, modified_newton=modified_newton, abs_tol=ABS_TOL)
    exu.SolveDynamic(mbs, ss)
    data = [np.asarray(mbs.GetSensorStoredData(s)) for s in sensors]
    t = data[0][:, 0]
    pts = [d[:, 1:3] for d in data]
    return t, midpoint_deflection(*pts), {}


SETTINGS = {"slider-crank": (16, 1e-5), "fourbar": (16, 2e-5)}


def family(name: str, repeats: int, quick: bool) -> None:
    n_el, dt = SETTINGS[name]
    if quick:
        n_el, dt = n_el // 2, dt * 4
    have_exu = exu is not None
    print(f"\n### {name}: {n_el} elements, h = {dt:g} s, rho_inf = {RHO_INF}\n")
    ref = None
    if have_exu:
        n_ref, dt_ref = 4 * n_el, dt / 2
        w_ref_t, w_ref, _ = exudyn_run(name, n_ref, dt_ref)
        ref = (w_ref_t, w_ref, f"Exudyn, {n_ref} elements, h = {dt_ref:g} s")
    t_fx, t_fxf, t_ex, t_exm = [], [], [], []
    out_fx = out_fxf = out_ex = out_exm = None
    for _ in range(repeats):  # interleaved: both codes see the same machine load
        t, out_fx = timed(lambda: flexdyn_run(name, n_el, dt))
        t_fx.append(t)
        t, out_fxf = timed(lambda: flexdyn_run(name, n_el, dt, reuse_steps=0))
        t_fxf.append(t)
        if have_exu:
            t, out_ex = timed(lambda: exudyn_run(name, n_el, dt))
            t_ex.append(t)
            t, out_exm = timed(lambda: exudyn_run(name, n_el, dt, modified_newton=True))
            t_exm.append(t)
    assert out_fx is not None
    tf, wf, info = out_fx
    amp = float(np.abs(wf).max())
    print(f"midpoint deflection: max |w| = {amp * 1e3:.4f} mm (flexdyn)")
    assert out_fxf is not None
    rows = [("flexdyn (modified Newton, default)", t_fx, wf, tf, info),
            ("flexdyn (full Newton)", t_fxf, out_fxf[1], out_fxf[0], out_fxf[2])]
    if have_exu:
        assert out_ex is not None and out_exm is not None
        rows.append(("Exudyn (full Newton)", t_ex, out_ex[1], out_ex[0], {}))
        rows.append(("Exudyn (modified Newton)", t_exm, out_exm[1], out_exm[0], {}))
    print("| code | wall s (median) | min / max | CPU s (median) | max abs(w - w_ref) mm | / max abs(w) | notes |")
    print("|---|---|---|---|---|---|---|")
    for label, ts, w, tt, extra in rows:
        if ref is not None:
            err = float(np.abs(np.interp(ref[0], tt, w) - ref[1]).max())
            acc = f"{err * 1e3:.4f} | {err / amp:.2e}"
        else:
            acc = "- | -"
        notes = ", ".join(f"{k} {v:.2f}" for k, v in extra.items())
        wall = [x[0] for x in ts]
        cpu = [x[1] for x in ts]
        print(f"| {label} | {statistics.median(wall):.2f} | {min(wall):.2f} / {max(wall):.2f} | "
              f"{statistics.median(cpu):.2f} | {acc} | {notes} |")
    if have_exu:
        assert out_ex is not None
        med = {k: (statistics.median(x[0] for x in v), statistics.median(x[1] for x in v))
               for k, v in (("fx", t_fx), ("fxf", t_fxf), ("ex", t_ex), ("exm", t_exm))}
        print(f"\nratios flexdyn / Exudyn, wall (CPU), like with like: modified Newton "
              f"{med['fx'][0] / med['exm'][0]:.2f} ({med['fx'][1] / med['exm'][1]:.2f}), full Newton "
              f"{med['fxf'][0] / med['ex'][0]:.2f} ({med['fxf'][1] / med['ex'][1]:.2f}); flexdyn's default against "
              f"Exudyn's full Newton {med['fx'][0] / med['ex'][0]:.2f} ({med['fx'][1] / med['ex'][1]:.2f})")
        ratio = med["fx"][0] / min(med["ex"][0], med["exm"][0])
        same = float(np.abs(np.interp(tf, out_ex[0], out_ex[1]) - wf).max())  # type: ignore[index]
        print(f"ratio flexdyn / best Exudyn (wall) = {ratio:.2f}; flexdyn vs Exudyn at the same resolution: "
              f"max difference {same * 1e3:.2e} mm ({same / amp:.1e} of max |w|: the same element); "
              f"reference: {ref[2] if ref else '-'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--family", choices=("slider-crank", "fourbar", "all"), default="all")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="half the elements, 4x the step (a smoke test)")
    args = ap.parse_args()
    if exu is None:
        print("Exudyn is not installed (pip install flexdyn[bench]): flexdyn figures only")
    t0 = time.perf_counter()
    flexdyn_run("slider-crank", 2, 1e-3)  # load the compiled kernels (numba cache) outside the timings
    print(f"one-time start-up of the compiled kernels (cached): {time.perf_counter() - t0:.2f} s")
    for name in (("slider-crank", "fourbar") if args.family == "all" else (args.family,)):
        family(name, args.repeats, args.quick)


if __name__ == "__main__":
    main()

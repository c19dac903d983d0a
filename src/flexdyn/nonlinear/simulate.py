"""Public entry points of the nonlinear engine.

``build_system(model)``  discretise a `FlexibleSystem` (2D: `System2D`; 3D: the spatial engine's
`System3D`, `flexdyn.nonlinear.spatial`, to which 3D models are handed throughout).
``simulate(model, t_end=..., dt=...)``  integrate and return a `SimulationResult` (method
``"nonlinear"``) with the signals

- ``joint_angle:<joint>`` (rad) and ``joint_velocity:<joint>`` (rad/s) of every revolute joint
  (relative rotation of ``b`` about the joint axis since the initial pose);
- ``joint_torque:<joint>`` (N m) of every driven joint: the applied torque, or the torque the
  drive must deliver to follow a prescribed angle;
- ``point:<output>`` (n_t, dim) m for every `PointOutput`;
- ``section_force:<probe>``, ``stress_vm:<probe>`` (Pa), ``stress_normal_max:<probe>`` (Pa) for
  every `StressProbe` (``stress_*`` need the beam's section);
- ``stress_vm_max:<beam>`` (Pa), the maximum over the beam's element midpoints and stress points,
  for beams that have a section.

``simulate_trajectory`` returns the raw states as well, for custom post-processing.
``solve_static(model)`` solves the static equilibrium under the loads (and gravity) at ``t``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.fem.stress import section_stresses
from flexdyn.nonlinear.fields import system_fields
from flexdyn.nonlinear.given_state import part_states
from flexdyn.model.flexible import AppliedTorque, FlexibleSystem, PrescribedAngle
from flexdyn.nonlinear.integrator import Trajectory, simulate_problem
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.nonlinear.stress import interpolate_along
from flexdyn.results import SimulationResult

FloatArray = NDArray[np.float64]


def build_system(model: FlexibleSystem) -> Any:
    """The discretised system for ``model``: `System2D`, or the spatial engine's `System3D`."""
    if model.dim == 2:
        from flexdyn.nonlinear.system2d import System2D

        return System2D(model)
    from flexdyn.nonlinear.spatial.system3d import System3D

    return System3D(model)


def simulate_trajectory(
    model: FlexibleSystem,
    *,
    t_end: float,
    dt: float,
    options: NonlinearOptions | None = None,
    system: Any = None,
    progress: bool = False,
    **given: Any,
) -> tuple[Any, Any]:
    """Integrate ``model``; return ``(system, trajectory)`` (see `simulate` for the arguments).
    A 3D model goes to the spatial engine (`flexdyn.nonlinear.spatial`), with every option."""
    opts = NonlinearOptions.of(options, given)
    if model.dim == 3:
        from flexdyn.nonlinear.spatial.simulate3d import simulate_trajectory as simulate_trajectory_3d


        return simulate_trajectory_3d(model, t_end=t_end, dt=dt, options=opts, system=system, progress=progress)
    start = opts.start(("undeformed", "static", "given"), "undeformed", "2D models")
    sys_ = system if system is not None else build_system(model)
    if start == "given":
        from flexdyn.nonlinear.given_state import apply_state_file

        assert opts.state_file is not None
        apply_state_file(sys_, opts.state_file)
    elif start == "static":
        # at rest in static equilibrium under gravity and the loads at t = 0 (joints at their
        # prescribed angles); a model with a free joint has none and raises SolverError
        from flexdyn.nonlinear.quasi_static import quasi_static_start

        quasi_static_start(sys_, 0.0)
    traj = simulate_problem(sys_, t_end=t_end, dt=dt, rho_inf=opts.rho(), output_every=opts.output_every or 1,
                            progress=progress, **opts.integrator_arguments(2))
    return sys_, traj


def simulate(
    model: FlexibleSystem,
    *,
    t_end: float,
    dt: float,
    options: NonlinearOptions | None = None,
    progress: bool = False,
    **given: Any,
) -> SimulationResult:
    """Simulate ``model`` from rest in its reference configuration to ``t_end`` (s).

    Parameters
    ----------
    t_end, dt
        End time and nominal step, s.
    options, **given
        `NonlinearOptions` and/or its fields as keywords: ``rho_inf`` (spectral radius at
        infinite frequency, default 0.9: damps the stiff axial modes, leaves the low bending
        modes essentially undamped), ``newton_tol``, ``max_iterations``, ``max_halvings``,
        ``output_every``, ``reuse_steps``; for 3D models also ``lambda_tol`` (a 2D model
        refuses it) and ``initial_state="static"``; 2D: ``state_file`` (a given start;
        `flexdyn.model.state_file`) (see `flexdyn.nonlinear.spatial.simulate3d.simulate`, which
        3D models are handed to).
    progress
        Show a progress bar (tqdm, on stderr).

    Raises
    ------
    SolverError
        If Newton fails even after step halving; the message names time, step, residual and the
        element or joint of the largest residual.
    ModelError
        For an unknown or bad option.
    """
    opts = NonlinearOptions.of(options, given)
    if model.dim == 3:
        from flexdyn.nonlinear.spatial.simulate3d import simulate as simulate_3d

        return simulate_3d(model, t_end=t_end, dt=dt, options=opts, progress=progress)
    sys_, traj = simulate_trajectory(model, t_end=t_end, dt=dt, options=opts, progress=progress)
    res = result_from_trajectory(model, sys_, traj)
    res.meta.update({"dt_s": dt, "rho_inf": opts.rho(), "newton_tol": opts.newton_tol,
                     "start": opts.start(("undeformed", "static", "given"), "undeformed", "2D models")})
    return res


def cylinder_signals(model: FlexibleSystem, system: Any, q_positions: Any, qs: Any, vs: FloatArray, times: FloatArray,
                     lam: FloatArray) -> tuple[dict[str, FloatArray], dict[str, str]]:
    """``cylinder_force:<c>`` (N, tension positive) and ``cylinder_length:<c>`` (m) of every
    compliant cylinder and distance constraint (its multiplier is its force); ``q_positions`` is
    the history in the form ``system.anchor_positions`` takes, ``qs`` the configurations one by one."""
    signals: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    for dc in model.distances:
        pb = system.anchor_positions(q_positions, dc.b)
        pa = system.anchor_positions(q_positions, dc.a) if dc.a is not None else np.asarray(dc.ground_point)[None, :]
        signals[f"cylinder_length:{dc.name}"] = np.linalg.norm(pb - pa, axis=1)
        signals[f"cylinder_force:{dc.name}"] = np.asarray(lam)[:, system.distance_rows[dc.name]]
        units[f"cylinder_length:{dc.name}"], units[f"cylinder_force:{dc.name}"] = "m", "N"
    if not model.cylinders:
        return signals, units
    history = getattr(system, "spring_force_history", None)  # the planar system's: every state at once
    if history is not None:
        forces = np.asarray(history(np.asarray(qs), np.asarray(vs), times))
    else:
        forces = np.array([system.spring_forces(q, v, float(t))[3] for q, v, t in zip(qs, vs, times)])
    for i, cy in enumerate(model.cylinders):
        pb = system.anchor_positions(q_positions, cy.b)
        pa = system.anchor_positions(q_positions, cy.a) if cy.a is not None else np.asarray(cy.ground_point)[None, :]
        signals[f"cylinder_length:{cy.name}"] = np.linalg.norm(pb - pa, axis=1)
        signals[f"cylinder_force:{cy.name}"] = forces[:, i]
        units[f"cylinder_length:{cy.name}"], units[f"cylinder_force:{cy.name}"] = "m", "N"
    return signals, units


def result_from_trajectory(model: FlexibleSystem, system: Any, traj: Trajectory) -> SimulationResult:
    """Turn raw states into the named signals of a `SimulationResult`."""
    signals: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    q_hist = system.stack(traj.q)
    for j in model.joints:
        if j.kind != "revolute":
            continue
        ang, vel = system.joint_motion(q_hist, traj.v, j.name)
        signals[f"joint_angle:{j.name}"] = ang
        units[f"joint_angle:{j.name}"] = "rad"
        signals[f"joint_velocity:{j.name}"] = vel
        units[f"joint_velocity:{j.name}"] = "rad/s"
        if isinstance(j.drive, AppliedTorque):
            signals[f"joint_torque:{j.name}"] = np.array([j.drive.signal(t)[0] for t in traj.time])
            units[f"joint_torque:{j.name}"] = "N m"
        elif isinstance(j.drive, PrescribedAngle):
            signals[f"joint_torque:{j.name}"] = system.drive_torque(traj, j.name)
            units[f"joint_torque:{j.name}"] = "N m"
    for o in model.outputs:
        signals[f"point:{o.name}"] = system.anchor_positions(q_hist, o.at)
        units[f"point:{o.name}"] = "m"
    cyl_signals, cyl_units = cylinder_signals(model, system, q_hist, traj.q, traj.v, traj.time, traj.lam)
    signals.update(cyl_signals)
    units.update(cyl_units)
    for k, row, *_ in system.slider_drives:
        # the drive's force on b along the guide direction (the multiplier acts as -G^T lam)
        signals[f"slider_force:{system.sliders[k][0]}"] = -np.asarray(traj.lam)[:, row]
        units[f"slider_force:{system.sliders[k][0]}"] = "N"
    sf_all = system.element_section_forces(q_hist) if model.beams else None
    for p in model.probes:
        beam = model.beam(p.beam)
        sl = system.beam_elements[p.beam]
        assert sf_all is not None
        sf = interpolate_along(sf_all[:, sl, :], beam.length, p.s)
        signals[f"section_force:{p.name}"] = sf
        units[f"section_force:{p.name}"] = "N, N m"
        if beam.section is not None:
            stress = section_stresses(beam.section, sf)
            sigma, vm = stress.sigma, stress.von_mises
            signals[f"stress_vm:{p.name}"] = vm.max(axis=1)
            signals[f"stress_normal_max:{p.name}"] = np.abs(sigma).max(axis=1)
            units[f"stress_vm:{p.name}"] = units[f"stress_normal_max:{p.name}"] = "Pa"
    el_vm = np.full((len(traj.time), len(system.conn)), np.nan)
    for beam in model.beams:
        if beam.section is None or not beam.section.points:
            continue
        assert sf_all is not None
        sf = sf_all[:, system.beam_elements[beam.name], :]
        n_t, n_el, k = sf.shape
        vm = section_stresses(beam.section, sf.reshape(n_t * n_el, k)).max_von_mises.reshape(n_t, n_el)
        el_vm[:, system.beam_elements[beam.name]] = vm
        signals[f"stress_vm_max:{beam.name}"] = vm.max(axis=1)
        units[f"stress_vm_max:{beam.name}"] = "Pa"
    meta = {
        "model": model.name,
        "dim": model.dim,
        "n_elements": {b.name: b.n_elements for b in model.beams},
        "n_dof": int(system.n_tan),
        "n_free": int(len(system.free)),
        "n_constraints": int(system.n_con),
        "integrator": "generalized-alpha (Arnold-Bruls, index 3, scaled), Newton",
    }
    fields = None
    if model.beams:
        assert sf_all is not None
        forces = {name: np.asarray(traj.lam)[:, row] for name, row in getattr(system, "distance_rows", {}).items()}
        fields = system_fields(model, system, q_hist, traj.time, sf_all, el_vm, cylinder_forces=forces)
    return SimulationResult(method="nonlinear", time=traj.time, signals=signals, units=units, meta=meta, stats=traj.stats,
                            fields=fields, end_state=part_states(system, traj.q[-1], traj.v[-1]))


def solve_static(
    model: FlexibleSystem, *, t: float = 0.0, n_increments: int = 10, tol: float = 1e-10, max_iterations: int = 60
) -> tuple[Any, Any]:
    """Static equilibrium under the loads and gravity at time ``t``, reached in load increments.

    Returns ``(system, q)``. Newton with the exact tangent on each increment; the load factor
    grows linearly to 1.

    Raises
    ------
    SolverError
        If an increment does not converge.
    """
    if model.dim == 3:
        from flexdyn.nonlinear.spatial.simulate3d import static_equilibrium

        sys3 = build_system(model)
        q3, _ = static_equilibrium(sys3, t=t, n_increments=n_increments, tol=tol, max_iterations=max_iterations)
        return sys3, q3
    from flexdyn.nonlinear.quasi_static import planar_problem, solve_equilibrium

    sys_ = build_system(model)
    problem, q = planar_problem(sys_, sys_.initial_state()[0], t)
    q, _ = solve_equilibrium(problem, q, np.zeros(sys_.n_con), t, n_increments=n_increments, max_step=0.2, tol=tol,
                             max_iterations=max_iterations)
    return sys_, q

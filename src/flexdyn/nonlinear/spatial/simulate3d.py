"""Public entry points of the spatial engine.

``simulate(model, t_end=..., dt=...)``   integrate a 3D `FlexibleSystem`, return a
`SimulationResult` (method ``"nonlinear"``) with the signals

- ``joint_angle:<j>`` (rad) and ``joint_velocity:<j>`` (rad/s) of every revolute joint: the
  rotation of ``b`` relative to ``a`` (or ground) about the joint axis since the initial pose;
- ``joint_torque:<j>`` (N m) of every driven revolute: the applied torque, or for a
  `PrescribedAngle` the torque the drive applies to ``b`` about the axis to follow the signal;
- ``slider_position:<s>`` (m) and ``slider_velocity:<s>`` (m/s) of every slider: the
  displacement of ``b`` along the guide since the reference pose; ``slider_force:<s>`` (N) of a
  driven slider: the force the drive applies to ``b`` along the guide direction;
- ``point:<output>`` (n_t, 3) m of every `PointOutput`;
- ``section_force:<probe>`` (n_t, 6) ``[N, Vy, Vz, T, My, Mz]`` (N, N m), ``stress_vm:<probe>``
  and ``stress_normal_max:<probe>`` (Pa, maximum over the section's stress points) of every
  `StressProbe`;
- ``stress_vm_max:<beam>`` (Pa): maximum von Mises stress over the beam (element midpoints and
  nodes) and its section, for beams with a section;
- ``energy:kinetic``, ``energy:strain``, ``energy:gravity`` (J).

``simulate_trajectory`` gives the raw states; ``natural_frequencies`` the frequencies of the
structure linearised at a configuration with the joints' constraints (prescribed joints locked).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from flexdyn.fem.modal import constrained_modes
from flexdyn.fem.stress import section_stresses
from flexdyn.model.flexible import AppliedTorque, FlexibleSystem, PrescribedAngle
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.nonlinear.quasi_static import StaticState, saddle_matrix, solve_equilibrium
from flexdyn.nonlinear.simulate import cylinder_signals
from flexdyn.nonlinear.spatial.integrator3d import Trajectory3D, integrate_system
from flexdyn.nonlinear.spatial.system3d import Configuration, System3D, interpolate_stations
from flexdyn.nonlinear.fields import system_fields
from flexdyn.nonlinear.spatial.given_state3d import part_states_3d
from flexdyn.results import SimulationResult

FloatArray = NDArray[np.float64]

__all__ = [
    "simulate",
    "simulate_trajectory",
    "result_from_trajectory",
    "natural_frequencies",
    "static_equilibrium",
    "System3D",
]

class SpatialStatic:
    """`StaticProblem` of a `System3D` (`flexdyn.nonlinear.quasi_static.solve_equilibrium`): all
    tangent DOFs are unknowns, updated on the rotation group (``q o exp(dq)``); the saddle-point
    system is solved by sparse LU."""

    singular_hint = ("a free joint or an unsupported body leaves a mechanism, which has no static "
                     "equilibrium")

    def __init__(self, system: System3D) -> None:
        self.system = system
        self.scale = system.dof_scale

    def linearise(self, q: Configuration, lam: FloatArray, t: float, factor: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        s = self.system
        r = s.internal_force(q, None) + s.spring_forces(q, None, t)[0] - factor * s.external_force(q, t)
        g, G = s.constraints(q, t)
        return r + G.T @ lam, g, s.stiffness(q) + s.spring_stiffness(q, t), G

    def update(self, q: Configuration, dx: FloatArray) -> Configuration:
        return self.system.integrate(q, dx)

    def solve(self, K: Any, G: FloatArray, rhs: FloatArray) -> FloatArray:
        if sp.issparse(K):
            A = sp.bmat([[K, sp.csr_matrix(G.T)], [sp.csr_matrix(G), None]], format="csc")
        else:
            A = saddle_matrix(K, G)
        return np.asarray(spla.splu(sp.csc_matrix(A)).solve(rhs))

    def describe(self, i: int) -> str:
        n = len(self.scale)
        return self.system.describe_dof(i) if i < n else self.system.describe_constraint(i - n)


def static_equilibrium(
    model: FlexibleSystem | System3D,
    *,
    t: float = 0.0,
    n_increments: int = 4,
    tol: float = 1e-10,
    max_iterations: int = 40,
) -> StaticState:
    """Static equilibrium under gravity, loads and applied torques at time ``t``, joints at their
    prescribed angles of time ``t``: ``f_int(q) - f_ext(q, t) + G^T lam = 0``, ``g(q, t) = 0``.

    The engines' one static solver (`flexdyn.nonlinear.quasi_static.solve_equilibrium`): Newton
    with the tangent stiffness, the load raised in ``n_increments`` equal steps, each increment
    limited to 0.2 rad / 0.2 beam lengths. Returns ``(q, lam)``.

    Raises
    ------
    SolverError
        If the tangent is singular (a free joint leaves a mechanism: no static equilibrium) or an
        increment does not converge; names the load factor, residual and the DOF or joint row.
    """
    sys_ = model if isinstance(model, System3D) else System3D(model)
    return solve_equilibrium(SpatialStatic(sys_), sys_.initial_state()[0], np.zeros(sys_.n_con), t,
                             n_increments=n_increments, max_step=0.2, tol=tol, max_iterations=max_iterations)


#: the starts of a 3D run: the reference pose at rest, static equilibrium, a state file
STARTS_3D = ("undeformed", "static", "given")


def simulate_trajectory(
    model: FlexibleSystem,
    *,
    t_end: float,
    dt: float,
    options: NonlinearOptions | None = None,
    state0: tuple[Configuration, FloatArray] | None = None,
    system: System3D | None = None,
    progress: bool = False,
    **given: Any,
) -> tuple[System3D, Trajectory3D]:
    """Integrate ``model``; return ``(system, trajectory)``. Arguments as in `simulate`."""
    opts = NonlinearOptions.of(options, given)
    start = opts.start(STARTS_3D, "undeformed", "3D models")
    sys_ = system if system is not None else System3D(model)
    if state0 is None and start == "given":
        from flexdyn.nonlinear.spatial.given_state3d import state_from_file

        assert opts.state_file is not None
        state0 = state_from_file(sys_, opts.state_file)
    if state0 is None and start == "static":
        q_eq, _ = static_equilibrium(sys_, t=0.0)
        state0 = (q_eq, np.zeros(sys_.n_tan))
    traj = integrate_system(
        sys_, t_end=t_end, dt=dt, rho_inf=opts.rho(), output_every=opts.output_every or 1, initial_state=state0,
        progress=progress, **opts.integrator_arguments(3),
    )
    return sys_, traj


def simulate(
    model: FlexibleSystem,
    *,
    t_end: float,
    dt: float,
    options: NonlinearOptions | None = None,
    state0: tuple[Configuration, FloatArray] | None = None,
    stations: dict[str, tuple[float, ...]] | None = None,
    progress: bool = False,
    **given: Any,
) -> SimulationResult:
    """Simulate the 3D ``model`` to ``t_end`` (s) with step ``dt`` (s).

    Parameters
    ----------
    options, **given
        `NonlinearOptions` and/or its fields as keywords (``rho_inf``, ``newton_tol``,
        ``lambda_tol``, ``max_iterations``, ``max_halvings``, ``reuse_steps``,
        ``output_every``); ``initial_state``: ``"undeformed"`` (default: reference pose, at rest;
        gravity then makes the structure ring about its static deflection) or ``"static"`` (at
        rest in the static equilibrium under gravity and loads at t = 0, joints at their initial
        angles: the physical start of a machine that was standing still); ``state_file``: start
        from the nodal displacements, rotations and velocities of a CSV
        (`flexdyn.model.state_file`, 3D columns; `given_state3d.write_final_state_3d` writes a
        run's end state in it).
    state0
        ``(q0, v0)``: start from this state instead (``v0`` must satisfy the velocity constraints,
        e.g. `System3D.rigid_motion_velocity`).
    stations
        Extra stress stations per beam, ``{beam: (s1, s2, ...)}`` in m from the beam's start; gives
        ``stress_vm:<beam>@<s>`` (Pa) and ``section_force:<beam>@<s>``.
    progress
        Show a progress bar (tqdm, on stderr).

    Raises
    ------
    SolverError
        When Newton fails even after step halving (names time, step, residual, node or joint).
    """
    opts = NonlinearOptions.of(options, given)
    sys_, traj = simulate_trajectory(model, t_end=t_end, dt=dt, options=opts, state0=state0, progress=progress)
    res = result_from_trajectory(model, sys_, traj, stations=stations)
    res.meta.update({"dt_s": dt, "rho_inf": opts.rho(), "newton_tol": opts.newton_tol,
                     "start": "given" if state0 is not None else opts.start(STARTS_3D, "undeformed", "3D models")})
    return res


def result_from_trajectory(
    model: FlexibleSystem, system: System3D, traj: Trajectory3D, *, stations: dict[str, tuple[float, ...]] | None = None
) -> SimulationResult:
    """Named signals of a `SimulationResult` from raw states."""
    signals: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    qs = traj.q
    for j in model.joints:
        if j.kind != "revolute":
            continue
        ang, vel = system.joint_motion(qs, traj.v, j.name)
        signals[f"joint_angle:{j.name}"], units[f"joint_angle:{j.name}"] = ang, "rad"
        signals[f"joint_velocity:{j.name}"], units[f"joint_velocity:{j.name}"] = vel, "rad/s"
        if isinstance(j.drive, AppliedTorque):
            signals[f"joint_torque:{j.name}"] = np.array([j.drive.signal(float(t))[0] for t in traj.time])
            units[f"joint_torque:{j.name}"] = "N m"
        elif isinstance(j.drive, PrescribedAngle):
            signals[f"joint_torque:{j.name}"] = system.drive_torque(qs, traj.lam, traj.time, j.name)
            units[f"joint_torque:{j.name}"] = "N m"
    for slider in system.sliders:
        motion = np.array([slider.motion(q.x, q.R, v) for q, v in zip(qs, traj.v)]).reshape(-1, 2)
        key = slider.name
        signals[f"slider_position:{key}"], units[f"slider_position:{key}"] = motion[:, 0], "m"
        signals[f"slider_velocity:{key}"], units[f"slider_velocity:{key}"] = motion[:, 1], "m/s"
        if slider.signal is not None:
            # the drive's force on b along the guide (the multipliers act as -G^T lam)
            signals[f"slider_force:{key}"] = -np.asarray(traj.lam)[:, slider.row + 5]
            units[f"slider_force:{key}"] = "N"
    for o in model.outputs:
        signals[f"point:{o.name}"], units[f"point:{o.name}"] = system.anchor_positions(qs, o.at), "m"
    fields = None
    cyl_signals, cyl_units = cylinder_signals(model, system, qs, qs, traj.v, traj.time, traj.lam)
    signals.update(cyl_signals)
    units.update(cyl_units)
    if model.beams:
        mid, ends = system.section_force_history(qs, traj.v)
        el_vm = np.full(mid.shape[:2], np.nan)
        for beam in model.beams:
            if beam.section is not None and beam.section.points:
                sl = system.beam_elements[beam.name]
                el_vm[:, sl] = section_stresses(beam.section, mid[:, sl]).max_von_mises
        forces = {k.split(":", 1)[1]: v for k, v in signals.items() if k.startswith("cylinder_force:")}
        fields = system_fields(model, system, qs, traj.time, mid, el_vm, cylinder_forces=forces)
        stations_of = {b.name: system.beam_stations(b.name, mid, ends) for b in model.beams}
        for p in model.probes:
            beam = model.beam(p.beam)
            st, vals = stations_of[p.beam]
            sf = interpolate_stations(st, vals, np.array([p.s]))[:, 0, :]
            signals[f"section_force:{p.name}"], units[f"section_force:{p.name}"] = sf, "N, N m"
            if beam.section is not None and beam.section.points:
                stress = section_stresses(beam.section, sf)
                signals[f"stress_vm:{p.name}"] = stress.max_von_mises
                signals[f"stress_normal_max:{p.name}"] = np.abs(stress.sigma).max(axis=-1)
                units[f"stress_vm:{p.name}"] = units[f"stress_normal_max:{p.name}"] = "Pa"
        for beam in model.beams:
            st, vals = stations_of[beam.name]
            extra = np.asarray(tuple(stations.get(beam.name, ())) if stations else (), dtype=float)
            extra_sf = interpolate_stations(st, vals, extra) if extra.size else np.zeros((len(qs), 0, 6))
            for k, s in enumerate(extra):
                signals[f"section_force:{beam.name}@{s:g}"] = extra_sf[:, k, :]
                units[f"section_force:{beam.name}@{s:g}"] = "N, N m"
            if beam.section is None or not beam.section.points:
                continue
            vm = section_stresses(beam.section, vals).max_von_mises  # (n_t, n_stations)
            signals[f"stress_vm_max:{beam.name}"], units[f"stress_vm_max:{beam.name}"] = vm.max(axis=1), "Pa"
            if extra.size:
                vm_extra = section_stresses(beam.section, extra_sf).max_von_mises
                for k, s in enumerate(extra):
                    signals[f"stress_vm:{beam.name}@{s:g}"] = vm_extra[:, k]
                    units[f"stress_vm:{beam.name}@{s:g}"] = "Pa"
    signals["energy:kinetic"], signals["energy:strain"], signals["energy:gravity"] = system.energies(qs, traj.v)
    for key in ("energy:kinetic", "energy:strain", "energy:gravity"):
        units[key] = "J"
    meta: dict[str, Any] = {
        "model": model.name,
        "dim": 3,
        "n_elements": {b.name: b.n_elements for b in model.beams},
        "n_dof": int(system.n_tan),
        "n_constraints": int(system.n_con),
        "integrator": "Lie-group generalized-alpha (index 3, scaled), modified Newton, step halving",
        "formulation": "geometrically exact (Reissner-Simo) two-node beams, one-point integration",
    }
    return SimulationResult(method="nonlinear", time=traj.time, signals=signals, units=units, meta=meta,
                            stats=traj.stats, fields=fields, end_state=part_states_3d(system, traj.q[-1], traj.v[-1]))


def natural_frequencies(
    model: FlexibleSystem | System3D, *, q: Configuration | None = None, n_modes: int = 6, t: float = 0.0
) -> FloatArray:
    """Lowest natural frequencies (Hz) of the structure linearised at ``q`` (default: reference pose).

    The joints' constraints at time ``t`` are kept (a prescribed revolute is locked at its angle;
    free or torque-driven revolutes leave rigid-body modes, reported as 0 Hz). The stiffness is
    the elastic tangent at ``q`` (geometric stiffness of the stresses there included), projected
    on the null space of the constraint Jacobian: ``N^T K N phi = w^2 N^T M N phi``.
    """
    return natural_modes(model, q=q, n_modes=n_modes, t=t)[0]


def natural_modes(
    model: FlexibleSystem | System3D, *, q: Configuration | None = None, n_modes: int = 6, t: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """`natural_frequencies` with the mode shapes: frequencies (Hz, (k,)) and shapes on the
    tangent DOFs (6 a node: translation m, rotation rad; (n_tan, k)), mass-normalised
    (``phi.T M phi = I``: ``phi = N phi_r`` with ``phi_r.T N^T M N phi_r = I``)."""
    sys_ = model if isinstance(model, System3D) else System3D(model)
    q_ = q if q is not None else sys_.initial_state()[0]
    K = sys_.stiffness(q_) + sys_.spring_stiffness(q_, t)
    G = sys_.constraint_jacobian(q_, t) if sys_.n_con else None
    w2, phi = constrained_modes(K, sys_.mass, G, n_modes)
    return np.asarray(np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)), phi

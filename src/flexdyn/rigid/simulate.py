"""Rigid-body motion and inverse dynamics over a load case: `simulate_rigid`, `RigidMotion`.

`solve_rigid_motion` returns the full state per time (q, qdot, qddot, lambda), which the flexible
methods take as their input; `simulate_rigid` converts it to a `SimulationResult` with the signals
named as in `flexdyn.results`.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from flexdyn.kinematics.planar import ConstraintSystem, KinematicsOptions, compile_system, point_trajectory
from flexdyn.kinematics.tracking import track_motion
from flexdyn.model.mechanism import LoadCase, Mechanism
from flexdyn.results import SimulationResult, SolverStats
from flexdyn.rigid.dynamics import (
    MassModel, build_mass_model, energy_history, external_power_history, generalized_forces,
)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class RigidMotion:
    """The rigid-body solution of one load case.

    Attributes
    ----------
    mechanism, case
        What was solved.
    system
        The compiled constraints (row layout in ``system.groups``).
    mass_model
        Masses and loads used.
    time
        s, (n_t,).
    q, qd, qdd
        Body coordinates (x, y in m, theta in rad; order of ``mechanism.bodies``), their
        velocities and accelerations, (n_t, 3 n_bodies).
    lam
        Lagrange multipliers, (n_t, n_rows), in the row order of ``system.groups``.
    kinetic, potential
        Energies, J, (n_t,).
    driver_power, external_power
        Power the drivers and the external forces put into the mechanism, W, (n_t,).
    stats
        Counters.
    """

    mechanism: Mechanism
    case: LoadCase
    system: ConstraintSystem
    mass_model: MassModel
    time: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    lam: FloatArray
    kinetic: FloatArray
    potential: FloatArray
    driver_power: FloatArray
    external_power: FloatArray
    stats: SolverStats

    # -- per-object accessors (what the flexible methods need) ----------------------------------
    def body_state(self, name: str) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q, qdot, qddot) of one body, each (n_t, 3): x, y (m), theta (rad) and rates."""
        i = self.mechanism.body_index(name)
        sl = slice(3 * i, 3 * i + 3)
        return self.q[:, sl], self.qd[:, sl], self.qdd[:, sl]

    def point_position(self, point: str, body: str | None = None) -> FloatArray:
        """Global path of a named point, (n_t, 2) m."""
        return point_trajectory(self.mechanism, self.q, point, body)

    def point_velocity_acceleration(self, point: str, body: str) -> tuple[FloatArray, FloatArray]:
        """Global velocity (m/s) and acceleration (m/s^2) of a point of ``body``, each (n_t, 2)."""
        i = self.mechanism.body_index(body)
        s = np.asarray(self.mechanism.bodies[i].local_points[point], dtype=float)
        th, w, al = self.q[:, 3 * i + 2], self.qd[:, 3 * i + 2], self.qdd[:, 3 * i + 2]
        c, sn = np.cos(th), np.sin(th)
        As = np.stack([c * s[0] - sn * s[1], sn * s[0] + c * s[1]], axis=1)
        Bs = np.stack([-As[:, 1], As[:, 0]], axis=1)
        v = self.qd[:, 3 * i : 3 * i + 2] + Bs * w[:, None]
        a = self.qdd[:, 3 * i : 3 * i + 2] + Bs * al[:, None] - As * (w**2)[:, None]
        return v, a

    def multiplier(self, name: str, kinds: tuple[str, ...] = ("pin", "slider", "cylinder", "locked", "motor")) -> FloatArray:
        """The multipliers of one constraint group, (n_t, rows).

        A driven pin has two groups of the same name: kind ``"pin"`` (2 rows, the joint) and
        ``"motor"`` (1 row, the drive); ``kinds`` selects among them (first match wins).
        """
        for kind in kinds:
            for g in self.system.groups:
                if g.name == name and g.kind == kind:
                    return self.lam[:, g.rows]
        raise KeyError(f"no {' or '.join(kinds)} named '{name}' in case '{self.case.name}'")

    def pin_force(self, name: str) -> FloatArray:
        """Force the pin's second body (or the ground) exerts on its first body, (n_t, 2) N."""
        return -self.multiplier(name, ("pin",))

    def motor_torque(self, name: str) -> FloatArray:
        """Torque the drive of a driven pin applies to the pin's first body, (n_t,) N m."""
        return -self.multiplier(name, ("motor",))[:, 0]

    def cylinder_force(self, name: str) -> FloatArray:
        """Axial force, tension positive, (n_t,) N."""
        return self.multiplier(name, ("cylinder", "locked"))[:, 0]

    def cylinder_length(self, name: str) -> FloatArray:
        """Pin-to-pin length, (n_t,) m."""
        c = self.mechanism.cylinder(name)
        base = point_trajectory(self.mechanism, self.q, c.base, c.base_body)
        rod = point_trajectory(self.mechanism, self.q, c.rod_end, c.rod_body)
        return np.asarray(np.linalg.norm(rod - base, axis=1))

    def cylinder_pressure(self, name: str) -> FloatArray:
        """Load pressure of the loaded chamber, Pa (>= 0): piston side when pushing
        (compression), rod (annulus) side when pulling (tension)."""
        c = self.mechanism.cylinder(name)
        F = self.cylinder_force(name)
        return np.where(F < 0, -F / c.piston_area, F / c.annulus_area)


def solve_rigid_motion(
    mechanism: Mechanism,
    case_name: str | None = None,
    *,
    times: FloatArray | None = None,
    options: KinematicsOptions | None = None,
    progress: bool = False,
) -> RigidMotion:
    """Kinematics and inverse dynamics of ``mechanism`` in a load case.

    Parameters
    ----------
    mechanism
        The model.
    case_name
        Load case; ``None`` takes the only one.
    times
        Output times, s; default the case's grid ``t_start:dt:t_end``.
    options
        Kinematic solver settings.
    progress
        Show a tqdm progress bar (on stderr).

    Raises
    ------
    KinematicsError
        When the mechanism cannot assemble, a signal leaves a stroke, a configuration is
        singular or the drivers do not match the mobility.
    """
    start = _time.perf_counter()
    case = mechanism.case(case_name)
    system = compile_system(mechanism, case)
    model = build_mass_model(mechanism, case)
    grid = case.times() if times is None else np.asarray(times, dtype=float)
    n_t = len(grid)
    scales = model.force_scale(grid)
    _, rates, _ = system.driver_values(grid)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_t, desc=f"rigid {case.name}", unit="step", leave=False, disable=None)
    # small dense factorizations: one BLAS thread is faster on a loaded machine
    with threadpool_limits(1, "blas"):
        tracked = track_motion(system, grid, options, factors=True)
    if bar is not None:
        bar.update(n_t)
        bar.close()
    q, qd, qdd = tracked.q, tracked.qd, tracked.qdd
    iterations = int(tracked.iterations.sum())
    # the multipliers from Phi_q^T lambda = Q - M qddot, each time with its own factors
    lam = tracked.solve_transposed(generalized_forces(model, q, qd, qdd, scales.T))
    kinetic, potential = energy_history(model, q, qd)
    p_ext = external_power_history(model, q, qd, scales.T)
    driver_power = -np.sum(lam[:, system.driver_rows] * rates.T, axis=1) if len(system.driver_rows) else np.zeros(n_t)
    stats = SolverStats(
        steps=n_t,
        newton_iterations=iterations,
        factorizations=iterations + n_t,
        wall_time_s=_time.perf_counter() - start,
        success=True,
        message="rigid-body kinematics and inverse dynamics",
    )
    return RigidMotion(
        mechanism=mechanism,
        case=case,
        system=system,
        mass_model=model,
        time=grid,
        q=q,
        qd=qd,
        qdd=qdd,
        lam=lam,
        kinetic=kinetic,
        potential=potential,
        driver_power=driver_power,
        external_power=p_ext,
        stats=stats,
    )


def to_result(motion: RigidMotion) -> SimulationResult:
    """The `SimulationResult` (method ``"rigid"``) of a rigid motion.

    Signals: ``point:<name>`` for every named point, ``cylinder_length``, ``cylinder_force``,
    ``cylinder_pressure`` per cylinder, ``joint_force`` per pin and slider, ``joint_angle`` and
    ``joint_torque`` per driven pin, ``joint_torque`` per slider, and ``energy:kinetic``,
    ``energy:potential``, ``power:drivers``, ``power:external``.
    """
    mech = motion.mechanism
    signals: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    for point in mech.points:
        signals[f"point:{point}"] = motion.point_position(point)
        units[f"point:{point}"] = "m"
    for c in mech.cylinders:
        signals[f"cylinder_length:{c.name}"] = motion.cylinder_length(c.name)
        signals[f"cylinder_force:{c.name}"] = motion.cylinder_force(c.name)
        signals[f"cylinder_pressure:{c.name}"] = motion.cylinder_pressure(c.name)
        units.update({f"cylinder_length:{c.name}": "m", f"cylinder_force:{c.name}": "N", f"cylinder_pressure:{c.name}": "Pa"})
    for pin in mech.pins:
        signals[f"joint_force:{pin.name}"] = motion.pin_force(pin.name)
        units[f"joint_force:{pin.name}"] = "N"
    for s in mech.sliders:
        lam = motion.multiplier(s.name, ("slider",))
        n0 = np.asarray((-s.direction[1], s.direction[0]))
        if s.other is None:
            n = np.broadcast_to(n0, (len(motion.time), 2))
        else:
            th = motion.q[:, 3 * mech.body_index(s.other) + 2]
            cos_t, sin_t = np.cos(th), np.sin(th)
            n = np.stack([cos_t * n0[0] - sin_t * n0[1], sin_t * n0[0] + cos_t * n0[1]], axis=1)
        signals[f"joint_force:{s.name}"] = -lam[:, :1] * n
        signals[f"joint_torque:{s.name}"] = -lam[:, 1]
        units.update({f"joint_force:{s.name}": "N", f"joint_torque:{s.name}": "N m"})
    system = motion.system
    angles = system.motor_angles(motion.q)
    for i, name in enumerate(system.motor_names):
        signals[f"joint_angle:{name}"] = np.asarray(angles[:, i])
        signals[f"joint_torque:{name}"] = motion.motor_torque(name)
        units.update({f"joint_angle:{name}": "rad", f"joint_torque:{name}": "N m"})
    signals["energy:kinetic"] = motion.kinetic
    signals["energy:potential"] = motion.potential
    signals["power:drivers"] = motion.driver_power
    signals["power:external"] = motion.external_power
    units.update({"energy:kinetic": "J", "energy:potential": "J", "power:drivers": "W", "power:external": "W"})
    meta = {
        "model": mech.name,
        "case": motion.case.name,
        "end_effector": motion.case.end_effector,
        "bodies": [b.name for b in mech.bodies],
        "drivers": list(system.driver_names),
        "locked": list(motion.case.locked),
    }
    return SimulationResult(method="rigid", time=motion.time, signals=signals, units=units, meta=meta, stats=motion.stats)


def simulate_rigid(
    mechanism: Mechanism,
    case_name: str | None = None,
    *,
    times: FloatArray | None = None,
    options: KinematicsOptions | None = None,
    progress: bool = False,
) -> SimulationResult:
    """Rigid-body kinematics and inverse dynamics as a `SimulationResult` (method ``"rigid"``).

    See `solve_rigid_motion` for the parameters and `to_result` for the signals.
    """
    return to_result(solve_rigid_motion(mechanism, case_name, times=times, options=options, progress=progress))

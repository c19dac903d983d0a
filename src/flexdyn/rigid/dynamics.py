"""Rigid-body inverse dynamics of a planar mechanism: ``M qddot + Phi_q^T lambda = Q``.

The motion is fully prescribed (as many drivers as degrees of freedom), so ``Phi_q`` is square
and the multipliers follow from one transposed solve per time: ``Phi_q^T lambda = Q - M qddot``.
This is the seed's Eq. 5 (force and moment balance of every member with its inertial loads,
d'Alembert) assembled for the whole mechanism.

Mass
----
Bodies: ``diag(m, m, J)`` in their CoM coordinates (constant). Lumped masses that are not part
of a body's own properties (payloads, cylinder barrel and rod masses) sit at a point ``P`` of a
body; their inertial generalized force is ``J_P^T m a_P`` with
``a_P = r'' + B s theta'' - A s theta'^2``, plus ``J_own theta''`` for their own inertia.

Signs
-----
* Pin force ``joint_force:<pin>``: the force the second body (or the ground) exerts on the first
  body of the pin, global (x, y), N. It equals ``-lambda`` of the pin rows.
* Cylinder force: ``lambda`` of its length row, tension positive, N.
* Motor torque ``joint_torque:<pin>``: the torque the drive applies to the pin's body, N m
  (``-lambda``).
* Slider: ``joint_force:<slider>`` is the guide's normal reaction on the sliding body
  (global), N; ``joint_torque:<slider>`` the reaction moment that keeps it from rotating
  relative to the guide, N m. The guide body feels the opposite.

Energy
------
Kinetic ``T = 1/2 sum m v^2 + 1/2 sum J omega^2``, potential ``V = -sum m g . r``. The power of
the drivers is ``-lambda_d * s'_d`` (for a cylinder ``-F l'``; a pushing, extending cylinder
gives positive power), external forces add ``F . v_P``; together they equal ``dT/dt + dV/dt``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.kinematics.planar import Attachments, ConstraintSystem, KinematicState
from flexdyn.model.mechanism import LoadCase, Mechanism

FloatArray = NDArray[np.float64]


@dataclass(slots=True)
class MassModel:
    """Everything inverse dynamics needs besides the constraints.

    Attributes
    ----------
    body_mass
        Generalized mass diagonal, (3 n_bodies,): m, m, J per body.
    lumped
        Points with lumped masses (payloads, cylinder ends) on bodies.
    lumped_mass, lumped_inertia
        kg and kg m^2 about the point, (n_lumped,).
    forces
        Points where external forces act.
    force_vectors
        (n_forces, 2) N; scaled per time by `force_scale`.
    gravity
        (2,) m/s^2.
    """

    body_mass: FloatArray
    lumped: Attachments
    lumped_mass: FloatArray
    lumped_inertia: FloatArray
    lumped_names: tuple[str, ...]
    forces: Attachments
    force_vectors: FloatArray
    force_scales: tuple[object, ...]
    gravity: FloatArray

    def force_scale(self, times: FloatArray) -> FloatArray:
        """(n_forces, n_t) scale factors of the external forces."""
        out = np.ones((len(self.force_scales), len(times)))
        for i, signal in enumerate(self.force_scales):
            if signal is not None:
                out[i] = signal.evaluate(times)[0]  # type: ignore[attr-defined]
        return out


def build_mass_model(mech: Mechanism, case: LoadCase) -> MassModel:
    """Masses, lumped masses and external loads of ``mech`` in ``case``."""
    index = {b.name: i for i, b in enumerate(mech.bodies)}
    body_mass = np.zeros(3 * len(mech.bodies))
    for i, body in enumerate(mech.bodies):
        body_mass[3 * i : 3 * i + 3] = (body.mass, body.mass, body.inertia)
    selected = mech.acting_loads(case)
    bodies: list[int] = []
    s: list[tuple[float, float]] = []
    mass: list[float] = []
    inertia: list[float] = []
    names: list[str] = []
    for p in mech.payloads:
        if p.name in selected:
            bodies.append(index[p.body])
            s.append(mech.bodies[index[p.body]].local_points[p.point])
            mass.append(p.mass)
            inertia.append(p.inertia)
            names.append(p.name)
    for c in mech.cylinders:
        ends = ((c.base_body, c.base, c.barrel_mass, "barrel"), (c.rod_body, c.rod_end, c.rod_mass, "rod"))
        for carrier, point, m, tag in ends:
            if carrier is not None and m > 0:
                bodies.append(index[carrier])
                s.append(mech.bodies[index[carrier]].local_points[point])
                mass.append(m)
                inertia.append(0.0)
                names.append(f"{c.name}.{tag}")
    lumped = Attachments(body=np.asarray(bodies, dtype=np.int64), s=np.asarray(s, dtype=float).reshape(-1, 2))
    fb, fs, fv, scales = [], [], [], []
    for f in mech.forces:
        if f.name in selected:
            fb.append(index[f.body])
            fs.append(mech.bodies[index[f.body]].local_points[f.point])
            fv.append(f.vector)
            scales.append(f.scale)
    return MassModel(
        body_mass=body_mass,
        lumped=lumped,
        lumped_mass=np.asarray(mass, dtype=float),
        lumped_inertia=np.asarray(inertia, dtype=float),
        lumped_names=tuple(names),
        forces=Attachments(body=np.asarray(fb, dtype=np.int64), s=np.asarray(fs, dtype=float).reshape(-1, 2)),
        force_vectors=np.asarray(fv, dtype=float).reshape(-1, 2),
        force_scales=tuple(scales),
        gravity=np.asarray(case.gravity, dtype=float),
    )


def _transpose_jacobian_apply(att: Attachments, As: FloatArray, F: FloatArray, n: int) -> FloatArray:
    """``sum_P J_P^T F_P`` for point forces ``F`` (n_t, k, 2) at attachments: (n_t, n)."""
    out = np.zeros((n, F.shape[0]))  # coordinates first: np.add.at sums over repeated rows
    b = att.body
    np.add.at(out, 3 * b, F[..., 0].T)
    np.add.at(out, 3 * b + 1, F[..., 1].T)
    np.add.at(out, 3 * b + 2, (-As[..., 1] * F[..., 0] + As[..., 0] * F[..., 1]).T)
    return out.T


def generalized_forces(model: MassModel, q: FloatArray, qd: FloatArray, qdd: FloatArray, scale: FloatArray) -> FloatArray:
    """``Q - M qddot`` minus the lumped masses' inertial forces: the right-hand side of
    ``Phi_q^T lambda = ...``, (n,). ``scale`` (n_forces,) multiplies the external forces.
    Stacked states (n_t, n) with ``scale`` (n_t, n_forces) give (n_t, n)."""
    if q.ndim == 1:
        return generalized_forces(model, q[None], qd[None], qdd[None], scale[None])[0]
    n_t, n = q.shape
    g = model.gravity
    rhs = np.zeros((n_t, n))
    m = model.body_mass
    rhs[:, 0::3] = m[0::3] * g[0]
    rhs[:, 1::3] = m[1::3] * g[1]
    rhs -= m * qdd
    if len(model.lumped_mass):
        _, As = model.lumped.positions(q)
        acc = _point_acceleration(model.lumped, As, qd, qdd)
        F = model.lumped_mass[:, None] * (g - acc)
        rhs += _transpose_jacobian_apply(model.lumped, As, F, n)
        b = model.lumped.body
        own = np.zeros((n, n_t))
        np.add.at(own, 3 * b + 2, (-model.lumped_inertia * qdd[:, 3 * b + 2]).T)
        rhs += own.T
    if len(model.force_vectors):
        _, As = model.forces.positions(q)
        rhs += _transpose_jacobian_apply(model.forces, As, model.force_vectors * scale[:, :, None], n)
    return rhs


def _point_acceleration(att: Attachments, As: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
    b = att.body
    alpha = qdd[:, 3 * b + 2]
    lin = np.stack([qdd[:, 3 * b] - As[..., 1] * alpha, qdd[:, 3 * b + 1] + As[..., 0] * alpha], axis=-1)
    return lin + att.quadratic(qd, As)


def energies(model: MassModel, q: FloatArray, qd: FloatArray) -> tuple[float, float]:
    """Kinetic and potential energy (J) at one state."""
    T, V = energy_history(model, q[None], qd[None])
    return float(T[0]), float(V[0])


def energy_history(model: MassModel, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Kinetic and potential energy (J) at stacked states ``q``, ``qd`` (n_t, n): (n_t,) each."""
    m = model.body_mass
    T = 0.5 * np.sum(m * qd**2, axis=1)
    g = model.gravity
    V = -np.sum(m[0::3] * (g[0] * q[:, 0::3] + g[1] * q[:, 1::3]), axis=1)
    if len(model.lumped_mass):
        pos, As = model.lumped.positions(q)
        v = model.lumped.velocities(qd, As)
        w = qd[:, 3 * model.lumped.body + 2]
        T = T + 0.5 * np.sum(model.lumped_mass * np.sum(v**2, axis=2) + model.lumped_inertia * w**2, axis=1)
        V = V - np.sum(model.lumped_mass * (pos @ g), axis=1)
    return np.asarray(T), np.asarray(V)


def external_power(model: MassModel, q: FloatArray, qd: FloatArray, scale: FloatArray) -> float:
    """Power of the external forces, W, at one state."""
    return float(external_power_history(model, q[None], qd[None], scale[None])[0])


def external_power_history(model: MassModel, q: FloatArray, qd: FloatArray, scale: FloatArray) -> FloatArray:
    """Power of the external forces (W) at stacked states (n_t, n), ``scale`` (n_t, n_forces): (n_t,)."""
    if not len(model.force_vectors):
        return np.zeros(len(q))
    _, As = model.forces.positions(q)
    v = model.forces.velocities(qd, As)
    return np.asarray(np.sum(model.force_vectors * scale[:, :, None] * v, axis=(1, 2)))


def multipliers(system: ConstraintSystem, model: MassModel, state: KinematicState, scale: FloatArray) -> FloatArray:
    """Lagrange multipliers ``lambda`` (n_rows,) at one kinematic state."""
    rhs = generalized_forces(model, state.q, state.qd, state.qdd, scale)
    return state.lu.solve_transposed(rhs)

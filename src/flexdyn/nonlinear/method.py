"""The ``nonlinear`` method on a planar mechanism: `run(mechanism, case, options)` (what
``flexdyn.simulate(model, method="nonlinear", **options)`` and ``flexdyn run --method nonlinear``
call).

Conversion of a planar `Mechanism` into a `FlexibleSystem`:

- the rigid kinematics at the start time gives the assembled pose and the velocities;
- a rigid body becomes a `RigidBody` (centre of mass, angle, body-frame point offsets);
- a beam member becomes one `Beam` per segment (``elements`` each), segments sharing a point
  are welded (clamp); member extra masses become point masses;
- a pin becomes a revolute `Joint`; a driven pin a `PrescribedAngle` (the angle signal minus its
  start value);
- a cylinder becomes a rigid `DistanceConstraint` following its length signal (or locked):
  the oil column is taken as rigid, so compare the link flexibility, not the hydraulic
  compliance, with KED; barrel and rod masses are lumped at the base and rod-end points;
- the payloads and point forces acting in the case act (`Mechanism.acting_loads`: those it lists,
  or all when it lists none; a payload is a small rigid body welded at
  its point); gravity from the case.

Signals: those of `flexdyn.nonlinear.simulate` plus ``point:<p>``, ``rigid_point:<p>`` and
``deviation:<p>`` (flexible minus rigid) for every named point, ``cylinder_length``,
``cylinder_force`` (tension positive) and ``cylinder_pressure`` (loaded chamber) per cylinder,
``joint_angle`` / ``joint_torque`` per driven pin. Slider joints become `SliderConstraint`s
(prismatic, the guide on the ground or on a rigid body); slider drives are not supported.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.nonlinear.options import NonlinearOptions
from flexdyn.results import SimulationResult

METHOD = "nonlinear"
FloatArray = NDArray[np.float64]


def flexible_parts(mechanism: Any, flexible: str | Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The flexible beam members and cylinders, chosen as in KED (`resolve_flexible`); a
    mechanism of rigid bodies only runs as it is (the nonlinear engine then integrates its rigid
    dynamics with the constraints)."""
    from flexdyn.ked.structure import resolve_flexible
    from flexdyn.model.mechanism import BeamMember

    if not mechanism.cylinders and not any(isinstance(b, BeamMember) for b in mechanism.bodies) \
            and isinstance(flexible, str) and flexible in ("all", "links", "cylinders"):
        return (), ()
    return resolve_flexible(mechanism, flexible)


def member_beams(member: Any, points: dict[str, FloatArray]
                 ) -> tuple[list[tuple[str, tuple[float, float], tuple[float, float], int]], dict[str, Any], list[tuple[str, Any, Any]]]:
    """A beam member as beams: ``(pieces, anchors, welds)``.

    Every segment becomes one beam, split at the foot of the perpendicular from each of the
    member's points that is not a segment end (so that the point moves with the elastic beam,
    not with the rigid body); the point is then anchored at that node with a rigid offset from
    the beam axis (zero for a point on the axis). Pieces get elements in proportion to their
    length (at least one), segments and pieces meeting at a point are welded (clamps).
    ``pieces``: (name, start, end, n_elements); ``anchors``: point -> `Anchor`; ``welds``:
    (name, a, b).
    """
    from flexdyn.model.flexible import Anchor

    ends = {p for seg in member.segments for p in seg}
    geometry = []
    for pa, pb in member.segments:
        xa, xb = points[pa], points[pb]
        length = float(np.linalg.norm(xb - xa))
        geometry.append((xa, (xb - xa) / length, length))
    cuts: list[dict[float, list[str]]] = [{} for _ in member.segments]
    feet: dict[str, tuple[int, float]] = {}
    for p, x in points.items():
        if p in ends:
            continue
        best = None
        for i, (xa, e, length) in enumerate(geometry):
            s = min(max(float((x - xa) @ e), 0.0), length)
            dist = float(np.linalg.norm(x - xa - s * e))
            if best is None or dist < best[0] - 1e-12 * length:
                best = (dist, i, s)
        assert best is not None
        _, i, s = best
        length = geometry[i][2]
        # a foot within 1e-9 of the segment length of an end is that end
        s = 0.0 if s < 1e-9 * length else (length if s > length * (1 - 1e-9) else s)
        feet[p] = (i, s)
        if 0.0 < s < length:
            key = next((k for k in cuts[i] if abs(k - s) <= 1e-9 * length), s)
            cuts[i].setdefault(key, []).append(p)
    pieces: list[tuple[str, tuple[float, float], tuple[float, float], int]] = []
    anchors: dict[str, Any] = {}
    welds: list[tuple[str, Any, Any]] = []
    node_anchor: dict[tuple[int, float], Any] = {}
    for i, (pa, pb) in enumerate(member.segments):
        xa, e, length = geometry[i]
        stations = [0.0, *sorted(cuts[i]), length]
        for k in range(len(stations) - 1):
            s0, s1 = stations[k], stations[k + 1]
            name = f"{member.name}[{i}]" if len(stations) == 2 else f"{member.name}[{i}.{k}]"
            n_el = max(1, round(member.n_elements * (s1 - s0) / length))
            x0, x1 = xa + s0 * e, xa + s1 * e
            pieces.append((name, (float(x0[0]), float(x0[1])), (float(x1[0]), float(x1[1])), n_el))
            start, end = Anchor(body=name, end="start"), Anchor(body=name, end="end")
            if k > 0:
                welds.append((f"{member.name}:split:{i}:{k}", node_anchor[(i, s0)], start))
            node_anchor[(i, s1)] = end
            if k == 0:
                node_anchor[(i, 0.0)] = start
        for p, end_anchor in ((pa, node_anchor[(i, 0.0)]), (pb, node_anchor[(i, length)])):
            if p in anchors:
                welds.append((f"{member.name}:weld:{p}:{i}", anchors[p], end_anchor))
            else:
                anchors[p] = end_anchor
    for p, (i, s) in feet.items():
        xa, e, length = geometry[i]
        node = node_anchor[(i, next((k for k in (0.0, length, *cuts[i]) if abs(k - s) <= 1e-9 * length), s))]
        d = points[p] - (xa + s * e)
        local = (float(d @ e), float(-d[0] * e[1] + d[1] * e[0]))  # in the beam frame (x along e)
        anchors[p] = Anchor(body=node.body, end=node.end, offset=local) if np.hypot(*local) > 1e-12 * length else node
    return pieces, anchors, welds


def _remember_last(stiffness: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """``stiffness`` (a pure function of the piston length) with a one-entry memory: every Newton
    iteration of a step asks for the oil column's stiffness at the same prescribed length. An
    array of lengths goes to the law in one call (the compiled steps take k at every step)."""
    last: list[float] = [math.nan, math.nan]

    def remembered(length: Any) -> Any:
        if np.ndim(length):
            return np.asarray(stiffness(length), dtype=float)
        if length != last[0]:
            last[0], last[1] = length, float(np.asarray(stiffness(length)).reshape(-1)[0])
        return last[1]

    return remembered


def convert(mechanism: Any, case: Any, *, flexible: str | Sequence[str] = "all", damping: Any = None
            ) -> tuple[Any, Any, FloatArray]:
    """``(FlexibleSystem, System2D, v0)`` for ``mechanism`` in ``case`` at its start time.

    ``flexible`` chooses the flexible parts as in KED (`flexdyn.ked.structure.resolve_flexible`):
    ``"all"``, ``"links"`` (cylinders rigid), ``"cylinders"`` (beam members rigid) or names.
    ``rayleigh_beta`` (s) is the stiffness-proportional damping of the beams and oil columns,
    ``damping`` (`flexdyn.model.damping.Damping`, default the mechanism's): Rayleigh ``alpha``,
    ``beta`` on the beams (``beta`` on the oil columns too) and each flexible cylinder's dashpot;
    its modal ratio is applied by `run` (it needs the first mode).
    """
    from flexdyn.kinematics.planar import point_trajectory, solve_kinematics
    from flexdyn.model.mechanism import BeamMember
    from flexdyn.model.mechanism import RigidBody as MechRigid
    from flexdyn.model.flexible import (
        Anchor, Beam, CompliantCylinder, DistanceConstraint, FlexibleSystem, Joint, PointLoad, PointMass, PointOutput,
        PrescribedAngle,
        RigidBody, SliderConstraint,
    )
    from flexdyn.nonlinear.system2d import System2D

    pc = ProblemCollector(source=mechanism.name)
    spec = mechanism.damping if damping is None else damping
    flex_members, flex_cylinders = flexible_parts(mechanism, flexible)
    t0 = case.t_start
    kin = solve_kinematics(mechanism, case.name, times=np.array([t0]))
    q0, qd0, qdd0 = kin.q[0], kin.qd[0], kin.qdd[0]
    body_state: dict[str, tuple[FloatArray, float, FloatArray, float]] = {}
    body_acc: dict[str, tuple[FloatArray, float]] = {}
    for k, body in enumerate(mechanism.bodies):
        body_state[body.name] = (q0[3 * k: 3 * k + 2], float(q0[3 * k + 2]), qd0[3 * k: 3 * k + 2], float(qd0[3 * k + 2]))
        body_acc[body.name] = (qdd0[3 * k: 3 * k + 2], float(qdd0[3 * k + 2]))

    def global_point(body: str | None, point: str) -> FloatArray:
        return np.asarray(point_trajectory(mechanism, q0[None, :], point, body)[0], dtype=float)

    beams: list[Any] = []
    bodies: list[Any] = []
    masses: list[Any] = []
    joints: list[Any] = []
    anchors: dict[tuple[str, str], Any] = {}
    owner: dict[str, str] = {}  # flexible-system body -> mechanism body

    welded = 0

    def add_lumped(at: Any, where: FloatArray, parent: str, mass: float, inertia: float, label: str) -> None:
        nonlocal welded
        if at is None or mass <= 0:
            return
        if at.end is not None and not any(at.offset):
            masses.append(PointMass(name=label, at=at, mass=mass, inertia=inertia))
            return
        welded += 1
        bname = f"{label}#body"
        bodies.append(RigidBody(name=bname, mass=mass, inertia=max(inertia, 0.0), position=(float(where[0]), float(where[1])),
                                angle=body_state[parent][1]))
        owner[bname] = parent
        joints.append(Joint(name=f"{label}#weld", kind="clamp", a=at, b=Anchor(body=bname)))

    for body in mechanism.bodies:
        r, th, _, _ = body_state[body.name]
        if isinstance(body, MechRigid) or (isinstance(body, BeamMember) and body.name not in flex_members):
            # a rigid body, or a beam member taken as rigid (--flexible cylinders / names)
            bodies.append(RigidBody(name=body.name, mass=body.mass, inertia=body.inertia,
                                    position=(float(r[0]), float(r[1])), angle=th))
            owner[body.name] = body.name
            for p, loc in body.local_points.items():
                anchors[(body.name, p)] = Anchor(body=body.name, offset=(float(loc[0]), float(loc[1])))
        elif isinstance(body, BeamMember):
            pieces, member_anchors, welds = member_beams(body, {p: global_point(body.name, p) for p in body.points})
            for name, xa, xb, n_el in pieces:
                beams.append(Beam(name=name, start=xa, end=xb, n_elements=n_el, section=body.section,
                                  material=body.material))
                owner[name] = body.name
            joints.extend(Joint(name=wname, kind="clamp", a=wa, b=wb) for wname, wa, wb in welds)
            anchors.update({(body.name, p): a for p, a in member_anchors.items()})
            for em in body.extra_masses:
                at = anchors[(body.name, em.point)]
                add_lumped(at, global_point(body.name, em.point), body.name, em.mass, em.inertia,
                           f"{body.name}:{em.point}")
        else:
            pc.add(f"body '{body.name}': type {type(body).__name__} is not supported by the nonlinear method")

    def anchor(body: str | None, point: str, what: str) -> Any:
        if body is None:
            return None
        a = anchors.get((body, point))
        if a is None:
            pc.add(f"{what}: point '{point}' of body '{body}' is not a beam-segment end or a rigid-body point")
        return a

    for pin in mechanism.pins:
        b = anchor(pin.body, pin.point, f"pin '{pin.name}'")
        a = anchor(pin.other, pin.point, f"pin '{pin.name}'") if pin.other is not None else None
        drive = None
        if pin.name in case.drivers:
            drive = PrescribedAngle(signal=case.drivers[pin.name].minus_value_at(t0))
        if b is not None and (pin.other is None or a is not None):
            joints.append(Joint(name=pin.name, kind="revolute", b=b, a=a, drive=drive))
    distances = []
    springs = []
    for c in mechanism.cylinders:
        b = anchor(c.rod_body, c.rod_end, f"cylinder '{c.name}'")
        a = anchor(c.base_body, c.base, f"cylinder '{c.name}'") if c.base_body is not None else None
        gp = tuple(float(v) for v in global_point(None, c.base)) if c.base_body is None else ()
        if c.name in case.drivers:
            length = case.drivers[c.name]
        elif c.name in case.locked:
            length = None
        else:
            pc.add(f"cylinder '{c.name}': neither driven nor locked in case '{case.name}'")
            continue
        if b is None or (c.base_body is not None and a is None):
            pass  # the missing anchor is reported above; building the element would hide it
        elif c.name in flex_cylinders:
            springs.append(CompliantCylinder(name=c.name, b=b, a=a, ground_point=gp, length=length,
                                             stiffness=_remember_last(c.stiffness),
                                             damping=spec.cylinder_damping(c.name)))
        else:
            distances.append(DistanceConstraint(name=c.name, b=b, a=a, ground_point=gp, length=length))
        if c.base_body is not None:
            add_lumped(a, global_point(c.base_body, c.base), c.base_body, c.barrel_mass, 0.0, f"{c.name}:barrel")
        if c.rod_body is not None:
            add_lumped(b, global_point(c.rod_body, c.rod_end), c.rod_body, c.rod_mass, 0.0, f"{c.name}:rod")
    sliders = []
    for sj in mechanism.sliders:
        if sj.name in case.drivers:
            pc.add(f"slider '{sj.name}': driven sliders are not supported by the nonlinear method")
        b = anchor(sj.body, sj.point, f"slider '{sj.name}'")
        a = anchor(sj.other, sj.point, f"slider '{sj.name}'") if sj.other is not None else None
        if sj.other is not None and a is None:
            # the guide's body need not carry the point: anchor the guide at that body's centre
            pc.problems.pop()
            a = Anchor(body=sj.other) if any(bb.name == sj.other for bb in bodies) else None
            if a is None:
                pc.add(f"slider '{sj.name}': guide body '{sj.other}' must be a rigid body for the nonlinear method")
        if b is not None and (sj.other is None or a is not None):
            p0 = global_point(sj.body, sj.point)
            th_other = body_state[sj.other][1] if sj.other is not None else 0.0
            c, s_ = math.cos(th_other), math.sin(th_other)
            d = (c * sj.direction[0] - s_ * sj.direction[1], s_ * sj.direction[0] + c * sj.direction[1])
            sliders.append(SliderConstraint(name=sj.name, b=b, a=a, point=(float(p0[0]), float(p0[1])),
                                            direction=(float(d[0]), float(d[1]))))
    loads = []
    acting = mechanism.acting_loads(case)
    for pl in mechanism.payloads:
        if pl.name in acting:
            add_lumped(anchor(pl.body, pl.point, f"payload '{pl.name}'"), global_point(pl.body, pl.point), pl.body,
                       pl.mass, pl.inertia, f"payload:{pl.name}")
    for f in mechanism.forces:
        if f.name in acting:
            at = anchor(f.body, f.point, f"force '{f.name}'")
            if at is not None:
                loads.append(PointLoad(name=f.name, at=at, force=tuple(float(v) for v in f.vector),
                                       scale=f.scale))
    outputs = []
    for p in mechanism.points:
        carriers = [b.name for b in mechanism.bodies if p in b.local_points]
        if carriers and (carriers[0], p) in anchors:
            outputs.append(PointOutput(name=p, at=anchors[(carriers[0], p)]))
    pc.raise_if_any()
    model = FlexibleSystem(
        name=mechanism.name, dim=2, beams=tuple(beams), bodies=tuple(bodies), point_masses=tuple(masses),
        joints=tuple(joints), loads=tuple(loads), outputs=tuple(outputs), distances=tuple(distances),
        sliders=tuple(sliders), cylinders=tuple(springs), rayleigh_beta=spec.rayleigh_beta,
        rayleigh_alpha=spec.rayleigh_alpha,
        gravity=(float(case.gravity[0]), float(case.gravity[1])),
    )
    system = System2D(model)
    # initial velocities (and accelerations): the rigid field of each mechanism body
    v0 = np.zeros(system.n_tan)
    a0 = np.zeros(system.n_tan)
    node_owner = [(int(n), owner[name]) for name, nodes in system.beam_nodes.items() for n in nodes]
    node_owner += [(int(n), owner[name]) for name, n in system.body_node.items()]
    for n, body_name in node_owner:
        r, _, rd, om = body_state[body_name]
        rdd, al = body_acc[body_name]
        rel = system.node_X0[n] - r
        perp = np.array([-rel[1], rel[0]])
        v0[3 * n: 3 * n + 2] = rd + om * perp
        v0[3 * n + 2] = om
        a0[3 * n: 3 * n + 2] = rdd + al * perp - om * om * rel
        a0[3 * n + 2] = al
    system.initial_velocity = v0
    system.rigid_acceleration0 = a0
    setattr(system, "body_owner", dict(owner))  # flexible-system body -> mechanism body (mesh fields)
    return model, system, v0


def spring_force_history(system: Any, traj: Any) -> FloatArray:
    """Axial force (N, tension positive) of every compliant cylinder at the output times, (n_t, n_c)."""
    return np.asarray(system.spring_force_history(np.asarray(traj.q), np.asarray(traj.v), traj.time))


def apply_mechanism_state(system: Any, path: str, t_start: float) -> None:
    """Start ``system`` (a converted mechanism, `convert`) from a state file on its mesh (the
    converted model's beams and bodies, `flexdyn.nonlinear.given_state`): displacements from the
    rigid pose at the start, velocities relative to the rigid motion (added to it)."""
    from flexdyn.nonlinear.given_state import apply_state_file

    apply_state_file(system, path, t_start, base_velocity=np.asarray(system.initial_velocity, dtype=float).copy())


def mechanism_end_state(mechanism: Any, case: Any, t_end: float, q: FloatArray, v: FloatArray, *,
                        flexible: str | Sequence[str] = "all") -> dict[str, Any]:
    """The state ``(q, v)`` of a nonlinear mechanism run at ``t_end`` per part, as a case starting
    at that time reads it: displacements from the rigid pose there, velocities relative to the
    rigid motion there (the converted model at the end time)."""
    from flexdyn.nonlinear.given_state import part_states

    at_end = dataclasses.replace(case, t_start=t_end, t_end=t_end + case.dt, state_file=None)
    _, system_end, _ = convert(mechanism, at_end, flexible=flexible)
    # part_states measures from system_end's reference configuration: the rigid pose at t_end
    return part_states(system_end, q, v - np.asarray(system_end.initial_velocity, dtype=float))


def run(mechanism: Any, case: Any, options: NonlinearOptions | None = None, *, progress: bool = False
        ) -> SimulationResult:
    """Simulate ``case`` of ``mechanism`` on the nonlinear engine (see the module docstring).

    The output grid is the case's; each output step takes ``options.substeps`` nonlinear steps
    (or steps of ``options.dt``, which must then divide the case's step)."""
    from flexdyn.kinematics.planar import point_trajectory, solve_kinematics
    from flexdyn.nonlinear.integrator import simulate_problem
    from flexdyn.nonlinear.quasi_static import lowest_frequency, quasi_static_start, static_path
    from flexdyn.nonlinear.simulate import result_from_trajectory

    opts = options if options is not None else NonlinearOptions()
    substeps = opts.substeps
    if opts.dt is not None:
        substeps = max(1, round(case.dt / opts.dt))
        if abs(substeps * opts.dt - case.dt) > 1e-9 * case.dt:
            raise ModelError(f"nonlinear: option dt = {opts.dt!r} s must divide the case's step {case.dt:g} s "
                             "(the output grid); or give substeps")
    rho = opts.rho()
    if opts.state_file is None and case.state_file is not None:  # the case's given start
        opts = dataclasses.replace(opts, state_file=case.state_file, initial_state=None)
    start = opts.start(("static", "undeformed", "quasi-static", "given"), "static", "planar mechanisms")
    flexible = opts.flexible
    damping = mechanism.damping.overridden_by(opts)  # the file's [damping], parts replaced by options
    zeta = damping.modal_ratio
    flex_members, flex_cylinders = flexible_parts(mechanism, flexible)
    model, system, _ = convert(mechanism, case, flexible=flexible, damping=damping)
    if start == "given":
        apply_mechanism_state(system, str(opts.state_file), case.t_start)
    elif start != "undeformed":
        quasi_static_start(system, case.t_start, inertia=start == "quasi-static")
    beta = damping.rayleigh_beta
    try:
        omega1: float | None = lowest_frequency(system, case.t_start)
    except (ModelError, np.linalg.LinAlgError):
        omega1 = None  # no elastic mode (rigid bodies only) or a free rigid-body motion
    if zeta > 0:
        if omega1 is None:
            omega1 = lowest_frequency(system, case.t_start)  # raises the reason
        # KED damps every mode by zeta; the nonlinear beams and oil columns take stiffness-
        # proportional damping beta = 2 zeta / omega_1, exact for the first mode at the start
        # (which carries the deviation) and heavier for the higher modes (zeta omega / omega_1)
        beta += 2.0 * zeta / omega1
        model = dataclasses.replace(model, rayleigh_beta=beta)
        system.model = model  # System2D reads the damping from its model at every evaluation
    traj = simulate_problem(system, t0=case.t_start, t_end=case.t_end, dt=case.dt / substeps, rho_inf=rho,
                            output_every=substeps, progress=progress, **opts.integrator_arguments(2))
    base = result_from_trajectory(model, system, traj)
    signals = {k: v for k, v in base.signals.items() if not k.startswith(("joint_angle:", "joint_velocity:", "joint_torque:"))}
    units = dict(base.units)
    q_hist = np.asarray(traj.q)
    rigid = solve_kinematics(mechanism, case.name, times=traj.time)
    for p in mechanism.points:
        carriers = [b.name for b in mechanism.bodies if p in b.local_points]
        rp = point_trajectory(mechanism, rigid.q, p, carriers[0] if carriers else None)
        if f"point:{p}" not in signals:
            if carriers:  # every point of a body is an output of the flexible model (convert)
                raise ModelError(f"point '{p}' of body '{carriers[0]}' has no anchor in the nonlinear model")
            signals[f"point:{p}"] = rp  # a ground point does not move
        signals[f"rigid_point:{p}"] = rp
        signals[f"deviation:{p}"] = signals[f"point:{p}"] - rp
        units.update({f"point:{p}": "m", f"rigid_point:{p}": "m", f"deviation:{p}": "m"})
    # static part of the deviation: the equilibrium at rest in the configuration of each instant
    # (gravity and loads, no inertia), solved on at most 201 instants and interpolated by a cubic
    # spline (the sag varies with the configuration, smoothly)
    from scipy.interpolate import CubicSpline

    n_t = len(traj.time)
    pick = np.unique(np.linspace(0, n_t - 1, min(n_t, 201)).round().astype(int))
    q_static = np.asarray(static_path(system, traj.time[pick], [traj.q[i] for i in pick]))
    for o in model.outputs:
        rp = signals[f"rigid_point:{o.name}"]
        sag = system.anchor_positions(q_static, o.at) - rp[pick]
        sag_all = CubicSpline(traj.time[pick], sag, axis=0)(traj.time) if len(pick) > 3 else sag
        signals[f"static_deviation:{o.name}"] = sag_all
        signals[f"dynamic_deviation:{o.name}"] = signals[f"deviation:{o.name}"] - sag_all
        units.update({f"static_deviation:{o.name}": "m", f"dynamic_deviation:{o.name}": "m"})
    spring_force = spring_force_history(system, traj) if system.springs else np.zeros((len(traj.time), 0))
    spring_index = {sp[0].name: i for i, sp in enumerate(system.springs)}
    for c in mechanism.cylinders:
        if c.name in spring_index:
            cy = system.springs[spring_index[c.name]][0]
            F = spring_force[:, spring_index[c.name]]
            b, a, gp = cy.b, cy.a, cy.ground_point
        elif c.name in system.distance_rows:
            dc = next(d for d in model.distances if d.name == c.name)
            F = np.asarray(traj.lam)[:, system.distance_rows[c.name]]
            b, a, gp = dc.b, dc.a, dc.ground_point
        else:
            continue
        pb = system.anchor_positions(q_hist, b)
        pa = system.anchor_positions(q_hist, a) if a is not None else np.asarray(gp)[None, :]
        signals[f"cylinder_length:{c.name}"] = np.linalg.norm(pb - pa, axis=1)
        signals[f"cylinder_force:{c.name}"] = F
        signals[f"cylinder_pressure:{c.name}"] = np.where(F < 0, -F / c.piston_area, F / c.annulus_area)
        units.update({f"cylinder_length:{c.name}": "m", f"cylinder_force:{c.name}": "N", f"cylinder_pressure:{c.name}": "Pa"})
    for pin in mechanism.pins:
        if pin.name in case.drivers:
            ang, vel = system.joint_motion(q_hist, traj.v, pin.name)
            shift = float(case.drivers[pin.name].evaluate(case.t_start)[0][0])
            signals[f"joint_angle:{pin.name}"] = ang + shift
            signals[f"joint_velocity:{pin.name}"] = vel
            signals[f"joint_torque:{pin.name}"] = system.drive_torque(traj, pin.name)
            units.update({f"joint_angle:{pin.name}": "rad", f"joint_velocity:{pin.name}": "rad/s",
                          f"joint_torque:{pin.name}": "N m"})
    fields = mechanism_fields(mechanism, model, system, traj, rigid.q, signals)
    meta = dict(base.meta)
    meta["final_state"] = (np.asarray(traj.q[-1], dtype=float).copy(), np.asarray(traj.v[-1], dtype=float).copy())
    meta.update({"case": case.name, "end_effector": case.end_effector, "substeps": substeps, "rho_inf": rho,
                 "dt_s": case.dt / substeps,
                 "flexible_members": list(flex_members), "flexible_cylinders": list(flex_cylinders), "initial_state": start, "damping_ratio": zeta,
                 "rayleigh_beta_s": beta, "rayleigh_alpha_per_s": damping.rayleigh_alpha,
                 "cylinder_damping_N_s_per_m": {c: damping.cylinder_damping(c) for c in flex_cylinders},
                 "frequency_1_hz_start": None if omega1 is None else omega1 / (2 * math.pi),
                 "note": "links geometrically exact beams; flexible cylinders oil springs in series with the "
                         "prescribed piston motion, the others rigid distance constraints"})
    if not math.isfinite(float(np.max(np.abs(signals[f"deviation:{case.end_effector}"])))):
        raise ModelError("nonlinear run produced non-finite positions")
    q_end, v_end = meta["final_state"]
    end_state = mechanism_end_state(mechanism, case, float(traj.time[-1]), q_end, v_end, flexible=flexible)
    return SimulationResult(method="nonlinear", time=traj.time, signals=signals, units=units, meta=meta, stats=traj.stats,
                            fields=fields, end_state=end_state)


def mechanism_fields(mechanism: Any, model: Any, system: Any, traj: Any, rigid_q: FloatArray, signals: dict[str, FloatArray]) -> Any:
    """The mesh fields of a mechanism run, the elastic part measured from the rigid kinematics
    ``rigid_q`` (n_t, 3 n_bodies) of the body carrying each node (`flexdyn.nonlinear.fields`)."""
    from flexdyn.nonlinear.fields import system_fields

    if base_fields_missing(model):
        return None
    q0 = rigid_q[0]
    n_t = len(rigid_q)

    def rigid_motion(body: str | None, X: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        parent = getattr(system, "body_owner", {}).get(body) if body is not None else None
        if parent is None:
            return np.broadcast_to(X, (n_t, *X.shape)).copy(), np.zeros(n_t)
        k = mechanism.body_index(parent)
        rel = X - q0[3 * k: 3 * k + 2]
        turn = rigid_q[:, 3 * k + 2] - q0[3 * k + 2]
        c, s_ = np.cos(turn)[:, None], np.sin(turn)[:, None]
        moved = np.stack([c * rel[:, 0] - s_ * rel[:, 1], s_ * rel[:, 0] + c * rel[:, 1]], axis=2)
        return rigid_q[:, None, 3 * k: 3 * k + 2] + moved, turn

    sf = system.element_section_forces(np.asarray(traj.q))
    vm = np.full(sf.shape[:2], np.nan)
    for beam in model.beams:
        if beam.section is not None and beam.section.points:
            from flexdyn.fem.stress import section_stresses

            sl = system.beam_elements[beam.name]
            n_el = sl.stop - sl.start
            vm[:, sl] = section_stresses(beam.section, sf[:, sl].reshape(-1, 3)).max_von_mises.reshape(-1, n_el)
    forces = {c.name: signals[f"cylinder_force:{c.name}"] for c in mechanism.cylinders if f"cylinder_force:{c.name}" in signals}
    return system_fields(model, system, np.asarray(traj.q), traj.time, sf, vm, cylinder_forces=forces, rigid_motion=rigid_motion)


def base_fields_missing(model: Any) -> bool:
    """A model without beams has no mesh to keep."""
    return not model.beams

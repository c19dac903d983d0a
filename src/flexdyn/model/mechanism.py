"""Planar mechanisms: bodies, joints, cylinders, loads and load cases (the *model*).

Conventions
-----------
* Every named point is given once, in global coordinates of the **assembly pose** written in the
  file (x to the right, y up, m). A point that no body carries is fixed to the ground.
* A body's frame has its origin at the body's centre of mass and its axes parallel to the global
  axes in the assembly pose. Its generalized coordinates are ``q_b = (x, y, theta)``: the global
  position of the CoM (m) and the rotation from the assembly pose (rad, counter-clockwise). The
  assembly pose is therefore ``q = (com_x, com_y, 0)`` for every body.
* `local_points` are the points a body carries, in its body frame (m).
* Pins name one point and two bodies, or one body and the ground. A slider (prismatic joint)
  lets a body translate along a fixed global direction through one of its points, without
  rotating. A cylinder runs between two points, each carried by a body or the ground.

The mechanism is a constant description; solvers (`flexdyn.kinematics.planar`,
`flexdyn.rigid`) keep their state apart from it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexdyn.model.damping import NO_DAMPING, Damping
from flexdyn.errors import ModelError
from flexdyn.model.hydraulics import HydraulicCylinder
from flexdyn.model.material import Material
from flexdyn.model.sections import Section
from flexdyn.model.signals import Signal

FloatArray = NDArray[np.float64]
Vec2 = tuple[float, float]

GROUND = "ground"


def _finite_vec(v: Vec2) -> bool:
    return len(v) == 2 and all(isinstance(c, (int, float)) and math.isfinite(c) for c in v)


@dataclass(frozen=True, slots=True, kw_only=True)
class PointMass:
    """A mass lumped at a point of a body (extra mass of a member, a payload, a cylinder end).

    Parameters
    ----------
    point
        Name of the point.
    mass
        kg (>= 0).
    inertia
        Own moment of inertia about the point, kg m^2 (>= 0).
    """

    point: str
    mass: float
    inertia: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        if not (math.isfinite(self.mass) and self.mass >= 0):
            problems.append(f"point mass at '{self.point}': mass = {self.mass!r} kg must be non-negative")
        if not (math.isfinite(self.inertia) and self.inertia >= 0):
            problems.append(f"point mass at '{self.point}': inertia = {self.inertia!r} kg m^2 must be non-negative")
        if problems:
            raise ModelError(problems)


def _local(points: Mapping[str, Vec2], com: Vec2) -> dict[str, Vec2]:
    return {name: (p[0] - com[0], p[1] - com[1]) for name, p in points.items()}


@dataclass(frozen=True, slots=True, kw_only=True)
class RigidBody:
    """A rigid body.

    Parameters
    ----------
    name
        Body name.
    points
        The points it carries: name -> global coordinates in the assembly pose, m.
    mass
        kg (>= 0; a massless body is allowed, e.g. a guide).
    com
        Centre of mass, global coordinates in the assembly pose, m.
    inertia
        Moment of inertia about the CoM, kg m^2.

    Attributes
    ----------
    local_points
        Points in the body frame, m.
    segments
        Always empty for a rigid body (it has no beam segments).
    """

    name: str
    points: Mapping[str, Vec2]
    mass: float
    com: Vec2
    inertia: float
    local_points: Mapping[str, Vec2] = field(init=False, repr=False)
    segments: tuple[tuple[str, str], ...] = field(init=False, default=())

    def __post_init__(self) -> None:
        problems = []
        if not (math.isfinite(self.mass) and self.mass >= 0):
            problems.append(f"body '{self.name}': mass = {self.mass!r} kg must be non-negative")
        if not (math.isfinite(self.inertia) and self.inertia >= 0):
            problems.append(f"body '{self.name}': inertia = {self.inertia!r} kg m^2 must be non-negative")
        if not _finite_vec(self.com):
            problems.append(f"body '{self.name}': com = {self.com!r} m must be two finite coordinates")
        if not self.points:
            problems.append(f"body '{self.name}': carries no points; list at least one in 'points'")
        if problems:
            raise ModelError(problems)
        object.__setattr__(self, "local_points", _local(self.points, self.com))

    @property
    def kind(self) -> str:
        return "rigid"


@dataclass(frozen=True, slots=True, kw_only=True)
class BeamMember:
    """A member made of straight beam segments (flexible in the KED and nonlinear methods).

    Parameters
    ----------
    name
        Member name.
    points
        The points it carries (segment ends and any other), global assembly-pose coordinates, m.
    segments
        Pairs of point names; each pair is one straight beam. An L-shaped rocker D-E-C is
        ``(("D", "E"), ("E", "C"))``.
    section, material
        Cross-section and material of every segment.
    n_elements
        Number of beam elements per segment (used by the flexible methods).
    extra_masses
        Lumped masses at points (bearings, eyes, counterweights).

    Attributes
    ----------
    mass
        rho A sum(L) + extra masses, kg.
    com
        Centre of mass in the assembly pose, global, m.
    inertia
        About the CoM, kg m^2: per segment m L^2/12 + rho Iz L (slender beam plus section rotary
        inertia) + m d^2 (parallel axes), plus every extra mass (own inertia + m d^2).
    local_points
        Points in the body frame, m.
    """

    name: str
    points: Mapping[str, Vec2]
    segments: tuple[tuple[str, str], ...]
    section: Section
    material: Material
    n_elements: int = 4
    extra_masses: tuple[PointMass, ...] = ()
    mass: float = field(init=False)
    com: Vec2 = field(init=False)
    inertia: float = field(init=False)
    local_points: Mapping[str, Vec2] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        problems = []
        if not self.segments:
            problems.append(f"member '{self.name}': needs at least one segment (a pair of point names)")
        for a, b in self.segments:
            for p in (a, b):
                if p not in self.points:
                    problems.append(f"member '{self.name}': segment point '{p}' is not among its points")
            if a in self.points and b in self.points:
                length = math.dist(self.points[a], self.points[b])
                if not length > 0:
                    problems.append(f"member '{self.name}': segment {a}-{b} has zero length")
        for extra in self.extra_masses:
            if extra.point not in self.points:
                problems.append(f"member '{self.name}': extra mass at '{extra.point}' is not among its points")
        if not (isinstance(self.n_elements, int) and self.n_elements >= 1):
            problems.append(f"member '{self.name}': n_elements = {self.n_elements!r} must be a positive integer")
        if problems:
            raise ModelError(problems)
        rho, A, Iz = self.material.rho, self.section.A, self.section.Iz
        masses, centres, own = [], [], []
        for a, b in self.segments:
            pa, pb = np.asarray(self.points[a]), np.asarray(self.points[b])
            length = float(np.linalg.norm(pb - pa))
            m = rho * A * length
            masses.append(m)
            centres.append(0.5 * (pa + pb))
            own.append(m * length**2 / 12.0 + rho * Iz * length)
        for extra in self.extra_masses:
            masses.append(extra.mass)
            centres.append(np.asarray(self.points[extra.point], dtype=float))
            own.append(extra.inertia)
        m_arr = np.asarray(masses)
        c_arr = np.asarray(centres)
        total = float(m_arr.sum())
        if total > 0:
            com_arr = (m_arr[:, None] * c_arr).sum(axis=0) / total
        else:
            com_arr = c_arr[: len(self.segments)].mean(axis=0)
        inertia = float(np.sum(own) + np.sum(m_arr * np.sum((c_arr - com_arr) ** 2, axis=1)))
        object.__setattr__(self, "mass", total)
        object.__setattr__(self, "com", (float(com_arr[0]), float(com_arr[1])))
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "local_points", _local(self.points, self.com))

    @property
    def kind(self) -> str:
        return "member"

    def segment_lengths(self) -> tuple[float, ...]:
        """Length of each segment, m."""
        return tuple(math.dist(self.points[a], self.points[b]) for a, b in self.segments)


Body = RigidBody | BeamMember


@dataclass(frozen=True, slots=True, kw_only=True)
class PinJoint:
    """A revolute joint at ``point`` between ``body`` and ``other`` (a body name or ``None`` = ground).

    ``reference`` (optional) is a second point of ``body``: the joint angle is the angle of the
    line from the pin to it, measured counter-clockwise from the x axis of a frame fixed to
    ``other`` (the global x axis when ``other`` is the ground; ``other``'s frame coincides with the
    global axes in the assembly pose). A load case may drive a pin with a reference by an angle
    signal (a motor).
    """

    name: str
    point: str
    body: str
    other: str | None = None
    reference: str | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class SliderJoint:
    """A prismatic joint: ``body`` translates along a guide and does not rotate relative to it.

    The guide is the line through ``point`` (its assembly-pose position) along ``direction``
    (global in the assembly pose; a unit vector after normalisation), fixed to ``other`` (a
    body that turns the guide with it) or to the ground (``other = None``). ``point`` is a point
    of ``body``; ``other`` need not list it.
    """

    name: str
    point: str
    body: str
    direction: Vec2
    other: str | None = None

    def __post_init__(self) -> None:
        if not _finite_vec(self.direction) or math.hypot(*self.direction) == 0:
            raise ModelError(f"slider '{self.name}': direction = {self.direction!r} must be a non-zero 2-vector")
        n = math.hypot(*self.direction)
        object.__setattr__(self, "direction", (self.direction[0] / n, self.direction[1] / n))


@dataclass(frozen=True, slots=True, kw_only=True)
class Cylinder:
    """A hydraulic cylinder between two points (a kinematic length constraint in the rigid model).

    Parameters
    ----------
    name
        Cylinder name.
    base, rod_end
        Point names: the barrel end (``from`` in the file) and the rod eye (``to``).
    base_body, rod_body
        Body carrying each end, or ``None`` for the ground.
    hydraulic
        Bore, rod, stroke, minimum length, dead and hose volumes and bulk modulus of one
        cylinder (`flexdyn.model.hydraulics.HydraulicCylinder`); its stiffness serves the flexible
        methods.
    count
        Identical cylinders acting in parallel in this plane (the planar model carries their
        sum: areas, forces and stiffness are ``count`` times one cylinder's).
    barrel_mass, rod_mass
        Masses of all ``count`` barrels and rods, lumped at the base and at the rod eye of the
        carrying bodies, kg (the rigid model has no separate cylinder bodies; an end on the
        ground carries its mass to the ground).
    """

    name: str
    base: str
    rod_end: str
    base_body: str | None
    rod_body: str | None
    hydraulic: HydraulicCylinder
    count: int = 1
    barrel_mass: float = 0.0
    rod_mass: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        for key in ("barrel_mass", "rod_mass"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                problems.append(f"cylinder '{self.name}': {key} = {value!r} kg must be non-negative")
        if not (isinstance(self.count, int) and not isinstance(self.count, bool) and self.count >= 1):
            problems.append(f"cylinder '{self.name}': count = {self.count!r} must be a positive integer")
        if self.base == self.rod_end:
            problems.append(f"cylinder '{self.name}': both ends are the point '{self.base}'")
        if problems:
            raise ModelError(problems)

    @property
    def bore(self) -> float:
        """Piston diameter, m."""
        return self.hydraulic.bore

    @property
    def rod(self) -> float:
        """Rod diameter, m."""
        return self.hydraulic.rod

    @property
    def min_length(self) -> float:
        """Pin-to-pin length fully retracted, m."""
        return self.hydraulic.min_length

    @property
    def stroke(self) -> float:
        """m."""
        return self.hydraulic.stroke

    @property
    def max_length(self) -> float:
        """Fully extended pin-to-pin length, m."""
        return self.hydraulic.max_length

    @property
    def piston_area(self) -> float:
        """Piston-side area of all ``count`` cylinders, m^2."""
        return self.count * self.hydraulic.areas[0]

    @property
    def annulus_area(self) -> float:
        """Rod-side (annulus) area of all ``count`` cylinders, m^2."""
        return self.count * self.hydraulic.areas[1]

    def stiffness(self, length: FloatArray | float) -> FloatArray:
        """Axial oil stiffness of all ``count`` cylinders locked at pin-to-pin ``length`` (m), N/m."""
        return self.count * self.hydraulic.stiffness(length)


@dataclass(frozen=True, slots=True, kw_only=True)
class Payload:
    """A mass carried at a point of a body (tong, workpiece), kg and kg m^2 about the point."""

    name: str
    point: str
    body: str
    mass: float
    inertia: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass >= 0):
            raise ModelError(f"payload '{self.name}': mass = {self.mass!r} kg must be non-negative")
        if not (math.isfinite(self.inertia) and self.inertia >= 0):
            raise ModelError(f"payload '{self.name}': inertia = {self.inertia!r} kg m^2 must be non-negative")


@dataclass(frozen=True, slots=True, kw_only=True)
class PointForce:
    """An external force at a point of a body: ``vector`` (global, N) times ``scale(t)`` (1)."""

    name: str
    point: str
    body: str
    vector: Vec2
    scale: Signal | None = None

    def __post_init__(self) -> None:
        if not _finite_vec(self.vector):
            raise ModelError(f"force '{self.name}': vector = {self.vector!r} N must be two finite numbers")


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadCase:
    """One prescribed motion of the mechanism.

    Parameters
    ----------
    name
        Case name (``"lifting"``).
    drivers
        Cylinder name -> length signal (m), or pin name -> joint-angle signal (rad).
    locked
        Cylinders held at their assembly-pose length.
    t_start, t_end, dt
        Time span and output step, s.
    end_effector
        Named point whose path is the result of interest.
    gravity
        Acceleration of gravity, global, m/s^2.
    loads
        Names of the payloads and forces that act in this case; empty: all of them act
        (`Mechanism.acting_loads`).
    state_file
        A given initial elastic state and velocity (CSV, docs/model-format.md), absolute or
        relative to the working directory (the loader resolves the file's key against the model
        file); KED and the nonlinear method start from it.
    """

    name: str
    drivers: Mapping[str, Signal]
    locked: tuple[str, ...]
    t_start: float
    t_end: float
    dt: float
    end_effector: str
    gravity: Vec2 = (0.0, -9.81)
    loads: tuple[str, ...] = ()
    state_file: str | None = None

    def __post_init__(self) -> None:
        problems = []
        if not (math.isfinite(self.t_start) and math.isfinite(self.t_end) and self.t_end > self.t_start):
            problems.append(
                f"case '{self.name}': t_end = {self.t_end!r} s must be after t_start = {self.t_start!r} s"
            )
        if not (math.isfinite(self.dt) and self.dt > 0):
            problems.append(f"case '{self.name}': dt = {self.dt!r} s must be positive")
        elif not problems and (self.t_end - self.t_start) / self.dt > 1_000_000:
            problems.append(
                f"case '{self.name}': {(self.t_end - self.t_start) / self.dt:.3g} output steps; at most 1e6 allowed"
            )
        if not _finite_vec(self.gravity):
            problems.append(f"case '{self.name}': gravity = {self.gravity!r} m/s^2 must be two finite numbers")
        if problems:
            raise ModelError(problems)

    def times(self) -> FloatArray:
        """The output time grid, s (t_end included)."""
        n = int(math.floor((self.t_end - self.t_start) / self.dt + 1e-9))
        t = self.t_start + self.dt * np.arange(n + 1)
        if self.t_end - t[-1] > 1e-9 * self.dt:
            t = np.append(t, self.t_end)
        return np.asarray(t, dtype=float)


@dataclass(frozen=True, slots=True, kw_only=True)
class Mechanism:
    """A planar mechanism: the constant description every solver reads.

    Parameters
    ----------
    name
        Model name.
    points
        Every named point: global coordinates in the assembly pose, m.
    bodies
        Rigid bodies and beam members, in file order (this order fixes the coordinates
        ``q = (x_0, y_0, theta_0, x_1, ...)``).
    pins, sliders, cylinders
        Joints and actuators.
    payloads, forces
        Loads that load cases may select.
    cases
        Load cases by name.
    description
        Free text from the file.
    """

    name: str
    points: Mapping[str, Vec2]
    bodies: tuple[Body, ...]
    pins: tuple[PinJoint, ...] = ()
    sliders: tuple[SliderJoint, ...] = ()
    cylinders: tuple[Cylinder, ...] = ()
    payloads: tuple[Payload, ...] = ()
    forces: tuple[PointForce, ...] = ()
    cases: Mapping[str, LoadCase] = field(default_factory=dict)
    description: str = ""
    damping: Damping = NO_DAMPING

    def __post_init__(self) -> None:
        problems = validate_topology(self)
        problems += [f"damping: cylinders.{n}: no cylinder '{n}'" for n in self.damping.cylinders
                     if not any(c.name == n for c in self.cylinders)]
        if problems:
            raise ModelError(problems)

    def body_index(self, name: str) -> int:
        """Index of a body in `bodies` (its coordinates are ``q[3*i:3*i+3]``)."""
        for i, body in enumerate(self.bodies):
            if body.name == name:
                return i
        raise KeyError(f"no body '{name}' in mechanism '{self.name}'")

    def body(self, name: str) -> Body:
        return self.bodies[self.body_index(name)]

    def cylinder(self, name: str) -> Cylinder:
        for c in self.cylinders:
            if c.name == name:
                return c
        raise KeyError(f"no cylinder '{name}' in mechanism '{self.name}'")

    def carriers(self, point: str) -> list[str]:
        """Names of the bodies carrying ``point`` (empty: the point is on the ground)."""
        return [b.name for b in self.bodies if point in b.points]

    def assembly_pose(self) -> FloatArray:
        """Coordinates of the assembly pose written in the file, shape (3 * n_bodies,)."""
        q = np.zeros(3 * len(self.bodies))
        for i, body in enumerate(self.bodies):
            q[3 * i : 3 * i + 2] = body.com
        return q

    def characteristic_length(self) -> float:
        """Size of the mechanism (diagonal of the points' bounding box), m; scales tolerances."""
        xy = np.asarray(list(self.points.values()), dtype=float)
        span = float(np.linalg.norm(xy.max(axis=0) - xy.min(axis=0))) if len(xy) else 0.0
        return span if span > 0 else 1.0

    def acting_loads(self, case: LoadCase) -> set[str]:
        """Names of the payloads and forces acting in ``case``: those it lists, or all of them
        when it lists none."""
        if case.loads:
            return set(case.loads)
        return {p.name for p in self.payloads} | {f.name for f in self.forces}

    def case(self, name: str | None) -> LoadCase:
        """The load case ``name``; with ``None``, the only case (error if there are several)."""
        if name is None:
            if len(self.cases) == 1:
                return next(iter(self.cases.values()))
            raise ModelError(
                f"mechanism '{self.name}' has {len(self.cases)} load cases ({', '.join(self.cases) or 'none'}); "
                "name one with --case"
            )
        if name not in self.cases:
            raise ModelError(
                f"mechanism '{self.name}': no load case '{name}'; known: {', '.join(self.cases) or 'none'}"
            )
        return self.cases[name]


def validate_topology(mech: Mechanism) -> list[str]:
    """Every cross-reference problem of a mechanism (names, points, drivers), as messages."""
    problems: list[str] = []
    body_names = [b.name for b in mech.bodies]
    seen: set[str] = set()
    for name in body_names:
        if name in seen:
            problems.append(f"body '{name}' is defined twice")
        if name == GROUND:
            problems.append(f"body name '{GROUND}' is reserved for the ground")
        seen.add(name)
    if not mech.bodies:
        problems.append(f"mechanism '{mech.name}': has no bodies")
    for body in mech.bodies:
        for p, xy in body.points.items():
            if p not in mech.points:
                problems.append(f"body '{body.name}': point '{p}' is not defined in [points]")
            elif tuple(xy) != tuple(mech.points[p]):
                problems.append(f"body '{body.name}': point '{p}' coordinates differ from [points]")

    def on(body: str | None, point: str, what: str) -> None:
        if point not in mech.points:
            problems.append(f"{what}: point '{point}' is not defined in [points]")
            return
        if body is None:
            return
        if body not in body_names:
            problems.append(f"{what}: body '{body}' is not defined")
            return
        if point not in mech.body(body).points:
            problems.append(f"{what}: point '{point}' is not carried by body '{body}'")

    names: dict[str, str] = {}

    def unique(name: str, kind: str) -> None:
        if name in names:
            problems.append(f"{kind} '{name}': name already used by a {names[name]}")
        names[name] = kind

    for pin in mech.pins:
        unique(pin.name, "pin")
        on(pin.body, pin.point, f"pin '{pin.name}'")
        if pin.other is not None:
            on(pin.other, pin.point, f"pin '{pin.name}'")
            if pin.other == pin.body:
                problems.append(f"pin '{pin.name}': joins body '{pin.body}' to itself")
        if pin.reference is not None:
            on(pin.body, pin.reference, f"pin '{pin.name}' reference")
            if pin.reference == pin.point:
                problems.append(f"pin '{pin.name}': reference point must differ from the pin point '{pin.point}'")
            elif pin.reference in mech.points and pin.point in mech.points and math.dist(
                mech.points[pin.reference], mech.points[pin.point]
            ) == 0.0:
                problems.append(
                    f"pin '{pin.name}': reference point '{pin.reference}' lies on the pin point '{pin.point}'; "
                    "the joint angle needs a line of non-zero length"
                )
    for slider in mech.sliders:
        unique(slider.name, "slider")
        on(slider.body, slider.point, f"slider '{slider.name}'")
        if slider.other is not None:
            if slider.other not in body_names:
                problems.append(f"slider '{slider.name}': guide body '{slider.other}' is not defined")
            if slider.other == slider.body:
                problems.append(f"slider '{slider.name}': guides body '{slider.body}' on itself")
    for cyl in mech.cylinders:
        unique(cyl.name, "cylinder")
        on(cyl.base_body, cyl.base, f"cylinder '{cyl.name}' base")
        on(cyl.rod_body, cyl.rod_end, f"cylinder '{cyl.name}' rod end")
        if cyl.base_body is None and cyl.rod_body is None:
            problems.append(f"cylinder '{cyl.name}': both ends are on the ground")
        if cyl.base_body is not None and cyl.base_body == cyl.rod_body:
            problems.append(f"cylinder '{cyl.name}': both ends are on body '{cyl.base_body}'")
    loads: list[Payload | PointForce] = [*mech.payloads, *mech.forces]
    for load in loads:
        kind = "payload" if isinstance(load, Payload) else "force"
        unique(load.name, kind)
        on(load.body, load.point, f"{kind} '{load.name}'")
    cyl_names = {c.name for c in mech.cylinders}
    motor_pins = {p.name for p in mech.pins if p.reference is not None}
    load_names = {x.name for x in loads}
    for case in mech.cases.values():
        for driver in case.drivers:
            if driver not in cyl_names and driver not in motor_pins:
                problems.append(
                    f"case '{case.name}': driver '{driver}' is neither a cylinder nor a pin with a reference point "
                    f"(cylinders: {', '.join(sorted(cyl_names)) or 'none'}; drivable pins: "
                    f"{', '.join(sorted(motor_pins)) or 'none'})"
                )
        for name in case.locked:
            if name not in cyl_names:
                problems.append(f"case '{case.name}': locked '{name}' is not a cylinder")
            if name in case.drivers:
                problems.append(f"case '{case.name}': cylinder '{name}' is both driven and locked")
        for free in sorted(cyl_names - set(case.drivers) - set(case.locked)):
            problems.append(
                f"case '{case.name}': cylinder '{free}' is neither driven nor locked; add it to 'drive' or 'locked'"
            )
        if case.end_effector not in mech.points:
            problems.append(f"case '{case.name}': end_effector '{case.end_effector}' is not a defined point")
        for name in case.loads:
            if name not in load_names:
                problems.append(f"case '{case.name}': load '{name}' is not a payload or force")
    return problems

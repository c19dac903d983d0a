"""Description of a flexible multibody system (2D or 3D): the constant *model*.

Objects here describe; `flexdyn.nonlinear.system2d` and `flexdyn.nonlinear.spatial` discretise; the integrators
solve; `flexdyn.nonlinear.stress` post-processes. Everything is SI.

Building blocks
---------------
`Beam`        a straight flexible beam from ``start`` to ``end``, meshed with ``n_elements``
              geometrically exact (Reissner/Simo) elements; ends are the anchors
              ``Anchor(body=name, end="start"|"end")``.
`RigidBody`   a rigid body with its centre of mass at ``position``; anchors are points given by
              an offset in the body frame, ``Anchor(body=name, offset=(dx, dy[, dz]))``.
`PointMass`   a mass (and optional rotary inertia) attached at an anchor.
`Joint`       ``"revolute"`` (2D: about z; 3D: about ``axis``) or ``"clamp"`` between two anchors,
              or between ground (``a=None``) and an anchor. A revolute joint can carry a drive:
              `PrescribedAngle` (the relative angle follows a signal) or `AppliedTorque`.
`PointLoad`   a dead force/moment at an anchor, scaled by a signal.
`PointOutput` / `StressProbe`  what to record.

Sign conventions: 2D lives in the x-y plane, angles counter-clockwise about +z. A joint angle
is the rotation of ``b`` relative to ``a`` (or to ground) measured from the initial pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from collections.abc import Callable
from typing import Literal

import numpy as np

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.material import Material
from flexdyn.model.sections import Section
from flexdyn.model.signals import Signal


def _finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


@dataclass(frozen=True, slots=True, kw_only=True)
class BeamProperties:
    """Stiffness and inertia per unit length of a beam (SI).

    Parameters
    ----------
    EA : axial stiffness, N.
    GAy, GAz : shear stiffnesses for shear along local y and z, N.
    EIz : bending stiffness in the local x-y plane (the plane of a 2D model), N m^2.
    EIy : bending stiffness in the local x-z plane, N m^2 (3D only).
    GJ : torsional stiffness, N m^2 (3D only).
    rhoA : mass per unit length, kg/m.
    rhoIz, rhoIy : rotary inertia per unit length about local z and y, kg m.
    rhoJ : polar rotary inertia per unit length, kg m (3D only).
    """

    EA: float
    GAy: float
    EIz: float
    rhoA: float
    rhoIz: float
    GAz: float = 0.0
    EIy: float = 0.0
    GJ: float = 0.0
    rhoIy: float = 0.0
    rhoJ: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        for key in ("EA", "GAy", "EIz", "rhoA"):
            v = getattr(self, key)
            if not (_finite(v) and v > 0):
                problems.append(f"beam properties: {key} = {v!r} must be positive")
        for key in ("rhoIz", "GAz", "EIy", "GJ", "rhoIy", "rhoJ"):
            v = getattr(self, key)
            if not (_finite(v) and v >= 0):
                problems.append(f"beam properties: {key} = {v!r} must be non-negative")
        if problems:
            raise ModelError(problems)

    @classmethod
    def from_section(cls, section: Section, material: Material) -> BeamProperties:
        """Properties of a homogeneous beam of ``material`` with cross-section ``section``."""
        E, G, rho = material.E, material.G, material.rho
        return cls(
            EA=E * section.A,
            GAy=G * section.Asy,
            GAz=G * section.Asz,
            EIz=E * section.Iz,
            EIy=E * section.Iy,
            GJ=G * section.J,
            rhoA=rho * section.A,
            rhoIz=rho * section.Iz,
            rhoIy=rho * section.Iy,
            rhoJ=rho * (section.Iy + section.Iz),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class Anchor:
    """A point of a body: a beam end (``end``), a rigid-body point (``offset`` in the body frame,
    m), or a point rigidly offset from a beam end (``end`` and ``offset``, in the beam's frame: x
    along the beam from start to end, y across it; 2D only)."""

    body: str
    end: Literal["start", "end"] | None = None
    offset: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.end is not None and self.end not in ("start", "end"):
            raise ModelError(f"anchor on '{self.body}': end = {self.end!r} must be 'start' or 'end'")
        if any(not _finite(v) for v in self.offset):
            raise ModelError(f"anchor on '{self.body}': offset {self.offset!r} m must be finite")

    def label(self) -> str:
        if self.end is not None:
            return f"{self.body}.{self.end}" + (f"+{tuple(self.offset)}" if self.offset else "")
        if self.offset:
            return f"{self.body}+{tuple(self.offset)}"
        return self.body


@dataclass(frozen=True, slots=True, kw_only=True)
class Beam:
    """A straight flexible beam.

    Parameters
    ----------
    name
        Unique body name.
    start, end
        End points in the reference configuration, m (2 or 3 coordinates).
    n_elements
        Number of elements (>= 1).
    properties
        Stiffness and inertia per length; or give ``section`` and ``material`` instead.
    section, material
        Cross-section and material (also needed for stress recovery).
    y_axis
        3D only: a vector fixing the local y axis of the section (projected normal to the beam
        axis). Default: global z x beam axis, or global y if the beam is vertical.
    """

    name: str
    start: tuple[float, ...]
    end: tuple[float, ...]
    n_elements: int
    properties: BeamProperties | None = None
    section: Section | None = None
    material: Material | None = None
    y_axis: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        problems = []
        if len(self.start) not in (2, 3) or len(self.end) != len(self.start):
            problems.append(f"beam '{self.name}': start {self.start} and end {self.end} must both have 2 or 3 coordinates")
        elif any(not _finite(v) for v in (*self.start, *self.end)):
            problems.append(f"beam '{self.name}': start/end coordinates must be finite")
        elif self.length <= 0:
            problems.append(f"beam '{self.name}': length {self.length!r} m must be positive (start equals end)")
        if not (isinstance(self.n_elements, int) and self.n_elements >= 1):
            problems.append(f"beam '{self.name}': n_elements = {self.n_elements!r} must be an integer >= 1")
        if self.properties is None and (self.section is None or self.material is None):
            problems.append(f"beam '{self.name}': give properties, or both section and material")
        if problems:
            raise ModelError(problems)
        if self.properties is None:
            assert self.section is not None and self.material is not None
            object.__setattr__(self, "properties", BeamProperties.from_section(self.section, self.material))

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.subtract(self.end, self.start)))

    @property
    def props(self) -> BeamProperties:
        assert self.properties is not None
        return self.properties


@dataclass(frozen=True, slots=True, kw_only=True)
class RigidBody:
    """A rigid body.

    Parameters
    ----------
    mass : kg.
    inertia : 2D: the moment of inertia about the centre of mass, kg m^2 (a float).
        3D: the inertia tensor about the centre of mass in the body frame, kg m^2 (3 principal
        values or a 3x3 nested tuple).
    position : centre of mass in the reference configuration, m.
    angle : 2D only: initial orientation, rad. 3D bodies start aligned with the global axes.
    """

    name: str
    mass: float
    inertia: float | tuple[float, ...] | tuple[tuple[float, ...], ...]
    position: tuple[float, ...]
    angle: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        if not (_finite(self.mass) and self.mass > 0):
            problems.append(f"rigid body '{self.name}': mass = {self.mass!r} kg must be positive")
        J = np.asarray(self.inertia, dtype=float)
        if not np.all(np.isfinite(J)) or np.any(np.linalg.eigvalsh(J if J.ndim == 2 else np.diag(np.atleast_1d(J))) < 0):
            problems.append(f"rigid body '{self.name}': inertia {self.inertia!r} kg m^2 must be finite and non-negative")
        if len(self.position) not in (2, 3):
            problems.append(f"rigid body '{self.name}': position {self.position!r} m must have 2 or 3 coordinates")
        if problems:
            raise ModelError(problems)

    def inertia_tensor(self) -> np.ndarray:
        J = np.asarray(self.inertia, dtype=float)
        if J.ndim == 0:
            return np.diag([0.0, 0.0, float(J)])
        if J.ndim == 1:
            return np.diag(J)
        return J


@dataclass(frozen=True, slots=True, kw_only=True)
class PointMass:
    """A point mass ``mass`` (kg) at ``at``, with optional rotary inertia (kg m^2, 2D: about z)."""

    name: str
    at: Anchor
    mass: float
    inertia: float = 0.0

    def __post_init__(self) -> None:
        if not (_finite(self.mass) and self.mass >= 0):
            raise ModelError(f"point mass '{self.name}': mass = {self.mass!r} kg must be non-negative")
        if not (_finite(self.inertia) and self.inertia >= 0):
            raise ModelError(f"point mass '{self.name}': inertia = {self.inertia!r} kg m^2 must be non-negative")


@dataclass(frozen=True, slots=True, kw_only=True)
class PrescribedAngle:
    """The joint angle follows ``signal`` (rad, with its derivatives)."""

    signal: Signal


@dataclass(frozen=True, slots=True, kw_only=True)
class AppliedTorque:
    """A torque ``signal`` (N m) acts on ``b`` about the joint axis, and its reaction on ``a``."""

    signal: Signal


Drive = PrescribedAngle | AppliedTorque


@dataclass(frozen=True, slots=True, kw_only=True)
class Joint:
    """A joint between ``a`` (``None`` = ground) and ``b``.

    ``kind`` is ``"revolute"`` (relative rotation about the joint axis free, driven or loaded) or
    ``"clamp"`` (rigid connection). ``axis`` is the revolute axis in global coordinates in the
    reference configuration (3D only; 2D joints turn about z).
    """

    name: str
    kind: Literal["revolute", "clamp"]
    b: Anchor
    a: Anchor | None = None
    drive: Drive | None = None
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        problems = []
        if self.kind not in ("revolute", "clamp"):
            problems.append(f"joint '{self.name}': kind = {self.kind!r} must be 'revolute' or 'clamp'")
        if self.kind == "clamp" and self.drive is not None:
            problems.append(f"joint '{self.name}': a clamp cannot have a drive")
        n = float(np.linalg.norm(self.axis)) if all(_finite(v) for v in self.axis) else float("nan")
        if not (math.isfinite(n) and n > 0):
            problems.append(f"joint '{self.name}': axis {self.axis!r} must be a non-zero finite vector")
        if problems:
            raise ModelError(problems)


@dataclass(frozen=True, slots=True, kw_only=True)
class DistanceConstraint:
    """The distance between two points follows ``length`` (m, a signal) or stays constant.

    A hydraulic cylinder driven by its length, or locked, seen as rigid (2D and 3D). ``a = None``
    fixes that end at ``ground_point`` (m). The constraint force is reported as
    ``cylinder_force:<name>`` (N, tension positive) and ``cylinder_length:<name>`` (m).
    """

    name: str
    b: Anchor
    a: Anchor | None = None
    ground_point: tuple[float, ...] = ()
    length: Signal | None = None

    def __post_init__(self) -> None:
        if self.a is None and not self.ground_point:
            raise ModelError(f"distance constraint '{self.name}': give anchor a or a ground_point")


@dataclass(frozen=True, slots=True, kw_only=True)
class CompliantCylinder:
    """A hydraulic cylinder as a compliant axial element: its oil column is a spring in series
    with the prescribed (or locked) piston motion.

    The axial force (N, tension positive) along the line from ``a`` to ``b`` is
    ``N = k(l_p) (l - l_p) + damping (l' - l_p')``: ``l`` is the current pin-to-pin length,
    ``l_p(t)`` the length the piston motion prescribes (``length``, a signal in m; ``None`` =
    locked at the initial length) and ``k`` the oil-column stiffness (N/m) at the prescribed
    length: ``stiffness`` is a constant or a function of the length (e.g.
    `flexdyn.model.mechanism.Cylinder.stiffness`, the same oil model KED uses). ``damping`` is a
    viscous coefficient, N s/m. ``a = None`` fixes that end at ``ground_point`` (m). Outputs:
    ``cylinder_force:<name>`` (N), ``cylinder_length:<name>`` (m).
    """

    name: str
    b: Anchor
    stiffness: Callable[[float], float] | float
    a: Anchor | None = None
    ground_point: tuple[float, ...] = ()
    length: Signal | None = None
    damping: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        if self.a is None and not self.ground_point:
            problems.append(f"cylinder '{self.name}': give anchor a or a ground_point")
        if not callable(self.stiffness) and not (_finite(self.stiffness) and self.stiffness > 0):
            problems.append(f"cylinder '{self.name}': stiffness = {self.stiffness!r} N/m must be positive (or a function of the length)")
        if not (_finite(self.damping) and self.damping >= 0):
            problems.append(f"cylinder '{self.name}': damping = {self.damping!r} N s/m must be non-negative")
        if problems:
            raise ModelError(problems)

    def stiffness_at(self, length: float) -> float:
        """Oil-column stiffness at pin-to-pin ``length`` (m), N/m."""
        k = self.stiffness(length) if callable(self.stiffness) else self.stiffness
        return float(np.asarray(k).reshape(-1)[0])


#: a slider's point must lie on its guide in the reference pose, within this fraction of the
#: model's length scale (a file gives coordinates to a few digits; 1e-6 of the longest beam
#: admits that rounding yet catches a wrong point, which the rows would snap at the start)
ON_GUIDE_TOL = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class SliderConstraint:
    """A prismatic joint (2D and 3D): the point ``b`` stays on a guide line and ``b`` does not
    rotate relative to the guide's body.

    The guide passes through ``point`` along ``direction`` (global, in the reference pose) and
    moves with ``a`` (``None`` = ground). ``position`` (a signal, m) drives the slider: the
    displacement of ``b`` along the guide from its reference position follows it (the drive
    force is reported as ``slider_force:<name>``, N, along ``direction``); ``None`` = free.
    """

    name: str
    b: Anchor
    point: tuple[float, ...]
    direction: tuple[float, ...]
    a: Anchor | None = None
    position: Signal | None = None

    def __post_init__(self) -> None:
        if (len(self.direction) not in (2, 3) or not all(_finite(v) for v in self.direction)
                or math.hypot(*self.direction) == 0):
            raise ModelError(f"slider '{self.name}': direction = {self.direction!r} (1) must be a non-zero finite "
                             "vector of 2 (2D) or 3 (3D) components")
        if not all(_finite(v) for v in self.point):
            raise ModelError(f"slider '{self.name}': point = {self.point!r} m must be finite")


@dataclass(frozen=True, slots=True, kw_only=True)
class PointLoad:
    """A dead load at ``at``: ``force`` (N) and ``moment`` (N m; 2D a float about z, 3D a vector),
    multiplied by ``scale(t)`` (default 1)."""

    name: str
    at: Anchor
    force: tuple[float, ...]
    moment: float | tuple[float, ...] = 0.0
    scale: Signal | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class PointOutput:
    """Record the position of ``at`` as signal ``point:<name>``."""

    name: str
    at: Anchor


@dataclass(frozen=True, slots=True, kw_only=True)
class StressProbe:
    """Record section forces and stresses of beam ``beam`` at arc length ``s`` (m) from its start.

    Signals: ``section_force:<name>`` (n_t, 3) = [N, V, M] in 2D (N, N, N m), or (n_t, 6) =
    [N, Vy, Vz, T, My, Mz] in 3D; ``stress_vm:<name>`` (Pa), the maximum von Mises stress over the
    section's stress points; ``stress_normal_max:<name>`` (Pa).
    """

    name: str
    beam: str
    s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class FlexibleSystem:
    """A complete flexible multibody model.

    Parameters
    ----------
    dim
        2 or 3.
    gravity
        Gravitational acceleration vector, m/s^2.
    rayleigh_alpha
        Mass-proportional damping, 1/s. It acts on absolute velocities, so it also damps rigid
        motion; prefer ``rayleigh_beta``.
    rayleigh_beta
        Stiffness-proportional damping, s: it acts on the strain rates of the beams (objective:
        rigid motion is not damped).
    """

    name: str
    dim: Literal[2, 3]
    beams: tuple[Beam, ...] = ()
    bodies: tuple[RigidBody, ...] = ()
    point_masses: tuple[PointMass, ...] = ()
    joints: tuple[Joint, ...] = ()
    loads: tuple[PointLoad, ...] = ()
    outputs: tuple[PointOutput, ...] = ()
    probes: tuple[StressProbe, ...] = ()
    distances: tuple[DistanceConstraint, ...] = ()
    sliders: tuple[SliderConstraint, ...] = ()
    cylinders: tuple[CompliantCylinder, ...] = ()
    gravity: tuple[float, ...] = field(default=())
    rayleigh_alpha: float = 0.0
    rayleigh_beta: float = 0.0

    def __post_init__(self) -> None:
        pc = ProblemCollector()
        if self.dim not in (2, 3):
            pc.add(f"system '{self.name}': dim = {self.dim!r} must be 2 or 3")
            pc.raise_if_any()
        if not self.gravity:
            object.__setattr__(self, "gravity", (0.0,) * self.dim)
        if len(self.gravity) != self.dim:
            pc.add(f"system '{self.name}': gravity {self.gravity!r} m/s^2 must have {self.dim} components")
        names: dict[str, str] = {}
        for kind, items in (("beam", self.beams), ("rigid body", self.bodies)):
            for item in items:
                if item.name in names:
                    pc.add(f"system '{self.name}': {kind} name '{item.name}' is already used by a {names[item.name]}")
                names[item.name] = kind
        for b in self.beams:
            if len(b.start) != self.dim:
                pc.add(f"beam '{b.name}': has {len(b.start)} coordinates in a {self.dim}D system")
        for r in self.bodies:
            if len(r.position) != self.dim:
                pc.add(f"rigid body '{r.name}': position has {len(r.position)} coordinates in a {self.dim}D system")

        def check_anchor(owner: str, anchor: Anchor | None) -> None:
            if anchor is None:
                return
            kind = names.get(anchor.body)
            if kind is None:
                pc.add(f"{owner}: anchor body '{anchor.body}' is not a beam or rigid body of system '{self.name}'")
            elif kind == "beam" and anchor.end is None:
                pc.add(f"{owner}: anchor on beam '{anchor.body}' needs end = 'start' or 'end'")
            elif kind == "rigid body" and anchor.end is not None:
                pc.add(f"{owner}: anchor on rigid body '{anchor.body}' takes an offset, not end = {anchor.end!r}")
            elif anchor.offset and len(anchor.offset) != self.dim:
                pc.add(f"{owner}: offset {anchor.offset!r} m must have {self.dim} components")
            elif kind == "beam" and anchor.offset and self.dim != 2:
                pc.add(f"{owner}: offsets from a beam end are supported in 2D systems only")

        jn: set[str] = set()
        for j in self.joints:
            if j.name in jn:
                pc.add(f"system '{self.name}': joint name '{j.name}' used twice")
            jn.add(j.name)
            check_anchor(f"joint '{j.name}' (b)", j.b)
            check_anchor(f"joint '{j.name}' (a)", j.a)
        for m in self.point_masses:
            check_anchor(f"point mass '{m.name}'", m.at)
        for dc in self.distances:
            check_anchor(f"distance constraint '{dc.name}' (b)", dc.b)
            check_anchor(f"distance constraint '{dc.name}' (a)", dc.a)
            if dc.a is None and len(dc.ground_point) != self.dim:
                pc.add(f"distance constraint '{dc.name}': ground_point {dc.ground_point!r} m must have {self.dim} components")
        for cy in self.cylinders:
            check_anchor(f"cylinder '{cy.name}' (b)", cy.b)
            check_anchor(f"cylinder '{cy.name}' (a)", cy.a)
            if cy.a is None and len(cy.ground_point) != self.dim:
                pc.add(f"cylinder '{cy.name}': ground_point {cy.ground_point!r} m must have {self.dim} components")
        for sc in self.sliders:
            check_anchor(f"slider '{sc.name}' (b)", sc.b)
            check_anchor(f"slider '{sc.name}' (a)", sc.a)
            for key in ("point", "direction"):
                if len(getattr(sc, key)) != self.dim:
                    pc.add(f"slider '{sc.name}': {key} = {getattr(sc, key)!r} ({'m' if key == 'point' else '1'}) "
                           f"must have {self.dim} components in a {self.dim}D system")
        for ld in self.loads:
            check_anchor(f"load '{ld.name}'", ld.at)
            if len(ld.force) != self.dim:
                pc.add(f"load '{ld.name}': force {ld.force!r} N must have {self.dim} components")
        for o in self.outputs:
            check_anchor(f"output '{o.name}'", o.at)
        for p in self.probes:
            beam = next((b for b in self.beams if b.name == p.beam), None)
            if beam is None:
                pc.add(f"stress probe '{p.name}': beam '{p.beam}' does not exist")
            elif not (_finite(p.s) and 0.0 <= p.s <= beam.length):
                pc.add(f"stress probe '{p.name}': s = {p.s!r} m must lie in [0, {beam.length:g}] m of beam '{p.beam}'")
        for key in ("rayleigh_alpha", "rayleigh_beta"):
            v = getattr(self, key)
            if not (_finite(v) and v >= 0):
                pc.add(f"system '{self.name}': {key} = {v!r} must be non-negative")
        pc.raise_if_any()

    def beam(self, name: str) -> Beam:
        for b in self.beams:
            if b.name == name:
                return b
        raise KeyError(f"system '{self.name}' has no beam '{name}'")

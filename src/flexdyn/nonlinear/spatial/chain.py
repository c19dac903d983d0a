"""Builder for serial chains of flexible links joined by revolute or prismatic joints (3D).

A chain is described in its assembly pose: link ``i`` is a straight beam from ``start`` to
``end`` (m, global), joint ``i`` sits at link ``i``'s start and connects it to the previous link's
end (joint 0: to ground). Each joint turns about its ``axis`` (global, in the assembly pose) and
is driven by a prescribed angle (a `Signal`, e.g. `PolynomialSignal(..., hold_after=T)`: the angle then
stays held), an applied torque (`AppliedTorque`), or is free (``None``); ``kind="clamp"``
welds the two links. Lumped masses (motors, payload) sit at the link ends with an isotropic
rotary inertia.

Example
-------
>>> from flexdyn.model.signals import PolynomialSignal
>>> links = [ChainLink(name="l1", start=(0, 0, 0), end=(0, 0, 0.42), section=sec, material=al,
...                    n_elements=4, end_mass=0.1)]
>>> joints = [ChainJoint(name="j1", axis=(0, 0, 1), angle=PolynomialSignal(coefficients=(0, 0, 3, -2),
...                                                                 hold_after=1.0))]
>>> model = build_chain(name="arm", links=links, joints=joints, gravity=(0, 0, -9.81))

Outputs: ``point:<link>.end`` for every link end and ``point:tip`` (the last link's end);
stress probes where `ChainLink.stress_stations` asks for them (``stress_vm:<link>@<s>``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.material import Material
from flexdyn.model.sections import Section
from flexdyn.model.flexible import (
    Anchor,
    AppliedTorque,
    Beam,
    FlexibleSystem,
    Joint,
    PointMass,
    PointOutput,
    PrescribedAngle,
    SliderConstraint,
    StressProbe,
)
from flexdyn.model.signals import Signal

__all__ = ["ChainLink", "ChainJoint", "build_chain", "link_mass"]


@dataclass(frozen=True, slots=True, kw_only=True)
class ChainLink:
    """One flexible link.

    Parameters
    ----------
    name
        Unique name.
    start, end
        End points in the assembly pose, m (global).
    section, material
        Cross-section and material (stress recovery uses the section's stress points).
    n_elements
        Number of beam elements (>= 1).
    y_axis
        Vector fixing the section's local y axis (projected normal to the link); default: see
        `flexdyn.nonlinear.spatial.system3d` (global z x link axis, or global y if vertical).
    start_mass, end_mass
        Lumped masses at the ends, kg (motors, payload).
    start_inertia, end_inertia
        Their isotropic rotary inertia, kg m^2.
    stress_stations
        Arc lengths from the start, m, where ``stress_vm:<name>@<s>`` is recorded.
    """

    name: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    section: Section
    material: Material
    n_elements: int = 4
    y_axis: tuple[float, float, float] | None = None
    start_mass: float = 0.0
    end_mass: float = 0.0
    start_inertia: float = 0.0
    end_inertia: float = 0.0
    stress_stations: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        problems = []
        for key in ("start_mass", "end_mass", "start_inertia", "end_inertia"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                unit = "kg" if "mass" in key else "kg m^2"
                problems.append(f"chain link '{self.name}': {key} = {v!r} {unit} must be non-negative")
        if len(self.start) != 3 or len(self.end) != 3:
            problems.append(f"chain link '{self.name}': start {self.start!r} and end {self.end!r} need 3 coordinates (m)")
        if problems:
            raise ModelError(problems)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.subtract(self.end, self.start)))


@dataclass(frozen=True, slots=True, kw_only=True)
class ChainJoint:
    """The joint at the start of a link.

    Parameters
    ----------
    name
        Unique name.
    axis
        Rotation axis in global coordinates in the assembly pose (any length but zero).
    angle
        Prescribed relative angle (rad) since the assembly pose, a `Signal`; or ``None``.
    torque
        Applied torque (N m) about the axis, a `Signal`; excludes ``angle``.
    kind
        ``"revolute"``, ``"clamp"`` or ``"prismatic"`` (the link slides along ``axis`` on a guide
        carried by the previous link's end, without turning relative to it: a `SliderConstraint`).
    position
        A prismatic joint's prescribed displacement along the axis since the assembly pose (m),
        a `Signal`; ``None`` = a free slider.
    """

    name: str
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    angle: Signal | None = None
    torque: Signal | None = None
    kind: str = "revolute"
    position: Signal | None = None

    def __post_init__(self) -> None:
        if self.angle is not None and self.torque is not None:
            raise ModelError(f"chain joint '{self.name}': give a prescribed angle or an applied torque, not both")
        if self.kind not in ("revolute", "clamp", "prismatic"):
            raise ModelError(f"chain joint '{self.name}': kind = {self.kind!r} must be 'revolute', 'clamp' or 'prismatic'")
        turning = self.angle is not None or self.torque is not None
        if (self.kind == "prismatic" and turning) or (self.kind != "prismatic" and self.position is not None):
            raise ModelError(f"chain joint '{self.name}': a prismatic joint takes a position signal (m), not an "
                             "angle or a torque; a revolute or clamp joint takes no position")


def link_mass(link: ChainLink) -> float:
    """Total mass of a link, kg: ``rho A L`` plus its lumped masses."""
    return float(link.material.rho * link.section.A * link.length + link.start_mass + link.end_mass)


def build_chain(
    *,
    name: str,
    links: list[ChainLink] | tuple[ChainLink, ...],
    joints: list[ChainJoint] | tuple[ChainJoint, ...],
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81),
    rayleigh_alpha: float = 0.0,
    rayleigh_beta: float = 0.0,
    coincidence_tolerance: float = 1e-9,
) -> FlexibleSystem:
    """A 3D `FlexibleSystem` of a serial chain (see the module docstring).

    Raises
    ------
    ModelError
        If the lists differ in length, names repeat, or a link does not start where the previous
        one ends (within ``coincidence_tolerance`` m): every problem at once.
    """
    pc = ProblemCollector()
    if len(links) != len(joints):
        pc.add(f"chain '{name}': {len(links)} links but {len(joints)} joints; joint i sits at the start of link i")
    if not links:
        pc.add(f"chain '{name}': needs at least one link")
    pc.raise_if_any()
    for i in range(1, len(links)):
        gap_vector = np.subtract(links[i].start, links[i - 1].end)
        if joints[i].kind == "prismatic":  # a slider may start displaced along its axis
            axis = np.asarray(joints[i].axis, dtype=float) / np.linalg.norm(joints[i].axis)
            gap_vector = gap_vector - (gap_vector @ axis) * axis
        gap = float(np.linalg.norm(gap_vector))
        if gap > coincidence_tolerance:
            pc.add(f"chain '{name}': link '{links[i].name}' starts at {links[i].start} m but link "
                   f"'{links[i - 1].name}' ends at {links[i - 1].end} m ({gap:.3g} m apart); joint "
                   f"'{joints[i].name}' needs them to coincide")
    pc.raise_if_any()
    beams = []
    masses = []
    probes = []
    outputs = []
    model_joints = []
    sliders = []
    for i, (lk, jt) in enumerate(zip(links, joints)):
        beams.append(Beam(name=lk.name, start=tuple(map(float, lk.start)), end=tuple(map(float, lk.end)),
                          n_elements=lk.n_elements, section=lk.section, material=lk.material,
                          y_axis=None if lk.y_axis is None else tuple(map(float, lk.y_axis))))
        for end, m, J in (("start", lk.start_mass, lk.start_inertia), ("end", lk.end_mass, lk.end_inertia)):
            if m > 0 or J > 0:
                masses.append(PointMass(name=f"{lk.name}.{end}_mass", at=Anchor(body=lk.name, end=end),  # type: ignore[arg-type]
                                        mass=m, inertia=J))
        for s in lk.stress_stations:
            probes.append(StressProbe(name=f"{lk.name}@{s:g}", beam=lk.name, s=float(s)))
        outputs.append(PointOutput(name=f"{lk.name}.end", at=Anchor(body=lk.name, end="end")))
        a = None if i == 0 else Anchor(body=links[i - 1].name, end="end")
        if jt.kind == "prismatic":
            guide = tuple(map(float, lk.start if i == 0 else links[i - 1].end))
            sliders.append(SliderConstraint(name=jt.name, b=Anchor(body=lk.name, end="start"), a=a, point=guide,
                                            direction=tuple(map(float, jt.axis)), position=jt.position))
            continue
        drive: PrescribedAngle | AppliedTorque | None = None
        if jt.angle is not None:
            drive = PrescribedAngle(signal=jt.angle)
        elif jt.torque is not None:
            drive = AppliedTorque(signal=jt.torque)
        model_joints.append(Joint(name=jt.name, kind=jt.kind, a=a, b=Anchor(body=lk.name, end="start"),  # type: ignore[arg-type]
                                  drive=drive if jt.kind == "revolute" else None,
                                  axis=tuple(map(float, jt.axis))))  # type: ignore[arg-type]
    outputs.append(PointOutput(name="tip", at=Anchor(body=links[-1].name, end="end")))
    return FlexibleSystem(
        name=name, dim=3, beams=tuple(beams), point_masses=tuple(masses), joints=tuple(model_joints), sliders=tuple(sliders),
        outputs=tuple(outputs), probes=tuple(probes), gravity=tuple(map(float, gravity)),
        rayleigh_alpha=rayleigh_alpha, rayleigh_beta=rayleigh_beta,
    )

"""Read a serial arm (standard D-H table, links, joint laws) from a TOML model file.

Format (every quantity may carry a unit; bare numbers are SI)::

    [arm]
    name = "percussion_arm"
    gravity = [0, 0, "-9.81 m/s^2"]     # base-frame acceleration vector (default 0, 0, -9.81)
    move_time = "0.238 s"
    end_time = "0.4 s"
    tool = ["0 mm", "0 mm", "0 mm"]     # tool point (stick tip) in the last D-H frame (default 0)

    [materials.aluminium]               # see flexdyn.model.library
    E = "70 GPa"
    nu = 0.33
    rho = "2700 kg/m^3"

    [sections.box25]
    type = "hollow_rectangle"
    height = "25 mm"
    width = "25 mm"
    thickness = "1.5 mm"

    [[links]]                           # from the base outwards; joint i turns link i
    name = "upper_arm"
    a = "0.42 m"                        # standard D-H: Rz(theta) Tz(d) Tx(a) Rx(alpha)
    alpha = "0 deg"
    d = "0 m"                           # default 0
    theta_offset = "-30 deg"            # joint angle at q = 0 (default 0)
    model = "flexible"                  # or "rigid"
    section = "box25"
    material = "aluminium"
    mass = "0.34 kg"                    # total link mass: lumped mass = mass - rho A L ...
    # lumped_mass = "0.18 kg"           # ... or the lumped mass itself (not both)
    lumped_position = 1.0               # fraction of the link from its proximal joint (default 1)

    [links.joint]
    name = "shoulder"
    type = "revolute"                   # or "prismatic": q slides the link along z_{i-1},
                                        #   d is its home offset, the law is in m
    law = "polynomial"                  # q(t) = sum c_k t^k for 0 <= t <= duration
    coefficients = [0, 0, -34.2, 95.8]  # c_k in (angle_unit)/s^k
    angle_unit = "rad"                  # or "deg" (default "rad")
    duration = "0.238 s"
    hold = true                         # hold the end angle after duration (default true)
    # or any signal, as in every model kind (flexdyn.model.signals):
    # signal = { kind = "sine", amplitude = "10 deg", omega = "1 Hz" }

A rigid link without a section gives ``mass``, ``center_of_mass`` (3 lengths, link frame) and
``inertia`` (``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` about the centre of mass, link axes) instead.
Every problem in the file is collected and reported at once, each naming the field, the value,
its unit and the rule broken.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.fields import TableReader, check_names, describe, load_toml
from flexdyn.model.library import parse_materials, parse_sections
from flexdyn.model.material import Material
from flexdyn.model.sections import Section
from flexdyn.model.serial_arm import JOINT_TYPES, DHParameters, RigidBodyInertia, SerialArm, SerialLink
from flexdyn.model.limits import MAX_ELEMENTS, check_count, check_memory
from flexdyn.model.signals import MAX_POLYNOMIAL_DEGREE, PolynomialSignal, Signal, parse_signal
from flexdyn.model.state_file import state_file_key

__all__ = ["load_serial_arm", "serial_arm_from_dict", "FlexibleSettings", "parse_flexible_settings", "START_STATES"]

_ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}


def load_serial_arm(path: str | Path, *, extra_tables: Iterable[str] = ()) -> SerialArm:
    """Load a serial arm from a TOML file.

    Parameters
    ----------
    path
        The model file.
    extra_tables
        Further top-level keys that other readers handle (e.g. ``"pan"`` for the percussion
        study); any other unknown key is reported as misspelt.

    Raises
    ------
    ModelError
        With every problem of the file, each naming its field, value, unit and rule.
    """
    return serial_arm_from_dict(load_toml(path), source=str(path), extra_tables=extra_tables)


def serial_arm_from_dict(data: Mapping[str, Any], *, source: str | None = None, extra_tables: Iterable[str] = ()) -> SerialArm:
    """Build a `SerialArm` from a parsed TOML document (see the module docstring)."""
    c = ProblemCollector(source)
    root = TableReader(data, "", c)
    arm_r = root.subtable("arm", required=True)
    materials = parse_materials(root.raw("materials"), c)
    sections = parse_sections(root.raw("sections"), c)
    name = "arm"
    gravity: list[float] | None = [0.0, 0.0, -9.81]
    tool: list[float] | None = [0.0, 0.0, 0.0]
    move_time = end_time = math.nan
    if arm_r is not None:
        name = arm_r.string("name", default="arm") or "arm"
        if arm_r.has("gravity"):
            gravity = arm_r.vector("gravity", "acceleration", (3,))
        if arm_r.has("tool"):
            tool = arm_r.vector("tool", "length", (3,))
        move_time = arm_r.quantity("move_time", "time", positive=True)
        end_time = arm_r.quantity("end_time", "time", positive=True)
        if math.isfinite(move_time) and math.isfinite(end_time) and end_time < move_time:
            arm_r.problem("end_time", f"= {end_time:g} s must not come before move_time = {move_time:g} s")
        arm_r.unknown_keys()

    raw_links = root.raw("links")
    links: list[SerialLink] = []
    laws: list[Signal] = []
    if raw_links is None:
        c.add("links: missing; expected an array of tables [[links]], one per joint, from the base outwards")
    elif not isinstance(raw_links, list) or not raw_links:
        c.add(f"links = {describe(raw_links)}: expected a non-empty array of tables [[links]]")
    else:
        for i, table in enumerate(raw_links):
            parsed = _parse_link(i, table, materials, sections, c)
            if parsed is not None:
                links.append(parsed[0])
                laws.append(parsed[1])
    root.unknown_keys(extra_known=tuple(extra_tables))
    check_names([(f"links[{i}].name", link.name) for i, link in enumerate(links)], c)
    check_names([(f"links[{i}].joint.name", law.name) for i, law in enumerate(laws)], c)
    c.raise_if_any()
    try:
        return SerialArm(
            name=name,
            links=tuple(links),
            joint_laws=tuple(laws),
            tool=np.asarray(tool, dtype=float),
            gravity=np.asarray(gravity, dtype=float),
            move_time=move_time,
            end_time=end_time,
        )
    except ModelError as exc:
        raise ModelError(exc.problems, source) from None


def _parse_link(
    index: int,
    table: Any,
    materials: Mapping[str, Material],
    sections: Mapping[str, Section],
    c: ProblemCollector,
) -> tuple[SerialLink, Signal] | None:
    r = TableReader(table, f"links[{index}]", c)
    before = len(c.problems)
    name = r.string("name", default=f"link{index + 1}") or f"link{index + 1}"
    a = r.quantity("a", "length")
    alpha = r.quantity("alpha", "angle")
    d = r.quantity("d", "length", default=0.0)
    theta_offset = r.quantity("theta_offset", "angle", default=0.0)
    kind = r.string("model", ("rigid", "flexible"), default="rigid")
    section: Section | None = None
    material: Material | None = None
    if r.has("section"):
        sec_name = r.raw("section")
        if not isinstance(sec_name, str) or sec_name not in sections:
            c.add(r.unknown_name_message("section", str(sec_name), list(sections)))
        else:
            section = sections[sec_name]
    if r.has("material"):
        mat_name = r.raw("material")
        if not isinstance(mat_name, str) or mat_name not in materials:
            c.add(r.unknown_name_message("material", str(mat_name), list(materials)))
        else:
            material = materials[mat_name]
    if kind == "flexible" and not (r.has("section") and r.has("material")):
        r.problem("model", "= 'flexible' needs a section and a material")
    lumped_position = r.number("lumped_position", default=1.0, minimum=0.0, maximum=1.0)
    total_mass = r.optional_quantity("mass", "mass", positive=True)
    lumped = r.optional_quantity("lumped_mass", "mass", nonnegative=True)
    body: RigidBodyInertia | None = None
    has_beam = r.has("section") or r.has("material")
    if has_beam:
        if total_mass is not None and lumped is not None:
            r.problem("mass", "give either mass (total) or lumped_mass, not both")
        if r.has("center_of_mass") or r.has("inertia"):
            r.problem("inertia", "center_of_mass and inertia are derived from the section; give them only for a link without one")
        length = math.hypot(a, d)
        if total_mass is not None and section is not None and material is not None and math.isfinite(length):
            beam = material.rho * section.A * length
            lumped = total_mass - beam
            if lumped < 0:
                r.problem(
                    "mass",
                    f"= {total_mass:g} kg is below the beam's own mass rho A L = {beam:.6g} kg "
                    f"(section '{section.name}', material '{material.name}', L = {length:g} m); "
                    "use a lighter section or a larger mass",
                )
    else:
        if lumped is not None:
            r.problem("lumped_mass", "a link without a section gives mass, center_of_mass and inertia instead")
        if total_mass is None:
            r.problem("mass", "missing; a link without a section needs mass (kg), center_of_mass (m) and inertia (kg m^2)")
        com = r.vector("center_of_mass", "length", (3,))
        inertia6 = r.vector("inertia", "mass_inertia", (6,))
        if total_mass is not None and com is not None and inertia6 is not None:
            ixx, iyy, izz, ixy, ixz, iyz = inertia6
            inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            body = RigidBodyInertia(mass=total_mass, center_of_mass=np.asarray(com), inertia=inertia)
    parsed = _parse_joint(r, name, c)
    r.unknown_keys()
    if len(c.problems) > before or parsed is None:
        return None
    law, joint_type = parsed
    try:
        link = SerialLink(
            name=name,
            dh=DHParameters(a=a, alpha=alpha, d=d, theta_offset=theta_offset, joint=joint_type),
            flexible=kind == "flexible",
            section=section,
            material=material,
            lumped_mass=0.0 if lumped is None else lumped,
            lumped_position=lumped_position,
            body=body,
        )
    except ModelError as exc:
        for problem in exc.problems:
            c.add(f"links[{index}]: {problem}")
        return None
    return link, law


def _parse_joint(r: TableReader, link_name: str, c: ProblemCollector) -> tuple[Signal, str] | None:
    """The joint law (rad, or m for ``type = "prismatic"``) and the joint type."""
    j = r.subtable("joint", required=True)
    if j is None:
        return None
    before = len(c.problems)
    name = j.string("name", default=f"joint_{link_name}") or f"joint_{link_name}"
    joint_type = j.string("type", JOINT_TYPES, default="revolute") or "revolute"
    prismatic = joint_type == "prismatic"
    if j.has("signal"):  # the one signal syntax of every model kind
        law = parse_signal(j.raw("signal"), j.field("signal"), "length" if prismatic else "angle", c, name)
        j.unknown_keys()
        return (law, joint_type) if len(c.problems) == before and law is not None else None
    # shorthand kept for the existing files: a polynomial over [0, duration], held after
    j.string("law", ("polynomial",))
    if prismatic:
        if j.has("angle_unit"):
            j.problem("angle_unit", "a prismatic joint's coefficients are lengths: give them in m/s^k (or a signal "
                                    "with units)")
        unit, scale = "m", 1.0
    else:
        unit = j.string("angle_unit", tuple(_ANGLE_UNITS), default="rad") or "rad"
        scale = _ANGLE_UNITS.get(unit, 1.0)
    raw = j.raw("coefficients")
    coeffs: list[float] = []
    if raw is None:
        j.problem("coefficients", f"missing; expected a list of numbers c_k in {unit}/s^k (or give signal = {{ kind = ... }})")
    elif not isinstance(raw, list) or not raw:
        j.problem("coefficients", f"= {describe(raw)}: expected a non-empty list of numbers c_k in {unit}/s^k")
    elif len(raw) > MAX_POLYNOMIAL_DEGREE + 1:
        j.problem("coefficients", f"has {len(raw)} entries; at most {MAX_POLYNOMIAL_DEGREE + 1} allowed")
    else:
        for k, value in enumerate(raw):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                c.add(f"{j.field('coefficients')}[{k}] = {describe(value)}: expected a finite number in {unit}/s^{k}")
            else:
                coeffs.append(float(value) * scale)
    duration = j.quantity("duration", "time", positive=True)
    hold = j.boolean("hold", default=True)
    j.unknown_keys()
    if len(c.problems) > before:
        return None
    return PolynomialSignal(name=name, coefficients=tuple(coeffs), hold_before=0.0,
                            hold_after=duration if hold else None), joint_type


#: start states of the flexible analysis (the ``[flexible] start`` of a serial-arm file)
START_STATES = ("undeformed", "static")


@dataclass(frozen=True, slots=True, kw_only=True)
class FlexibleSettings:
    """Discretisation of the flexible analysis.

    Parameters
    ----------
    elements_per_link
        Beam elements of each link, one entry per link.
    time_step
        Integrator step, s.
    rho_inf
        Spectral radius at infinite frequency of generalized-alpha, 1.
    start
        Initial state of the flexible arm: ``"undeformed"`` at rest (as a multibody model started
        from its CAD geometry, the seed's case) or ``"static"`` (static equilibrium under gravity).
    state_file
        A 3D state file to start from instead (absolute path; the file's ``state_file`` key is
        relative to the model file; `flexdyn.model.state_file`).
    """

    elements_per_link: tuple[int, ...]
    time_step: float = 5e-4
    rho_inf: float = 0.9
    start: str = "undeformed"
    state_file: str | None = None

    def __post_init__(self) -> None:
        if self.start not in START_STATES:
            raise ModelError(f"flexible.start = {self.start!r} must be one of {', '.join(map(repr, START_STATES))}")


def _check_flexible_size(collector: ProblemCollector, elements: tuple[int, ...]) -> None:
    """Elements and memory of the flexible chain against the limits, before anything is allocated."""
    total = sum(elements)
    if not check_count(collector, "flexible.elements_per_link: total", total, MAX_ELEMENTS, "elements"):
        return
    # the spatial engine keeps 7 coordinates a node and dense M, K, C and iteration matrices
    unknowns = 7 * (total + len(elements))
    check_memory(collector, f"flexible.elements_per_link = {list(elements)}", 8.0 * 4 * unknowns**2)


def parse_flexible_settings(table: Any, n_links: int, source: str | None = None) -> FlexibleSettings:
    """Read the optional ``[flexible]`` table (``elements_per_link``, ``time_step``, ``rho_inf``,
    ``start``, ``state_file``: relative to the model file ``source``)."""
    if table is None:
        return FlexibleSettings(elements_per_link=(4,) * n_links)
    c = ProblemCollector(source)
    r = TableReader(table, "flexible", c)
    raw = r.raw("elements_per_link")
    elements: tuple[int, ...] = (4,) * n_links
    if raw is not None:
        values = [raw] * n_links if isinstance(raw, int) and not isinstance(raw, bool) else raw
        if not isinstance(values, list) or len(values) != n_links or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in values):
            r.problem("elements_per_link", f"= {raw!r}: expected a positive integer or a list of {n_links} positive integers")
        else:
            elements = tuple(values)
            _check_flexible_size(c, elements)
    dt = r.quantity("time_step", "time", default=5e-4, positive=True)
    rho = r.number("rho_inf", default=0.9, minimum=0.0, maximum=1.0)
    start = r.string("start", START_STATES, default="undeformed") or "undeformed"
    state_file = state_file_key(r, source)
    if state_file is not None and "start" in table:
        r.problem("state_file", f"a state file is the start; give start = {start!r} or state_file, not both")
    r.unknown_keys()
    c.raise_if_any()
    return FlexibleSettings(elements_per_link=elements, time_step=dt, rho_inf=rho, start=start, state_file=state_file)

"""Model files for the nonlinear engine: a `FlexibleSystem` in TOML.

Example (``examples/single_link.toml``)::

    [system]
    name = "single flexible link"
    dim = 2                      # 2 or 3
    # state_file = "start.csv"   # start from this state (docs/model-format.md; relative to this file)
    gravity = [0, 0]             # m/s^2 (any acceleration unit)
    rayleigh_beta = 0            # s, strain-rate damping (optional); rayleigh_alpha 1/s

    [materials.steel]            # as everywhere (flexdyn.model.library)
    E = "200 GPa"
    nu = 0.3
    rho = "7850 kg/m^3"

    [sections.tube]
    type = "hollow_circle"
    outer_radius = "16.7 mm"
    inner_radius = "13.3 mm"

    [beams.link]
    start = [0, 0]
    end = ["661 mm", 0]
    section = "tube"             # or a [beams.link.properties] table: EA, GAy, GAz, EIy, EIz,
    material = "steel"           #   GJ, rhoA, rhoIy, rhoIz, rhoJ (SI numbers or quantities)
    n_elements = 16
    # y_axis = [0, 0, 1]         # 3D: orientation of the section's local y

    [bodies.hub]                 # rigid body: mass, inertia (2D: about z; 3D: [Ixx, Iyy, Izz]),
    # mass = "2 kg"              #   position (centre of mass), angle (2D)

    [point_masses.payload]
    at = "link.end"              # anchors: "BEAM.start", "BEAM.end", "BODY", or
    mass = "0.25 kg"             #   { body = "hub", offset = ["10 mm", 0] }

    [joints.hub]
    kind = "revolute"            # or "clamp"
    b = "link.start"
    a = "ground"                 # default
    # axis = [0, 0, 1]           # 3D
    drive = { type = "torque", signal = { kind = "sine", amplitude = 100, omega = 30 } }
    # drive = { type = "angle", signal = { kind = "cubic", coefficients = [0, 0, 3, -2] } }

    [sliders.guide]              # prismatic joint (2D, 3D): b on the line through point along
    # b = "cart", a = "ground", point = [0, 0], direction = [1, 0]    #   direction (moving with a)
    # position = { kind = "cubic", coefficients = [0, 0, 3, -2] }     # optional drive, m

    [distances.rod]              # 2D: |b - a| follows length (a signal, m) or stays constant
    # b = "link.end", ground_point = [1, 0]                           # or a = ANCHOR

    [cylinders.lift]             # 2D/3D oil spring in series with the piston: N = k (l - l_p)
    # b = "link.end", ground_point = [1, -1], stiffness = "2e7 N/m", damping = "1e4 N s/m"
    # or, instead of stiffness, the oil column k(l_p) of mechanism cylinders:
    # bore = "100 mm", rod = "60 mm", min_length = "1 m", stroke = "1 m", dead_volume_cap = "0.5 l",
    # dead_volume_rod = "0.5 l", hose_volume_cap, hose_volume_rod, bulk_modulus = "1000 MPa",
    # model = "two_chamber" | "one_chamber", count = 1
    # length = { kind = "linear", ... }                               # l_p(t); default locked

    [loads.push]                 # dead load at an anchor, optional scale signal
    # at = "link.end", force = [0, "-10 N"], moment = 0, scale = { kind = "constant", value = 1 }

    [outputs.tip]
    at = "link.end"

    [probes.x0p33]
    beam = "link"
    s = "0.33 m"

    [simulation]                 # default case; [cases.NAME] tables with the same keys add cases
    t_end = "0.4 s"
    dt = "0.1 ms"
    rho_inf = 0.9

Signals: every kind of `flexdyn.model.signals` (the one signal syntax of all model kinds).
Angle signals are in rad, torque signals in N m, load scales in 1 (any unit pint knows, e.g.
``amplitude = "100 N m"``, ``omega = "1 Hz"`` = 2 pi rad/s).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.fields import TableReader, check_names, describe, load_toml
from flexdyn.model.hydraulics import parse_cylinder
from flexdyn.model.mechanism import Cylinder
from flexdyn.model.mechanism_loader import HYDRAULIC_KEYS
from flexdyn.model.limits import MAX_ELEMENTS, MAX_SAMPLES, check_count, check_memory, check_steps
from flexdyn.model.library import parse_materials, parse_sections
from flexdyn.model.flexible import (
    Anchor, AppliedTorque, Beam, BeamProperties, CompliantCylinder, DistanceConstraint, FlexibleSystem, Joint,
    PointLoad, PointMass, PointOutput, PrescribedAngle, RigidBody, SliderConstraint, StressProbe,
)
from flexdyn.model.signals import Signal, check_bounded, parse_signal
from flexdyn.model.state_file import state_file_key

__all__ = ["SimulationSettings", "load_flexible_system", "flexible_system_from_dict", "is_flexible_system_file"]

_TOP = ("system", "materials", "sections", "beams", "bodies", "point_masses", "joints", "sliders", "distances",
        "cylinders", "loads", "outputs", "probes", "simulation", "cases")


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationSettings:
    """One case: end time and step (s), spectral radius (None: not in the file, the method's
    default `flexdyn.nonlinear.options.DEFAULT_RHO_INF`), output decimation, and the file's
    ``[system] state_file`` (absolute path; the start of every case unless a run option says
    otherwise)."""

    name: str
    t_end: float
    dt: float
    rho_inf: float | None = None
    output_every: int = 1
    state_file: str | None = None


def is_flexible_system_file(path: str | Path) -> bool:
    """True if the TOML file has a ``[system]`` table (a nonlinear model file; its loader then
    asks for ``dim`` if it is missing)."""
    data = load_toml(path)
    return isinstance(data.get("system"), dict)


def _signal(value: Any, field: str, use: str, pc: ProblemCollector) -> Signal | None:
    if not isinstance(value, dict):
        pc.add(f"{field} = {describe(value)}: expected a signal table such as {{ kind = \"sine\", amplitude = 1, omega = 2 }}")
        return None
    return parse_signal(value, field, use, pc)


def _anchor(value: Any, field: str, pc: ProblemCollector) -> Anchor | None:
    try:
        if isinstance(value, str):
            if value.endswith(".start") or value.endswith(".end"):
                body, end = value.rsplit(".", 1)
                return Anchor(body=body, end=end)  # type: ignore[arg-type]
            return Anchor(body=value)
        if isinstance(value, dict):
            r = TableReader(value, field, pc)
            body_name = r.string("body")
            off = r.vector("offset", "length", required=False)
            end_name = r.string("end", ("start", "end"), default=None) if r.has("end") else None
            r.unknown_keys()
            if body_name is None:
                return None
            return Anchor(body=body_name, end=end_name, offset=tuple(off) if off else ())  # type: ignore[arg-type]
    except ModelError as exc:
        pc.extend(exc)
        return None
    pc.add(f"{field} = {describe(value)}: expected \"BEAM.start\", \"BEAM.end\", \"BODY\" or {{ body = ..., offset = [...] }}")
    return None


def _orientation_ok(start: list[float], end: list[float], y_axis: list[float], field: str, pc: ProblemCollector) -> bool:
    axis = np.subtract(end, start)
    y = np.asarray(y_axis, dtype=float)
    if not np.any(y):
        pc.add(f"{field} = {y_axis}: the section's y axis must not be zero")
        return False
    length = float(np.linalg.norm(axis))
    if length > 0 and float(np.linalg.norm(np.cross(axis / length, y / np.linalg.norm(y)))) < 1e-6:
        pc.add(f"{field} = {y_axis}: the section's y axis must not be parallel to the beam axis {axis.tolist()} m")
        return False
    return True


def _check_size(beams: list[Beam], dim: int, cases: dict[str, SimulationSettings], pc: ProblemCollector) -> None:
    """Elements, unknowns and memory of each case against the limits (`flexdyn.model.limits`)."""
    elements = sum(b.n_elements for b in beams)
    if not check_count(pc, "beams: total n_elements", elements, MAX_ELEMENTS, "elements"):
        return
    unknowns = (3 if dim == 2 else 7) * (elements + len(beams))
    for case in cases.values():
        samples = case.t_end / case.dt / case.output_every + 1
        # stored states (q, v, a) per sample plus the dense tangent matrices (M, K, C, the iteration matrix)
        estimate = 8.0 * (3 * unknowns * samples + 4 * unknowns**2)
        check_count(pc, f"cases.{case.name}: stored samples", samples, MAX_SAMPLES, "samples")
        check_memory(pc, f"cases.{case.name}: {elements} elements, {samples:.0f} samples", estimate)


def _line_elements(data: dict[str, Any], dim: int, pc: ProblemCollector
                   ) -> tuple[list[SliderConstraint], list[DistanceConstraint], list[CompliantCylinder]]:
    """The ``[sliders.NAME]``, ``[distances.NAME]`` and ``[cylinders.NAME]`` tables."""
    sliders, distances, cylinders = [], [], []
    for sname, table in _tables(data, "sliders", pc).items():
        f = f"sliders.{sname}"
        r = TableReader(table, f, pc)
        b = _anchor(r.raw("b"), f + ".b", pc)
        a_raw = r.raw("a")
        a = None if a_raw in (None, "ground") else _anchor(a_raw, f + ".a", pc)
        point = r.vector("point", "length", (dim,))
        direction = r.vector("direction", "dimensionless", (dim,))
        position = _signal(r.raw("position"), f + ".position", "length", pc) if r.has("position") else None
        r.unknown_keys()
        if b is not None and point is not None and direction is not None and (a_raw in (None, "ground") or a is not None):
            try:
                sliders.append(SliderConstraint(name=sname, b=b, a=a, point=tuple(point), direction=tuple(direction),
                                                position=position))
            except ModelError as exc:
                pc.extend(exc)
    for kind in ("distances", "cylinders"):
        for cname, table in _tables(data, kind, pc).items():
            f = f"{kind}.{cname}"
            r = TableReader(table, f, pc)
            b = _anchor(r.raw("b"), f + ".b", pc)
            a_raw = r.raw("a")
            a = None if a_raw in (None, "ground") else _anchor(a_raw, f + ".a", pc)
            ground = r.vector("ground_point", "length", (dim,), required=a_raw in (None, "ground"))
            length = _signal(r.raw("length"), f + ".length", "length", pc) if r.has("length") else None
            stiffness: Any = _cylinder_stiffness(cname, table, r, pc) if kind == "cylinders" else math.nan
            damping = r.quantity("damping", "damping", default=0.0, nonnegative=True) if kind == "cylinders" else 0.0
            r.unknown_keys(HYDRAULIC_KEYS if kind == "cylinders" else ())
            if b is None or (a is None and a_raw not in (None, "ground")):
                continue
            gp = tuple(ground) if ground is not None and a is None else ()
            try:
                if kind == "distances":
                    distances.append(DistanceConstraint(name=cname, b=b, a=a, ground_point=gp, length=length))
                elif stiffness is not None and (callable(stiffness) or not math.isnan(stiffness)):
                    cylinders.append(CompliantCylinder(name=cname, b=b, a=a, ground_point=gp, length=length,
                                                       stiffness=stiffness, damping=damping))
            except ModelError as exc:
                pc.extend(exc)
    return sliders, distances, cylinders


def _cylinder_stiffness(name: str, table: Any, r: TableReader, pc: ProblemCollector) -> Any:
    """A ``[cylinders.NAME]`` table's oil-column stiffness: a constant ``stiffness`` (N/m), or the
    oil column of the mechanism format (``bore``, ``rod``, ``stroke``, ``min_length``, dead and
    hose volumes, ``bulk_modulus``, ``model``, ``count``), read by the same `parse_cylinder` and
    evaluated by the same `Cylinder.stiffness` (a function of the pin-to-pin length) as the
    mechanism cylinders KED and the mechanism conversion use. ``None`` after a problem."""
    geometry = [k for k in HYDRAULIC_KEYS if isinstance(table, dict) and k in table]
    has_k = r.has("stiffness")
    if has_k and geometry:
        pc.add(f"{r.field('stiffness')}: give either a constant stiffness or the oil column "
               f"({', '.join(geometry)}), not both")
        return None
    if has_k or not geometry:
        return r.quantity("stiffness", "stiffness", positive=True)
    count = r.integer("count", min=1, max=100, default=1)
    hydraulic = parse_cylinder(name, table, pc, path=r.path)
    if hydraulic is None or count is None:
        return None
    # the line element's ends are anchors, not named points: the two names only label the ends
    return Cylinder(name=name, base="a", rod_end="b", base_body=None, rod_body=None, hydraulic=hydraulic,
                    count=count).stiffness


def _tables(data: dict[str, Any], key: str, pc: ProblemCollector) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        pc.add(f"{key}: expected tables [{key}.NAME], got {describe(value)}")
        return {}
    return value


def _settings(table: Any, name: str, field: str, pc: ProblemCollector) -> SimulationSettings | None:
    r = TableReader(table, field, pc)
    before = len(pc.problems)
    t_end = r.quantity("t_end", "time", positive=True)
    dt = r.quantity("dt", "time", positive=True)
    rho = r.number("rho_inf", default=None) if r.has("rho_inf") else None
    every = r.integer("output_every", min=1, default=1)
    r.unknown_keys()
    if len(pc.problems) != before:
        return None
    steps = check_steps(pc, field, t_end, dt)
    if steps is None:
        return None
    if rho is not None and not (0.0 <= rho <= 1.0):
        pc.add(f"{field}.rho_inf = {rho!r} must lie in [0, 1]")
        return None
    return SimulationSettings(name=name, t_end=t_end, dt=dt, rho_inf=None if rho is None else float(rho),
                              output_every=int(every or 1))


def load_flexible_system(path: str | Path) -> tuple[FlexibleSystem, dict[str, SimulationSettings]]:
    """Read a nonlinear model file: the system and its cases (``"default"`` from ``[simulation]``).

    Raises
    ------
    ModelError
        Listing every problem of the file, each with its dotted field path.
    """
    return flexible_system_from_dict(load_toml(path), source=str(path))


def flexible_system_from_dict(data: dict[str, Any], *, source: str | None = None
                              ) -> tuple[FlexibleSystem, dict[str, SimulationSettings]]:
    """`load_flexible_system` of a parsed TOML document (``source`` names it in messages)."""
    src = source or "<model>"
    pc = ProblemCollector(source=source)
    for key in data:
        if key not in _TOP:
            pc.add(f"{key}: unknown top-level table; known: {', '.join(_TOP)}")
    sysr = TableReader(data.get("system", {}), "system", pc)
    name = sysr.string("name", default=Path(src).stem) or Path(src).stem
    state_file = state_file_key(sysr, source)
    dim = sysr.integer("dim")
    if dim is not None and dim not in (2, 3):
        pc.add(f"system.dim = {dim!r} must be 2 or 3")
    if dim not in (2, 3):
        pc.raise_if_any()
    assert dim is not None
    gravity = sysr.vector("gravity", "acceleration", (dim,), required=False) or [0.0] * dim
    alpha = sysr.quantity("rayleigh_alpha", "frequency", default=0.0, nonnegative=True)
    beta = sysr.quantity("rayleigh_beta", "time", default=0.0, nonnegative=True)
    sysr.unknown_keys()
    materials = parse_materials(data.get("materials", {}), pc)
    sections = parse_sections(data.get("sections", {}), pc)

    beams = []
    for bname, table in _tables(data, "beams", pc).items():
        f = f"beams.{bname}"
        r = TableReader(table, f, pc)
        start = r.vector("start", "length", (dim,))
        end = r.vector("end", "length", (dim,))
        n_el = r.integer("n_elements", min=1, max=MAX_ELEMENTS, default=8)
        sec_name = r.string("section", default=None) if r.has("section") else None
        mat_name = r.string("material", default=None) if r.has("material") else None
        y_axis = r.vector("y_axis", "dimensionless", (3,), required=False)
        props = None
        if r.has("properties"):
            pr = TableReader(r.raw("properties"), f + ".properties", pc)
            vals = {k: pr.quantity(k, d, default=0.0 if k not in ("EA", "GAy", "EIz", "rhoA") else None)
                    for k, d in (("EA", "force"), ("GAy", "force"), ("GAz", "force"), ("EIz", "bending_stiffness"),
                                 ("EIy", "bending_stiffness"), ("GJ", "bending_stiffness"), ("rhoA", "linear_density"),
                                 ("rhoIz", "mass_moment_per_length"), ("rhoIy", "mass_moment_per_length"),
                                 ("rhoJ", "mass_moment_per_length"))}
            pr.unknown_keys()
            try:
                props = BeamProperties(**vals)
            except ModelError as exc:
                pc.extend(ModelError([f"{f}.properties: {p}" for p in exc.problems]))
        section = sections.get(sec_name) if sec_name else None
        material = materials.get(mat_name) if mat_name else None
        if sec_name and section is None:
            pc.add(f"{f}.section = {sec_name!r} is not a section of this file; have: {', '.join(sections) or 'none'}")
        if mat_name and material is None:
            pc.add(f"{f}.material = {mat_name!r} is not a material of this file; have: {', '.join(materials) or 'none'}")
        r.unknown_keys()
        if start is None or end is None or n_el is None:
            continue
        if y_axis is not None and dim == 3 and not _orientation_ok(start, end, y_axis, f + ".y_axis", pc):
            continue
        try:
            beams.append(Beam(name=bname, start=tuple(start), end=tuple(end), n_elements=int(n_el), properties=props,
                              section=section, material=material, y_axis=tuple(y_axis) if y_axis else None))
        except ModelError as exc:
            pc.extend(exc)

    bodies = []
    for bname, table in _tables(data, "bodies", pc).items():
        f = f"bodies.{bname}"
        r = TableReader(table, f, pc)
        mass = r.quantity("mass", "mass", positive=True)
        if dim == 2:
            inertia: Any = r.quantity("inertia", "mass_inertia", nonnegative=True)
        else:
            inertia = r.vector("inertia", "mass_inertia", (3,))
        pos = r.vector("position", "length", (dim,))
        angle = r.quantity("angle", "angle", default=0.0)
        r.unknown_keys()
        if pos is None or inertia is None or math.isnan(mass):
            continue
        try:
            bodies.append(RigidBody(name=bname, mass=mass, inertia=tuple(inertia) if dim == 3 else inertia,
                                    position=tuple(pos), angle=angle))
        except ModelError as exc:
            pc.extend(exc)

    masses = []
    for mname, table in _tables(data, "point_masses", pc).items():
        f = f"point_masses.{mname}"
        r = TableReader(table, f, pc)
        at = _anchor(r.raw("at"), f + ".at", pc)
        m = r.quantity("mass", "mass", nonnegative=True)
        J = r.quantity("inertia", "mass_inertia", default=0.0, nonnegative=True)
        r.unknown_keys()
        if at is not None and not math.isnan(m):
            masses.append(PointMass(name=mname, at=at, mass=m, inertia=J))

    joints = []
    for jname, table in _tables(data, "joints", pc).items():
        f = f"joints.{jname}"
        r = TableReader(table, f, pc)
        kind = r.string("kind", ("revolute", "clamp"))
        b = _anchor(r.raw("b"), f + ".b", pc)
        a_raw = r.raw("a")
        a = None if a_raw in (None, "ground") else _anchor(a_raw, f + ".a", pc)
        axis = r.vector("axis", "dimensionless", (3,), required=False) or [0.0, 0.0, 1.0]
        drive = None
        if r.has("drive"):
            d = r.raw("drive")
            dr = TableReader(d, f + ".drive", pc)
            dtype = dr.string("type", ("angle", "torque"))
            sig = _signal(dr.raw("signal"), f + ".drive.signal", "angle" if dtype == "angle" else "torque", pc) if dtype else None
            dr.unknown_keys()
            if sig is not None:
                drive = PrescribedAngle(signal=sig) if dtype == "angle" else AppliedTorque(signal=sig)
        r.unknown_keys()
        if kind is None or b is None:
            continue
        try:
            joints.append(Joint(name=jname, kind=kind, b=b, a=a, drive=drive, axis=(axis[0], axis[1], axis[2])))  # type: ignore[arg-type]
        except ModelError as exc:
            pc.extend(exc)

    sliders, distances, cylinders = _line_elements(data, dim, pc)

    loads = []
    for lname, table in _tables(data, "loads", pc).items():
        f = f"loads.{lname}"
        r = TableReader(table, f, pc)
        at = _anchor(r.raw("at"), f + ".at", pc)
        force = r.vector("force", "force", (dim,))
        if dim == 2:
            moment: Any = r.quantity("moment", "torque", default=0.0)
        else:
            mv = r.vector("moment", "torque", (3,), required=False)
            moment = tuple(mv) if mv else (0.0, 0.0, 0.0)
        scale = _signal(r.raw("scale"), f + ".scale", "dimensionless", pc) if r.has("scale") else None
        r.unknown_keys()
        if at is not None and force is not None:
            loads.append(PointLoad(name=lname, at=at, force=tuple(force), moment=moment, scale=scale))

    outputs = []
    for oname, table in _tables(data, "outputs", pc).items():
        r = TableReader(table, f"outputs.{oname}", pc)
        at = _anchor(r.raw("at"), f"outputs.{oname}.at", pc)
        r.unknown_keys()
        if at is not None:
            outputs.append(PointOutput(name=oname, at=at))

    probes = []
    for pname, table in _tables(data, "probes", pc).items():
        r = TableReader(table, f"probes.{pname}", pc)
        beam = r.string("beam")
        s = r.quantity("s", "length", nonnegative=True)
        r.unknown_keys()
        if beam is not None and not math.isnan(s):
            probes.append(StressProbe(name=pname, beam=beam, s=s))

    cases: dict[str, SimulationSettings] = {}
    if "simulation" in data:
        st = _settings(data["simulation"], "default", "simulation", pc)
        if st is not None:
            cases["default"] = st
    for cname, table in _tables(data, "cases", pc).items():
        st = _settings(table, cname, f"cases.{cname}", pc)
        if st is not None:
            cases[cname] = st
    if state_file is not None:
        cases = {k: dataclasses.replace(c, state_file=state_file) for k, c in cases.items()}
    _check_size(beams, dim, cases, pc)
    # anchors name beams and bodies alike: those two share a namespace; each other kind has its
    # own (an output may be named after the body it follows)
    check_names([*((f"beams.{b}", b) for b in _tables(data, "beams", pc)),
                 *((f"bodies.{b}", b) for b in _tables(data, "bodies", pc))], pc)
    for kind in ("point_masses", "joints", "loads", "outputs", "probes", "cases"):
        check_names([(f"{kind}.{b}", b) for b in _tables(data, kind, pc)], pc)
    for case in cases.values():
        grid = np.linspace(0.0, case.t_end, 2001)
        for j in joints:
            if j.drive is not None:
                use = "angle" if isinstance(j.drive, PrescribedAngle) else "torque"
                pc.problems.extend(check_bounded(j.drive.signal, grid, use, f"joints.{j.name}.drive (case {case.name})"))
        for load in loads:
            if load.scale is not None:
                pc.problems.extend(check_bounded(load.scale, grid, "dimensionless", f"loads.{load.name}.scale (case {case.name})"))
    pc.raise_if_any()
    try:
        system = FlexibleSystem(
            name=name, dim=2 if dim == 2 else 3, beams=tuple(beams), bodies=tuple(bodies), point_masses=tuple(masses),
            joints=tuple(joints), sliders=tuple(sliders), distances=tuple(distances), cylinders=tuple(cylinders),
            loads=tuple(loads), outputs=tuple(outputs), probes=tuple(probes), gravity=tuple(gravity),
            rayleigh_alpha=alpha, rayleigh_beta=beta,
        )
    except ModelError as exc:
        raise ModelError(exc.problems, source=src) from None
    if not cases:
        raise ModelError("no [simulation] table and no [cases.NAME]: give t_end and dt", source=src)
    return system, cases

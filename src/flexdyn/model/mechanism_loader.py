"""Read a planar mechanism from a TOML model file (format: docs/_drafts/mechanism.md).

The file is data: `tomllib` parses it and every value is read through
`flexdyn.model.fields.TableReader`. Every problem in the file is collected and reported at once
as one `ModelError`; a file with any problem yields no mechanism at all (never a partial one).

Point references
----------------
A cylinder end, payload or force names a point and optionally the body that carries it
(``from_body``, ``to_body``, ``body``; ``"ground"`` for the ground). Without it, the point belongs
to the first body (in file order) that lists it, or to the ground if no body does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.damping import NO_DAMPING, Damping
from flexdyn.model.fields import TableReader, check_names, describe, load_toml, suggest
from flexdyn.model.hydraulics import parse_cylinder
from flexdyn.model.library import parse_materials, parse_sections
from flexdyn.model.mechanism import (
    GROUND,
    BeamMember,
    Body,
    Cylinder,
    LoadCase,
    Mechanism,
    Payload,
    PinJoint,
    PointForce,
    PointMass,
    RigidBody,
    SliderJoint,
)
from flexdyn.model.signals import Signal, check_bounded, check_finite, parse_signal
from flexdyn.model.state_file import state_file_key

__all__ = ["load_mechanism", "mechanism_from_dict"]

MECHANISM_SIGNAL_USES = ("length", "angle", "dimensionless")  # cylinder lengths, pin angles, force scales
HYDRAULIC_KEYS = ("bore", "rod", "stroke", "min_length", "dead_volume_cap", "dead_volume_rod", "hose_volume_cap",
                  "hose_volume_rod", "bulk_modulus", "model")
MAX_OBJECTS = 5000  # per kind (points, bodies, joints, ...)
MAX_COORDINATE = 1.0e5  # m
MAX_MAGNITUDE = 1.0e15  # kg, kg m^2, N: anything larger is a typo

def load_mechanism(path: str | Path) -> Mechanism:
    """Read a mechanism model file.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ModelError
        Listing every problem of the file.
    """
    data = load_toml(path)
    return mechanism_from_dict(data, source=str(path))


def mechanism_from_dict(data: Any, source: str | None = None) -> Mechanism:
    """Build a `Mechanism` from parsed TOML ``data``; raise one `ModelError` with every problem."""
    collector = ProblemCollector(source)
    try:
        mechanism = _Loader(data, collector).build()
    except RecursionError:
        raise ModelError("model nests too deeply", source) from None
    except ArithmeticError:
        problems = [*collector.problems, "a value is so large that computing with it overflows; check the units"]
        raise ModelError(problems, source) from None
    collector.raise_if_any()
    assert mechanism is not None
    return mechanism


def _named_tables(value: Any, kind: str, collector: ProblemCollector) -> Mapping[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        collector.add(f"{kind}: expected tables [{kind}.NAME], got {type(value).__name__} {describe(value)}")
        return {}
    if len(value) > MAX_OBJECTS:
        collector.add(f"{kind}: {len(value)} entries; at most {MAX_OBJECTS} allowed")
        return {}
    return value


class _Loader:
    def __init__(self, data: Any, collector: ProblemCollector) -> None:
        self.c = collector
        self.root = TableReader(data, "", collector)
        self.points: dict[str, tuple[float, float]] = {}
        self.body_points: dict[str, list[str]] = {}
        self.signal_tables: Mapping[str, Any] = {}
        self.signal_cache: dict[tuple[str, str], Signal | None] = {}

    # -- helpers ---------------------------------------------------------------------------------
    def bounded(self, r: TableReader, key: str, dimension: str, **kw: Any) -> float:
        value = r.quantity(key, dimension, **kw)
        if math.isfinite(value) and abs(value) > MAX_MAGNITUDE:
            r.collector.add(f"{r.field(key)} = {value:g} (SI) exceeds {MAX_MAGNITUDE:g}; check the unit")
            return math.nan
        return value

    def point_name(self, r: TableReader, key: str, *, required: bool = True) -> str | None:
        raw = r.raw(key)
        if raw is None:
            if required:
                r.problem(key, "missing; expected the name of a point defined in [points]")
            return None
        if not isinstance(raw, str):
            r.collector.add(f"{r.field(key)} = {describe(raw)}: expected the name of a point")
            return None
        if raw not in self.points:
            self.c.add(r.unknown_name_message(key, raw, sorted(self.points)))
            return None
        return raw

    def carrier(self, r: TableReader, key: str, point: str | None, *, allow_ground: bool = True) -> tuple[bool, str | None]:
        """(ok, body or None for ground) for the body carrying ``point``."""
        raw = r.raw(key)
        if point is None:
            return False, None
        if raw is None:
            carriers = [b for b, pts in self.body_points.items() if point in pts]
            if carriers:
                return True, carriers[0]
            if not allow_ground:
                r.problem(key, f"point '{point}' is carried by no body; name the body that carries it")
                return False, None
            return True, None
        if not isinstance(raw, str):
            r.collector.add(f"{r.field(key)} = {describe(raw)}: expected a body name or \"ground\"")
            return False, None
        if raw == GROUND:
            if not allow_ground:
                r.problem(key, "must be a body, not the ground")
                return False, None
            return True, None
        if raw not in self.body_points:
            self.c.add(r.unknown_name_message(key, raw, sorted(self.body_points)))
            return False, None
        if point not in self.body_points[raw]:
            r.collector.add(f"{r.field(key)} = {raw!r} does not carry point '{point}' (it carries {', '.join(self.body_points[raw])})")
            return False, None
        return True, raw

    def signal_ref(self, value: Any, field: str, use: str) -> Signal | None:
        if isinstance(value, str):
            if value not in self.signal_tables:
                hint = sorted(self.signal_tables)
                self.c.add(f"{field} = {value!r}: no signal of that name in [signals] (known: {', '.join(hint) or 'none'})")
                return None
            key = (value, use)
            if key not in self.signal_cache:
                self.signal_cache[key] = parse_signal(self.signal_tables[value], f"signals.{value}", use, self.c, value)
            return self.signal_cache[key]
        if isinstance(value, Mapping):
            return parse_signal(value, field, use, self.c)
        self.c.add(f"{field} = {describe(value)}: expected a signal name or an inline signal table {{ kind = ... }}")
        return None

    # -- sections of the file ----------------------------------------------------------------------
    def build(self) -> Mechanism | None:
        root = self.root
        head = root.subtable("mechanism", required=True)
        name, description = "mechanism", ""
        gravity: tuple[float, float] = (0.0, -9.81)
        if head is not None:
            name = head.string("name") or "mechanism"
            description = head.string("description", default="") or ""
            g = head.vector("gravity", "acceleration", (2,), required=False)
            if g is not None:
                gravity = (g[0], g[1])
            head.unknown_keys()
        self.read_points(root.raw("points"))
        materials = parse_materials(root.raw("materials"), self.c)
        try:
            sections = parse_sections(root.raw("sections"), self.c)
        except ArithmeticError:  # section formulas overflow on absurd dimensions
            self.c.add("sections: a dimension is so large that the section properties overflow; check the units")
            sections = {}
        raw_materials = root.raw("materials") or {}
        raw_sections = root.raw("sections") or {}
        bodies = self.read_bodies(root.raw("bodies"), materials, sections, raw_materials, raw_sections)
        self.signal_tables = _named_tables(root.raw("signals"), "signals", self.c)
        pins, sliders = self.read_joints(root.raw("joints"))
        cylinders = self.read_cylinders(root.raw("cylinders"))
        payloads = self.read_payloads(root.raw("payloads"))
        forces = self.read_forces(root.raw("forces"))
        cases = self.read_cases(root.raw("cases"), gravity)
        damping = self.read_damping(root.raw("damping"))
        root.unknown_keys()
        # bodies, joints, cylinders and loads share the namespaces of drives, results and plots;
        # points and signals have their own (a pin is often named after its point)
        check_names([(f"{kind}.{n}", str(n)) for kind in ("bodies", "joints", "cylinders", "payloads", "forces")
                     for n in _named_tables(root.table.get(kind), kind, ProblemCollector())], self.c)
        check_names([(f"points.{n}", str(n)) for n in _named_tables(root.table.get("points"), "points", ProblemCollector())],
                    self.c)
        check_names([(f"signals.{n}", str(n)) for n in self.signal_tables], self.c)
        check_names([(f"cases.{n}", str(n)) for n in _named_tables(root.table.get("cases"), "cases", ProblemCollector())],
                    self.c)
        for signal_name, table in self.signal_tables.items():
            if not any(key[0] == signal_name for key in self.signal_cache):
                # an unused signal is still checked: it must make sense for at least one use
                attempts = []
                for use in MECHANISM_SIGNAL_USES:
                    trial = ProblemCollector()
                    parse_signal(table, f"signals.{signal_name}", use, trial, signal_name)
                    attempts.append(trial.problems)
                if all(attempts):
                    self.c.problems.extend(attempts[0])
        if self.c.problems:
            return None
        try:
            mechanism = Mechanism(
                name=name,
                points=dict(self.points),
                bodies=tuple(bodies),
                pins=tuple(pins),
                sliders=tuple(sliders),
                cylinders=tuple(cylinders),
                payloads=tuple(payloads),
                forces=tuple(forces),
                cases=cases,
                description=description,
                damping=damping,
            )
        except ModelError as exc:
            self.c.extend(exc)
            return None
        for case in cases.values():
            grid = case.times()
            for driver, signal in case.drivers.items():
                try:
                    check_finite(signal, grid, f"cases.{case.name}.drive.{driver}")
                except ModelError as exc:
                    self.c.extend(exc)
                    continue
                use = "length" if any(c.name == driver for c in cylinders) else "angle"
                self.c.problems.extend(check_bounded(signal, grid, use, f"cases.{case.name}.drive.{driver}"))
            for force in forces:
                if force.scale is not None:
                    try:
                        check_finite(force.scale, grid, f"forces.{force.name}.scale")
                    except ModelError as exc:
                        self.c.extend(exc)
        return mechanism if not self.c.problems else None

    def read_points(self, value: Any) -> None:
        if value is None:
            self.c.add("points: missing; expected a table [points] of NAME = [x, y] in the assembly pose")
            return
        table = _named_tables(value, "points", self.c)
        r = TableReader(table, "points", self.c)
        for key in table:
            xy = r.vector(key, "length", (2,))
            if xy is None:
                continue
            if any(abs(v) > MAX_COORDINATE for v in xy):
                r.collector.add(f"{r.field(key)} = {describe(table[key])}: coordinates beyond {MAX_COORDINATE:g} m; check the unit")
                continue
            self.points[key] = (xy[0], xy[1])

    def point_list(self, r: TableReader, key: str, *, required: bool) -> list[str]:
        names = r.names(key, required=required)
        good = []
        for n in names:
            if n not in self.points:
                self.c.add(r.unknown_name_message(key, n, sorted(self.points)))
            elif n not in good:
                good.append(n)
        return good

    def read_bodies(
        self, value: Any, materials: dict[str, Any], sections: dict[str, Any], raw_m: Any, raw_s: Any
    ) -> list[Body]:
        tables = _named_tables(value, "bodies", self.c)
        if value is None or (isinstance(value, Mapping) and not value):
            self.c.add("bodies: missing; expected at least one table [bodies.NAME]")
        bodies: list[Body] = []
        for name, table in tables.items():
            r = TableReader(table, f"bodies.{name}", self.c)
            before = len(self.c.problems)
            if name == GROUND:
                self.c.add(f"bodies.{name}: the name '{GROUND}' is reserved for the ground")
            kind = r.string("type", ("rigid", "member"), default="rigid")
            if kind == "member":
                body = self.read_member(name, r, materials, sections, raw_m, raw_s, before)
            elif kind == "rigid":
                body = self.read_rigid(name, r, before)
            else:
                body = None
            r.unknown_keys()
            if body is not None and len(self.c.problems) == before:
                bodies.append(body)
        return bodies

    def read_rigid(self, name: str, r: TableReader, before: int) -> Body | None:
        names = self.point_list(r, "points", required=True)
        if names:
            self.body_points[name] = names
        mass = self.bounded(r, "mass", "mass", nonnegative=True)
        inertia = self.bounded(r, "inertia", "mass_inertia", nonnegative=True)
        com_raw = r.raw("com")
        com: tuple[float, float] | None = None
        if com_raw is None:
            if names:
                xs = [self.points[n] for n in names]
                com = (sum(p[0] for p in xs) / len(xs), sum(p[1] for p in xs) / len(xs))
        elif isinstance(com_raw, str):
            if com_raw in self.points:
                com = self.points[com_raw]
            else:
                self.c.add(r.unknown_name_message("com", com_raw, sorted(self.points)))
        else:
            xy = r.vector("com", "length", (2,))
            if xy is not None:
                if any(abs(v) > MAX_COORDINATE for v in xy):
                    r.problem("com", f"coordinates beyond {MAX_COORDINATE:g} m; check the unit")
                else:
                    com = (xy[0], xy[1])
        if len(self.c.problems) > before or com is None or not names:
            return None
        try:
            return RigidBody(name=name, points={n: self.points[n] for n in names}, mass=mass, com=com, inertia=inertia)
        except ModelError as exc:
            self.c.extend(exc)
            return None

    def read_member(
        self, name: str, r: TableReader, materials: dict[str, Any], sections: dict[str, Any], raw_m: Any, raw_s: Any,
        before: int,
    ) -> Body | None:
        seg_raw = r.raw("segments")
        segments: list[tuple[str, str]] = []
        if seg_raw is None:
            r.problem("segments", "missing; expected a list of point-name pairs, e.g. [[\"D\", \"E\"], [\"E\", \"C\"]]")
        elif not (isinstance(seg_raw, list) and seg_raw and all(
            isinstance(s, list) and len(s) == 2 and all(isinstance(p, str) for p in s) for s in seg_raw
        )):
            r.collector.add(f"{r.field('segments')} = {describe(seg_raw)}: expected a non-empty list of point-name pairs")
        elif len(seg_raw) > MAX_OBJECTS:
            r.problem("segments", f"has {len(seg_raw)} segments; at most {MAX_OBJECTS} allowed")
        else:
            for a, b in seg_raw:
                for p in (a, b):
                    if p not in self.points:
                        self.c.add(r.unknown_name_message("segments", p, sorted(self.points)))
                if a == b:
                    r.problem("segments", f"segment [{a!r}, {b!r}] joins a point to itself")
                segments.append((a, b))
        extra_points = self.point_list(r, "points", required=False)
        names: list[str] = []
        for a, b in segments:
            for p in (a, b):
                if p in self.points and p not in names:
                    names.append(p)
        names += [p for p in extra_points if p not in names]
        if names:
            self.body_points[name] = names
        section_name = r.string("section")
        material_name = r.string("material")
        section = material = None
        if section_name is not None:
            section = sections.get(section_name)
            if section is None and not (isinstance(raw_s, Mapping) and section_name in raw_s):
                self.c.add(r.unknown_name_message("section", section_name, sorted(sections)))
        if material_name is not None:
            material = materials.get(material_name)
            if material is None and not (isinstance(raw_m, Mapping) and material_name in raw_m):
                self.c.add(r.unknown_name_message("material", material_name, sorted(materials)))
        n_elements = r.integer("elements", min=1, max=1000, default=4)
        extras: list[PointMass] = []
        raw_extra = r.raw("extra_masses")
        if raw_extra is not None:
            if not isinstance(raw_extra, list) or len(raw_extra) > MAX_OBJECTS:
                r.collector.add(f"{r.field('extra_masses')} = {describe(raw_extra)}: expected a list of {{ point, mass, inertia }} tables")
            else:
                for i, item in enumerate(raw_extra):
                    er = TableReader(item, f"{r.field('extra_masses')}[{i}]", self.c)
                    b0 = len(self.c.problems)
                    point = self.point_name(er, "point")
                    m = self.bounded(er, "mass", "mass", nonnegative=True)
                    inertia = self.bounded(er, "inertia", "mass_inertia", nonnegative=True, default=0.0)
                    er.unknown_keys()
                    if point is not None and point not in names:
                        er.problem("point", f"'{point}' is not a point of member '{name}'")
                    if len(self.c.problems) == b0 and point is not None:
                        extras.append(PointMass(point=point, mass=m, inertia=inertia))
        if len(self.c.problems) > before or section is None or material is None or n_elements is None:
            return None
        try:
            member = BeamMember(
                name=name,
                points={n: self.points[n] for n in names},
                segments=tuple(segments),
                section=section,
                material=material,
                n_elements=n_elements,
                extra_masses=tuple(extras),
            )
        except ModelError as exc:
            self.c.extend(exc)
            return None
        for label, value, unit in (("mass", member.mass, "kg"), ("inertia", member.inertia, "kg m^2")):
            if not (math.isfinite(value) and value <= MAX_MAGNITUDE):
                self.c.add(f"bodies.{name}: derived {label} {value:g} {unit} (rho A L) exceeds {MAX_MAGNITUDE:g}; "
                           "check the section and material units")
                return None
        return member

    def read_joints(self, value: Any) -> tuple[list[PinJoint], list[SliderJoint]]:
        pins: list[PinJoint] = []
        sliders: list[SliderJoint] = []
        for name, table in _named_tables(value, "joints", self.c).items():
            r = TableReader(table, f"joints.{name}", self.c)
            before = len(self.c.problems)
            kind = r.string("type", ("pin", "slider"), default="pin")
            point = self.point_name(r, "point")
            raw_bodies = r.raw("bodies")
            bodies: list[str] = []
            if raw_bodies is None:
                r.problem("bodies", "missing; expected one or two body names (one: pinned to the ground)")
            elif isinstance(raw_bodies, str) or (
                isinstance(raw_bodies, list) and 1 <= len(raw_bodies) <= 2 and all(isinstance(b, str) for b in raw_bodies)
            ):
                bodies = [raw_bodies] if isinstance(raw_bodies, str) else list(raw_bodies)
                for i, b in enumerate(bodies):
                    if b != GROUND and b not in self.body_points:
                        self.c.add(r.unknown_name_message("bodies", b, sorted(self.body_points)))
                    elif b != GROUND and point is not None and point not in self.body_points[b] and (
                        kind != "slider" or i == 0
                    ):
                        r.problem("bodies", f"body '{b}' does not carry point '{point}'")
                if len(bodies) == 2 and bodies[0] == bodies[1]:
                    r.problem("bodies", f"joins body '{bodies[0]}' to itself")
            else:
                r.collector.add(f"{r.field('bodies')} = {describe(raw_bodies)}: expected one or two body names")
            moving = [b for b in bodies if b != GROUND]
            if bodies and not moving:
                r.problem("bodies", "joins the ground to the ground")
            if kind == "pin":
                reference = self.point_name(r, "reference", required=False)
                if reference is not None and moving and moving[0] in self.body_points and reference not in self.body_points[moving[0]]:
                    r.problem("reference", f"point '{reference}' is not carried by body '{moving[0]}'")
                r.unknown_keys()
                if len(self.c.problems) == before and point is not None and moving:
                    other = moving[1] if len(moving) == 2 else None
                    pins.append(PinJoint(name=name, point=point, body=moving[0], other=other, reference=reference))
            elif kind == "slider":
                direction = r.vector("direction", "dimensionless", (2,))
                if bodies and bodies[0] == GROUND:
                    r.problem("bodies", "the first body slides: it cannot be the ground (the guide comes second)")
                r.unknown_keys()
                if len(self.c.problems) == before and point is not None and direction is not None and moving:
                    other = moving[1] if len(moving) == 2 else None
                    try:
                        sliders.append(SliderJoint(name=name, point=point, body=moving[0], other=other,
                                                   direction=(direction[0], direction[1])))
                    except ModelError as exc:
                        self.c.extend(exc)
            else:
                r.unknown_keys(("reference", "direction"))
        return pins, sliders

    def read_cylinders(self, value: Any) -> list[Cylinder]:
        out: list[Cylinder] = []
        for name, table in _named_tables(value, "cylinders", self.c).items():
            r = TableReader(table, f"cylinders.{name}", self.c)
            before = len(self.c.problems)
            base = self.point_name(r, "from")
            rod_end = self.point_name(r, "to")
            ok_b, base_body = self.carrier(r, "from_body", base)
            ok_r, rod_body = self.carrier(r, "to_body", rod_end)
            hydraulic = parse_cylinder(name, table, self.c, path=f"cylinders.{name}")
            if hydraulic is not None:
                for key in ("bore", "rod", "stroke", "min_length"):
                    if getattr(hydraulic, key) > MAX_COORDINATE:
                        r.collector.add(f"{r.field(key)} = {getattr(hydraulic, key):g} m exceeds {MAX_COORDINATE:g} m; check the unit")
            barrel_mass = self.bounded(r, "barrel_mass", "mass", nonnegative=True, default=0.0)
            rod_mass = self.bounded(r, "rod_mass", "mass", nonnegative=True, default=0.0)
            count = r.integer("count", min=1, max=100, default=1)
            r.unknown_keys(HYDRAULIC_KEYS)
            if len(self.c.problems) > before or not (ok_b and ok_r) or base is None or rod_end is None:
                continue
            if count is None or hydraulic is None:
                continue
            try:
                out.append(
                    Cylinder(name=name, base=base, rod_end=rod_end, base_body=base_body, rod_body=rod_body,
                             hydraulic=hydraulic, count=count, barrel_mass=barrel_mass, rod_mass=rod_mass)
                )
            except ModelError as exc:
                self.c.extend(exc)
        return out

    def read_damping(self, value: Any) -> Damping:
        """The ``[damping]`` table (`flexdyn.model.damping`): ``modal_ratio`` (1),
        ``rayleigh_alpha`` (1/s), ``rayleigh_beta`` (s), ``cylinder`` (N s/m, every flexible
        cylinder) and ``cylinders = { name = "... N s/m" }``."""
        if value is None:
            return NO_DAMPING
        r = TableReader(value, "damping", self.c)
        before = len(self.c.problems)
        ratio = r.quantity("modal_ratio", "dimensionless", default=0.0, nonnegative=True)
        alpha = self.bounded(r, "rayleigh_alpha", "per_time", default=0.0, nonnegative=True)
        beta = self.bounded(r, "rayleigh_beta", "time", default=0.0, nonnegative=True)
        cyl = self.bounded(r, "cylinder", "damping", default=0.0, nonnegative=True)
        per: dict[str, float] = {}
        raw = r.raw("cylinders")
        if raw is not None:
            if not isinstance(raw, Mapping):
                r.problem("cylinders", "must be a table { cylinder_name = \"... N s/m\" }")
            else:
                sub = TableReader(raw, "damping.cylinders", self.c)
                per = {str(k): self.bounded(sub, str(k), "damping", nonnegative=True) for k in raw}
        r.unknown_keys()
        if len(self.c.problems) > before:
            return NO_DAMPING
        try:
            return Damping(modal_ratio=ratio, rayleigh_alpha=alpha, rayleigh_beta=beta, cylinder=cyl, cylinders=per)
        except ModelError as exc:
            self.c.extend(exc)
            return NO_DAMPING

    def read_payloads(self, value: Any) -> list[Payload]:
        out: list[Payload] = []
        for name, table in _named_tables(value, "payloads", self.c).items():
            r = TableReader(table, f"payloads.{name}", self.c)
            before = len(self.c.problems)
            point = self.point_name(r, "point")
            ok, body = self.carrier(r, "body", point, allow_ground=False)
            mass = self.bounded(r, "mass", "mass", nonnegative=True)
            inertia = self.bounded(r, "inertia", "mass_inertia", nonnegative=True, default=0.0)
            r.unknown_keys()
            if len(self.c.problems) == before and ok and point is not None and body is not None:
                out.append(Payload(name=name, point=point, body=body, mass=mass, inertia=inertia))
        return out

    def read_forces(self, value: Any) -> list[PointForce]:
        out: list[PointForce] = []
        for name, table in _named_tables(value, "forces", self.c).items():
            r = TableReader(table, f"forces.{name}", self.c)
            before = len(self.c.problems)
            point = self.point_name(r, "point")
            ok, body = self.carrier(r, "body", point, allow_ground=False)
            vector = r.vector("vector", "force", (2,))
            if vector is not None and any(abs(v) > MAX_MAGNITUDE for v in vector):
                r.problem("vector", f"components beyond {MAX_MAGNITUDE:g} N; check the unit")
            scale = None
            if r.has("scale"):
                scale = self.signal_ref(r.raw("scale"), r.field("scale"), "dimensionless")
            r.unknown_keys()
            if len(self.c.problems) == before and ok and point is not None and body is not None and vector is not None:
                out.append(PointForce(name=name, point=point, body=body, vector=(vector[0], vector[1]), scale=scale))
        return out

    def read_cases(self, value: Any, gravity: tuple[float, float]) -> dict[str, LoadCase]:
        cases: dict[str, LoadCase] = {}
        if value is None or (isinstance(value, Mapping) and not value):
            self.c.add("cases: missing; expected at least one table [cases.NAME]")
        for name, table in _named_tables(value, "cases", self.c).items():
            r = TableReader(table, f"cases.{name}", self.c)
            before = len(self.c.problems)
            t_start = r.quantity("t_start", "time", default=0.0)
            t_end = r.quantity("t_end", "time")
            dt = r.quantity("dt", "time", positive=True)
            end_effector = self.point_name(r, "end_effector")
            locked = r.names("locked", required=False)
            loads = r.names("loads", required=False)
            g = r.vector("gravity", "acceleration", (2,), required=False)
            state_file = state_file_key(r, self.c.source)
            drivers: dict[str, Signal] = {}
            drive = r.raw("drive")
            if drive is None:
                drive = {}
            if not isinstance(drive, Mapping):
                r.collector.add(f"{r.field('drive')} = {describe(drive)}: expected a table of CYLINDER_OR_PIN = signal")
            else:
                pins_with_ref = set()
                joints = self.root.table.get("joints")
                if isinstance(joints, Mapping):
                    pins_with_ref = {k for k, v in joints.items() if isinstance(v, Mapping) and "reference" in v}
                cylinders = self.root.table.get("cylinders")
                cylinder_names = set(cylinders) if isinstance(cylinders, Mapping) else set()
                for driver, spec in drive.items():
                    if driver not in pins_with_ref and driver not in cylinder_names:
                        known = sorted(pins_with_ref | cylinder_names)
                        hint = suggest(driver, known)
                        self.c.add(f"cases.{name}.drive: driver '{driver}' is neither a cylinder nor a pin with a "
                                   f"reference point{f' (did you mean {hint!r}?)' if hint else ''}; "
                                   f"drivable: {', '.join(known) or 'none'}")
                        continue
                    use = "angle" if driver in pins_with_ref else "length"
                    signal = self.signal_ref(spec, f"cases.{name}.drive.{driver}", use)
                    if signal is not None:
                        drivers[driver] = signal
            r.unknown_keys()
            if len(self.c.problems) > before or end_effector is None:
                continue
            try:
                cases[name] = LoadCase(
                    name=name,
                    drivers=drivers,
                    locked=tuple(locked),
                    t_start=t_start,
                    t_end=t_end,
                    dt=dt,
                    end_effector=end_effector,
                    gravity=(g[0], g[1]) if g is not None else gravity,
                    loads=tuple(loads),
                    state_file=state_file,
                )
            except ModelError as exc:
                self.c.extend(exc)
        return cases

"""The steel pan of seed 001 as data: a tenor pan with 29 notes on a concave spherical bowl.

Layout (chosen; the seed gives only "29 notes, low notes near the rim, ~75 x 75 mm"): a low-C
tenor pan in the usual "fourths and fifths" pattern.

- outer ring, 12 notes C4..B4, in the circle of fifths C G D A E B F# C# G# Eb Bb F, clockwise
  seen from above, 30 degrees apart, centres at radius 0.215 m;
- middle ring, 12 notes C5..B5, each the octave of the outer note at the same angle, radius
  0.145 m;
- inner ring, 5 notes C6 C#6 D6 Eb6 E6 at the angles of their outer notes, radius 0.065 m.

In this pattern D4 and G#4 are six fifths apart, i.e. diametrically opposite on the outer ring:
the longest move between two notes (the seed's G# -> D4). Every note is taken as a 75 x 75 mm
patch (real inner notes are smaller; the seed quotes one size).

Bowl (chosen): a spherical cap of rim diameter 0.56 m (tenor pan) and depth 0.12 m below the rim,
sphere radius ``R = (r_rim^2 + depth^2) / (2 depth) = 0.3867 m``. Pan frame: origin at the centre
of the rim circle, z up (towards the player), x towards the angle-0 direction; the surface is
``z(r) = -depth + R - sqrt(R^2 - r^2)``, and its unit normal (pointing out of the bowl, towards
the sphere's centre ``(0, 0, R - depth)``) is ``(centre - p) / R``. The pan is level; its placement
in the arm's base frame is a translation of the pan frame and a rotation ``yaw`` about z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError

FloatArray = NDArray[np.float64]

CIRCLE_OF_FIFTHS = ("C", "G", "D", "A", "E", "B", "F#", "C#", "G#", "Eb", "Bb", "F")
INNER_NOTES = ("C", "C#", "D", "Eb", "E")

NOTE_SIZE = 0.075
"""Side of a (square) note, m (the seed: ~75 x 75 mm)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PanLayout:
    """Note rings of a tenor pan and its bowl (SI).

    Parameters
    ----------
    rim_radius
        Radius of the rim circle, m.
    depth
        Depth of the bowl's lowest point below the rim plane, m.
    ring_radii
        Radial positions of the note centres for the outer, middle and inner rings, m.
    note_size
        Side of a note, m.
    """

    rim_radius: float = 0.28
    depth: float = 0.12
    ring_radii: tuple[float, float, float] = (0.215, 0.145, 0.065)
    note_size: float = NOTE_SIZE
    sphere_radius: float = field(init=False)

    def __post_init__(self) -> None:
        problems = []
        if not (math.isfinite(self.rim_radius) and self.rim_radius > 0):
            problems.append(f"steel pan: rim_radius = {self.rim_radius!r} m must be positive")
        if not (math.isfinite(self.depth) and 0 < self.depth <= self.rim_radius):
            problems.append(f"steel pan: depth = {self.depth!r} m must lie in (0, rim_radius = {self.rim_radius!r} m]")
        if not all(0 <= r < self.rim_radius for r in self.ring_radii):
            problems.append(f"steel pan: ring radii {self.ring_radii!r} m must lie inside the rim radius {self.rim_radius!r} m")
        if not (math.isfinite(self.note_size) and self.note_size > 0):
            problems.append(f"steel pan: note_size = {self.note_size!r} m must be positive")
        if problems:
            raise ModelError(problems)
        object.__setattr__(self, "sphere_radius", (self.rim_radius**2 + self.depth**2) / (2 * self.depth))

    def surface_height(self, r: FloatArray | float) -> FloatArray:
        """Bowl height ``z(r)`` in the pan frame at horizontal radius ``r`` (m), m (rim at 0)."""
        R = self.sphere_radius
        r = np.minimum(np.asarray(r, dtype=float), self.rim_radius)
        return np.asarray(-self.depth + R - np.sqrt(R**2 - r**2))

    def surface_point(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Points of the bowl above/below pan-frame ``(x, y)`` (m), shape ``x.shape + (3,)``."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return np.stack([x, y, self.surface_height(np.hypot(x, y))], axis=-1)

    def surface_normal(self, points: FloatArray) -> FloatArray:
        """Unit normals at bowl points (pan frame), pointing out of the bowl."""
        centre = np.array([0.0, 0.0, self.sphere_radius - self.depth])
        v = centre - np.asarray(points, dtype=float)
        return np.asarray(v / np.linalg.norm(v, axis=-1, keepdims=True))


@dataclass(frozen=True, slots=True)
class Note:
    """One note: name with octave, ring (0 outer, 1 middle, 2 inner), centre and unit normal in
    the pan frame (m, 1)."""

    name: str
    ring: int
    angle: float
    centre: FloatArray
    normal: FloatArray


def note_angle(pitch_class: str) -> float:
    """Angle of a pitch class's outer note in the pan frame, rad (C at 0, clockwise from above)."""
    return -2.0 * math.pi * CIRCLE_OF_FIFTHS.index(pitch_class) / 12.0


def tenor_pan_notes(layout: PanLayout | None = None) -> tuple[Note, ...]:
    """The 29 notes (12 outer, 12 middle, 5 inner) of the layout, in the pan frame."""
    lay = layout or PanLayout()
    rings = ((0, CIRCLE_OF_FIFTHS, 4), (1, CIRCLE_OF_FIFTHS, 5), (2, INNER_NOTES, 6))
    notes = []
    for ring, names, octave in rings:
        r = lay.ring_radii[ring]
        for pc in names:
            phi = note_angle(pc)
            p = lay.surface_point(np.array(r * math.cos(phi)), np.array(r * math.sin(phi)))
            notes.append(Note(f"{pc}{octave}", ring, phi, p, lay.surface_normal(p)))
    return tuple(notes)


@dataclass(frozen=True, slots=True, kw_only=True)
class PanPlacement:
    """Where the pan sits in the arm's base frame: the pan-frame origin (rim centre), m, and a
    rotation ``yaw`` about the vertical z axis, rad."""

    origin: FloatArray
    yaw: float

    def rotation(self) -> FloatArray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def to_base(self, points: FloatArray) -> FloatArray:
        """Pan-frame points to base-frame points, m."""
        return np.asarray(np.asarray(points, dtype=float) @ self.rotation().T + np.asarray(self.origin, dtype=float))

    def direction_to_base(self, vectors: FloatArray) -> FloatArray:
        """Pan-frame directions to base-frame directions."""
        return np.asarray(np.asarray(vectors, dtype=float) @ self.rotation().T)

    def to_pan(self, points: FloatArray) -> FloatArray:
        """Base-frame points to pan-frame points, m."""
        return np.asarray((np.asarray(points, dtype=float) - np.asarray(self.origin, dtype=float)) @ self.rotation())


def find_note(notes: tuple[Note, ...], name: str) -> Note:
    """The note called ``name`` (e.g. ``"G#4"``)."""
    for note in notes:
        if note.name == name:
            return note
    raise ModelError(f"steel pan: no note {name!r}; notes: {', '.join(n.name for n in notes)}")


def place_pan(start: FloatArray, end: FloatArray, start_note: str, end_note: str, layout: PanLayout | None = None) -> PanPlacement:
    """Level pan placement putting ``start_note`` at ``start`` and ``end_note`` at ``end`` (base frame).

    The yaw aligns the notes' horizontal chord with that of the two points and the origin is
    chosen by least squares (exact when the two points are as far apart, horizontally and
    vertically, as the two notes).
    """
    lay = layout or PanLayout()
    notes = tenor_pan_notes(lay)
    a, b = find_note(notes, start_note).centre, find_note(notes, end_note).centre
    p, q = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    yaw = math.atan2(q[1] - p[1], q[0] - p[0]) - math.atan2(b[1] - a[1], b[0] - a[0])
    rot = PanPlacement(origin=np.zeros(3), yaw=yaw)
    origin = 0.5 * ((p - rot.to_base(a)) + (q - rot.to_base(b)))
    return PanPlacement(origin=origin, yaw=yaw)


@dataclass(frozen=True, slots=True, kw_only=True)
class PanSetup:
    """A placed pan and the notes a move goes between."""

    layout: PanLayout
    placement: PanPlacement
    start_note: str
    end_note: str

    def notes_in_base(self) -> tuple[tuple[str, ...], FloatArray, FloatArray]:
        """Note names, centres (29, 3) m and unit normals (29, 3), in the arm's base frame."""
        notes = tenor_pan_notes(self.layout)
        names = tuple(n.name for n in notes)
        centres = self.placement.to_base(np.array([n.centre for n in notes]))
        normals = self.placement.direction_to_base(np.array([n.normal for n in notes]))
        return names, centres, normals

    def note(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Centre (m) and unit normal of note ``name`` in the base frame."""
        note = find_note(tenor_pan_notes(self.layout), name)
        return self.placement.to_base(note.centre), self.placement.direction_to_base(note.normal)

    def clearance(self, points: FloatArray) -> FloatArray:
        """Height of base-frame points above the bowl surface below them, m (``nan`` outside the rim)."""
        local = self.placement.to_pan(points)
        r = np.hypot(local[..., 0], local[..., 1])
        height = local[..., 2] - self.layout.surface_height(r)
        return np.where(r <= self.layout.rim_radius, height, np.nan)


def parse_pan(table: object, source: str | None = None) -> PanSetup:
    """Read a ``[pan]`` table of a model file::

        [pan]
        rim_diameter = "560 mm"
        depth = "190 mm"
        ring_radii = ["215 mm", "145 mm", "65 mm"]
        note_size = "75 mm"
        origin = ["...", "...", "..."]      # pan-frame origin (rim centre) in the arm's base frame
        yaw = "... deg"
        start_note = "G#4"
        end_note = "D4"
    """
    from flexdyn.errors import ProblemCollector
    from flexdyn.model.fields import TableReader

    c = ProblemCollector(source)
    r = TableReader(table, "pan", c)
    rim = r.quantity("rim_diameter", "length", positive=True) / 2
    depth = r.quantity("depth", "length", positive=True)
    radii = r.vector("ring_radii", "length", (3,))
    size = r.quantity("note_size", "length", default=NOTE_SIZE, positive=True)
    origin = r.vector("origin", "length", (3,))
    yaw = r.quantity("yaw", "angle")
    start = r.string("start_note")
    end = r.string("end_note")
    r.unknown_keys()
    c.raise_if_any()
    try:
        layout = PanLayout(rim_radius=rim, depth=depth, ring_radii=tuple(radii or ()), note_size=size)  # type: ignore[arg-type]
        names = [n.name for n in tenor_pan_notes(layout)]
        for key, value in (("start_note", start), ("end_note", end)):
            if value not in names:
                c.add(r.unknown_name_message(key, str(value), names))
        c.raise_if_any()
    except ModelError as exc:
        raise ModelError(exc.problems, source) from None
    return PanSetup(layout=layout, placement=PanPlacement(origin=np.asarray(origin, dtype=float), yaw=yaw), start_note=str(start), end_note=str(end))

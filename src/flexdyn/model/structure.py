"""Plain frame structures: points, members, supports, masses and loads (the description only).

A `Structure` is a constant model object (SI, validated once). Its `Structure.mesh` turns it into
nodes and two-node elements; `flexdyn.fem.assembly.assemble_structure` builds the FE matrices.

Node DOFs: planar ``[ux uy rz]``; spatial ``[ux uy uz rx ry rz]`` (translations m, rotations rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError
from flexdyn.model.material import Material
from flexdyn.model.sections import Section

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "DOF_NAMES",
    "SUPPORT_PRESETS",
    "Member",
    "Support",
    "NodeMass",
    "PointLoad",
    "Structure",
    "Mesh",
]

DOF_NAMES = {2: ("ux", "uy", "rz"), 3: ("ux", "uy", "uz", "rx", "ry", "rz")}
"""Names of the node DOFs, in DOF order, per dimension."""

SUPPORT_PRESETS = {
    2: {"clamped": ("ux", "uy", "rz"), "pinned": ("ux", "uy")},
    3: {"clamped": ("ux", "uy", "uz", "rx", "ry", "rz"), "pinned": ("ux", "uy", "uz")},
}
"""Named support conditions: which DOFs they fix."""


MAX_ELEMENTS_PER_MEMBER = 1000
"""Refinement limit per member. Round-off in the lowest frequency of one cantilever member grows
with its element count (the stiffness spectrum spans (L/h)^4): measured 2e-9 at 300 elements,
1e-7 at 700 and 1000, 4e-6 at 1400, 3e-4 at 2000 (benchmarks/fem_scaling.py); the discretisation
error is already 1e-10 at 100 elements."""


MAX_ELEMENTS = 1_000_000
"""Total element limit of a structure (memory guard: about 2.3 kB of matrices per 3D element)."""


def _finite(values: tuple[float, ...]) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


@dataclass(frozen=True, slots=True, kw_only=True)
class Member:
    """A straight beam between two named points, meshed into equal elements.

    Parameters
    ----------
    name
        Name used in messages and output.
    start, end
        Names of the end points.
    section, material
        Cross-section and material.
    elements
        Number of elements (1 to `MAX_ELEMENTS_PER_MEMBER`).
    orientation
        Spatial models: reference vector in the local x-y plane (see `flexdyn.fem.frame3d`),
        ``None`` for the default; ignored in planar models.
    shear_deformation
        Spatial models: Timoshenko element with the section's shear areas.
    """

    name: str
    start: str
    end: str
    section: Section
    material: Material
    elements: int = 1
    orientation: tuple[float, float, float] | None = None
    shear_deformation: bool = False

    def __post_init__(self) -> None:
        problems = []
        if not (isinstance(self.elements, int) and self.elements >= 1):
            problems.append(f"member '{self.name}': elements = {self.elements!r} must be an integer >= 1")
        elif self.elements > MAX_ELEMENTS_PER_MEMBER:
            problems.append(
                f"member '{self.name}': elements = {self.elements} exceeds {MAX_ELEMENTS_PER_MEMBER}; finer meshes "
                "lose their lowest frequencies to round-off (the stiffness spectrum grows as (L/h)^4); 100 "
                "elements already give them to 1e-10"
            )
        if self.start == self.end:
            problems.append(f"member '{self.name}': starts and ends at the same point '{self.start}'")
        if self.orientation is not None and (len(self.orientation) != 3 or not _finite(self.orientation)):
            problems.append(f"member '{self.name}': orientation {self.orientation!r} must be 3 finite numbers")
        if problems:
            raise ModelError(problems)


@dataclass(frozen=True, slots=True, kw_only=True)
class Support:
    """DOFs held at zero at a point (``dofs`` by name, see `DOF_NAMES`)."""

    name: str
    point: str
    dofs: tuple[str, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class NodeMass:
    """A point mass or rigid body attached at a point.

    Parameters
    ----------
    mass
        kg.
    inertia
        About the body's centre of mass, kg m^2: planar ``(J,)``; spatial 3 principal moments
        along the global axes or 9 tensor entries (row-major).
    offset
        Centre of mass relative to the point, m, (dim,).
    """

    name: str
    point: str
    mass: float
    inertia: tuple[float, ...] = ()
    offset: tuple[float, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class PointLoad:
    """A static force (N, (dim,)) and moment (N m: planar ``(Mz,)``, spatial ``(Mx, My, Mz)``)."""

    name: str
    point: str
    force: tuple[float, ...]
    moment: tuple[float, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Mesh:
    """Nodes and elements of a structure.

    Attributes
    ----------
    coords
        Node coordinates, m, (n_nodes, dim). The structure's points come first, in order.
    elements
        Node numbers of each element, (n_el, 2).
    element_member
        Member index of each element, (n_el,).
    point_node
        Node number of each named point.
    member_nodes
        Node numbers along each member, start to end, (elements + 1,) each.
    """

    coords: FloatArray
    elements: IntArray
    element_member: IntArray
    point_node: dict[str, int]
    member_nodes: tuple[IntArray, ...]

    @property
    def n_nodes(self) -> int:
        return int(self.coords.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.elements.shape[0])


@dataclass(frozen=True, slots=True, kw_only=True)
class Structure:
    """A frame structure model (SI).

    Parameters
    ----------
    name
        Name of the model.
    dim
        2 (planar, x-y plane) or 3.
    points
        Named points, coordinates in m, each of length ``dim``.
    members, supports, masses, loads
        See `Member`, `Support`, `NodeMass`, `PointLoad`.
    gravity
        Gravitational acceleration vector, m/s^2, (dim,), used for self-weight in static
        solves (default -9.80665 along y in 2D, along z in 3D).
    """

    name: str
    dim: int
    points: dict[str, tuple[float, ...]]
    members: tuple[Member, ...]
    supports: tuple[Support, ...] = ()
    masses: tuple[NodeMass, ...] = ()
    loads: tuple[PointLoad, ...] = ()
    gravity: tuple[float, ...] | None = None
    _mesh: Mesh | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        problems: list[str] = []
        if self.dim not in (2, 3):
            raise ModelError(f"structure '{self.name}': dimension {self.dim!r} must be 2 or 3")
        d = self.dim
        if self.gravity is None:
            object.__setattr__(self, "gravity", (0.0, -9.80665) if d == 2 else (0.0, 0.0, -9.80665))
        elif len(self.gravity) != d or not _finite(self.gravity):
            problems.append(f"structure '{self.name}': gravity {self.gravity!r} m/s^2 must be {d} finite numbers")
        for name, xyz in self.points.items():
            if len(xyz) != d or not _finite(tuple(xyz)):
                problems.append(f"point '{name}': coordinates {list(xyz)!r} m must be {d} finite numbers")
        if not self.members:
            problems.append(f"structure '{self.name}': has no members")
        total = sum(m.elements for m in self.members if isinstance(m.elements, int))
        if total > MAX_ELEMENTS:
            problems.append(f"structure '{self.name}': {total} elements in all; at most {MAX_ELEMENTS} allowed")
        names: set[str] = set()
        for m in self.members:
            if m.name in names:
                problems.append(f"member '{m.name}': defined twice")
            names.add(m.name)
            for end in (m.start, m.end):
                if end not in self.points:
                    problems.append(f"member '{m.name}': point '{end}' is not defined")
            if m.start in self.points and m.end in self.points and len(self.points[m.start]) == d:
                gap = float(np.linalg.norm(np.subtract(self.points[m.end], self.points[m.start])))
                if not gap > 0:
                    problems.append(f"member '{m.name}': points '{m.start}' and '{m.end}' coincide (length 0 m)")
        used = {m.start for m in self.members} | {m.end for m in self.members}
        for name in self.points:
            if name not in used:
                problems.append(f"point '{name}': not an end of any member (it would be a node without stiffness)")
        allowed = DOF_NAMES[d]
        for s in self.supports:
            if s.point not in self.points:
                problems.append(f"support '{s.name}': point '{s.point}' is not defined")
            bad = [x for x in s.dofs if x not in allowed]
            if bad:
                problems.append(f"support '{s.name}': unknown DOF(s) {bad}; allowed: {', '.join(allowed)}")
            if not s.dofs:
                problems.append(f"support '{s.name}': fixes no DOF")
        n_inertia = (1,) if d == 2 else (3, 9)
        for nm in self.masses:
            if nm.point not in self.points:
                problems.append(f"mass '{nm.name}': point '{nm.point}' is not defined")
            if not (math.isfinite(nm.mass) and nm.mass >= 0):
                problems.append(f"mass '{nm.name}': mass {nm.mass!r} kg must be non-negative")
            if nm.inertia and (len(nm.inertia) not in n_inertia or not _finite(nm.inertia)):
                problems.append(f"mass '{nm.name}': inertia must have {' or '.join(map(str, n_inertia))} values in kg m^2")
            if nm.offset and (len(nm.offset) != d or not _finite(nm.offset)):
                problems.append(f"mass '{nm.name}': offset must have {d} values in m")
        n_moment = 1 if d == 2 else 3
        for ld in self.loads:
            if ld.point not in self.points:
                problems.append(f"load '{ld.name}': point '{ld.point}' is not defined")
            if len(ld.force) != d or not _finite(ld.force):
                problems.append(f"load '{ld.name}': force must have {d} values in N")
            if len(ld.moment) != n_moment or not _finite(ld.moment):
                problems.append(f"load '{ld.name}': moment must have {n_moment} value(s) in N m")
        if problems:
            raise ModelError(problems)
        object.__setattr__(self, "_mesh", self._build_mesh())

    @property
    def dofs_per_node(self) -> int:
        return 3 if self.dim == 2 else 6

    @property
    def mesh(self) -> Mesh:
        """Nodes and elements (points first, then the interior nodes of each member)."""
        assert self._mesh is not None
        return self._mesh

    def _build_mesh(self) -> Mesh:
        names = list(self.points)
        point_node = {n: i for i, n in enumerate(names)}
        coords: list[FloatArray] = [np.array([self.points[n] for n in names], dtype=float)]
        next_node = len(names)
        elements: list[IntArray] = []
        owner: list[IntArray] = []
        member_nodes: list[IntArray] = []
        for k, m in enumerate(self.members):
            a = np.asarray(self.points[m.start], dtype=float)
            b = np.asarray(self.points[m.end], dtype=float)
            n_int = m.elements - 1
            t = np.arange(1, n_int + 1) / m.elements
            coords.append(a[None, :] + t[:, None] * (b - a)[None, :])
            nodes = np.concatenate([[point_node[m.start]], next_node + np.arange(n_int), [point_node[m.end]]])
            next_node += n_int
            member_nodes.append(nodes.astype(np.int64))
            elements.append(np.c_[nodes[:-1], nodes[1:]].astype(np.int64))
            owner.append(np.full(m.elements, k, dtype=np.int64))
        return Mesh(
            coords=np.vstack(coords),
            elements=np.vstack(elements),
            element_member=np.concatenate(owner),
            point_node=point_node,
            member_nodes=tuple(member_nodes),
        )

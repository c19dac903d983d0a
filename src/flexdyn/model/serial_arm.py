"""Serial arms described by standard Denavit-Hartenberg parameters.

Convention (standard, distal D-H, as in Spong & Vidyasagar): frame ``i`` is fixed to link ``i``
at its distal joint. Joint ``i`` (1-based) turns about the axis ``z_{i-1}`` of frame ``i-1``;
the transform from frame ``i-1`` to frame ``i`` is

    A_i(q_i) = Rz(theta_i) . Tz(d_i) . Tx(a_i) . Rx(alpha_i),   theta_i = theta_offset_i + q_i,

so ``a_i`` is the distance between ``z_{i-1}`` and ``z_i`` along ``x_i``, ``alpha_i`` the twist
from ``z_{i-1}`` to ``z_i`` about ``x_i`` and ``d_i`` the offset along ``z_{i-1}``. Frame 0 is
the base frame (world frame of the arm). A joint is revolute (``theta_i = theta_offset_i +
q_i``, ``q_i`` in rad) or prismatic (``d_i + q_i`` replaces ``d_i``: the joint slides link ``i``
along ``z_{i-1}``, ``q_i`` in m). ``q_i`` is the joint variable a joint law prescribes, so
``q = 0`` is the arm's home pose.

Each link is modelled as a straight beam from the origin of frame ``i-1`` to the origin of
frame ``i`` (in frame ``i`` that segment runs from ``(-a, -d sin(alpha), -d cos(alpha))`` to
the origin; for a prismatic joint in the home pose: the link is a rigid body of that shape
carried by frame ``i``, sliding with it), with a uniform section and material, plus an optional lumped mass (a motor, a
stick) at a point of that segment. A link is either rigid or flexible; both carry the same
mass properties, a flexible link additionally deforms in the flexible analyses. A rigid link
without a section may give its mass properties directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.material import Material
from flexdyn.model.sections import Section
from flexdyn.model.signals import Signal

FloatArray = NDArray[np.float64]


def _finite(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


# ---------------------------------------------------------------------------------------------
# D-H table and links
# ---------------------------------------------------------------------------------------------


#: the joint types of a D-H row
JOINT_TYPES = ("revolute", "prismatic")


@dataclass(frozen=True, slots=True, kw_only=True)
class DHParameters:
    """One row of a standard D-H table (see the module docstring).

    Parameters
    ----------
    a
        Link length along ``x_i``, m.
    alpha
        Link twist about ``x_i``, rad.
    d
        Link offset along ``z_{i-1}``, m.
    theta_offset
        Joint angle at ``q_i = 0``, rad.
    joint
        ``"revolute"`` (``q_i`` turns about ``z_{i-1}``, rad) or ``"prismatic"`` (``q_i`` adds
        to ``d``, m: ``d`` is the offset in the home pose).
    """

    a: float
    alpha: float
    d: float = 0.0
    theta_offset: float = 0.0
    joint: str = "revolute"

    def __post_init__(self) -> None:
        problems = []
        if self.joint not in JOINT_TYPES:
            problems.append(f"D-H row: joint = {self.joint!r} must be one of {', '.join(map(repr, JOINT_TYPES))}")
        for key, unit in (("a", "m"), ("alpha", "rad"), ("d", "m"), ("theta_offset", "rad")):
            value = getattr(self, key)
            if not _finite(value):
                problems.append(f"D-H row: {key} = {value!r} {unit} must be a finite number")
        if problems:
            raise ModelError(problems)

    def beam_start(self) -> FloatArray:
        """Origin of frame ``i-1`` seen in frame ``i``, m: the proximal end of the link's beam."""
        return np.array([-self.a, -self.d * math.sin(self.alpha), -self.d * math.cos(self.alpha)])


@dataclass(frozen=True, slots=True, kw_only=True)
class DHTable:
    """The kinematic description of a serial chain, as arrays of shape (n,).

    ``a`` and ``d`` in m, ``alpha`` and ``theta_offset`` in rad (see the module docstring);
    ``prismatic`` (bool, default all False) marks the prismatic joints.
    """

    a: FloatArray
    alpha: FloatArray
    d: FloatArray
    theta_offset: FloatArray
    prismatic: NDArray[np.bool_] | None = None

    @property
    def n_joints(self) -> int:
        return len(self.a)

    @property
    def is_prismatic(self) -> NDArray[np.bool_]:
        """Which joints are prismatic, (n,) bool."""
        return np.zeros(len(self.a), dtype=bool) if self.prismatic is None else np.asarray(self.prismatic, dtype=bool)

    @staticmethod
    def from_rows(rows: tuple[DHParameters, ...] | list[DHParameters]) -> DHTable:
        return DHTable(
            a=np.array([r.a for r in rows], dtype=float),
            alpha=np.array([r.alpha for r in rows], dtype=float),
            d=np.array([r.d for r in rows], dtype=float),
            theta_offset=np.array([r.theta_offset for r in rows], dtype=float),
            prismatic=np.array([r.joint == "prismatic" for r in rows], dtype=bool),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class RigidBodyInertia:
    """Mass properties of a body in its own frame.

    Parameters
    ----------
    mass
        kg.
    center_of_mass
        Centre of mass in the body frame, m, shape (3,).
    inertia
        Inertia tensor about the centre of mass, in body-frame axes, kg m^2, shape (3, 3).
    """

    mass: float
    center_of_mass: FloatArray
    inertia: FloatArray


def beam_frame(dh: DHParameters) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Geometry of a link's beam in frame ``i``.

    Returns
    -------
    start, end
        Proximal and distal end points, m, shape (3,). ``end`` is the origin of frame ``i``.
    axes
        (3, 3) matrix whose columns are the beam's local x (start to end), y and z axes in frame
        ``i``. The section's z axis is the component of ``z_i`` (the next joint axis) normal to
        the beam; if the beam runs along ``z_i``, it is the component of ``x_i``.
    """
    start = dh.beam_start()
    end = np.zeros(3)
    length = float(np.linalg.norm(end - start))
    ex = (end - start) / length if length > 0 else np.array([1.0, 0.0, 0.0])
    ref = np.array([0.0, 0.0, 1.0])
    if abs(ex @ ref) > 0.99:
        ref = np.array([1.0, 0.0, 0.0]) if abs(ex[0]) < 0.99 else np.array([0.0, 1.0, 0.0])
    ez = ref - (ref @ ex) * ex
    ez /= np.linalg.norm(ez)
    ey = np.cross(ez, ex)
    return start, end, np.column_stack([ex, ey, ez])


@dataclass(frozen=True, slots=True, kw_only=True)
class SerialLink:
    """A link of a serial arm with the joint that drives it (joint ``i`` turns link ``i``).

    Parameters
    ----------
    name
        Link name.
    dh
        Its D-H row.
    flexible
        Whether the flexible analyses deform this link.
    section, material
        Uniform beam section and material along the straight segment from the origin of frame
        ``i-1`` to that of frame ``i``. Required for a flexible link.
    lumped_mass
        Point mass (motor, tool) on the beam, kg.
    lumped_position
        Where the lumped mass sits, as a fraction of the beam from its proximal end, 1.
    body
        Explicit mass properties of a rigid link without a section (frame ``i``).
    """

    name: str
    dh: DHParameters
    flexible: bool = False
    section: Section | None = None
    material: Material | None = None
    lumped_mass: float = 0.0
    lumped_position: float = 1.0
    body: RigidBodyInertia | None = None
    inertia: RigidBodyInertia = field(init=False, repr=False)

    def __post_init__(self) -> None:
        problems = []
        who = f"link '{self.name}'"
        if not (_finite(self.lumped_mass) and self.lumped_mass >= 0):
            problems.append(f"{who}: lumped_mass = {self.lumped_mass!r} kg must be non-negative")
        if not (_finite(self.lumped_position) and 0.0 <= self.lumped_position <= 1.0):
            problems.append(f"{who}: lumped_position = {self.lumped_position!r} (fraction of the length) must lie in [0, 1]")
        has_beam = self.section is not None or self.material is not None
        if has_beam and (self.section is None or self.material is None):
            problems.append(f"{who}: a beam needs both a section and a material (got only one)")
        if self.flexible and not has_beam:
            problems.append(f"{who}: a flexible link needs a section and a material")
        if has_beam and self.body is not None:
            problems.append(f"{who}: give either a section and material or explicit mass properties, not both")
        if self.body is None and not has_beam and self.lumped_mass == 0:
            problems.append(f"{who}: has no mass at all (no section, no lumped mass, no mass properties)")
        length = math.hypot(self.dh.a, self.dh.d)
        if self.flexible and length <= 0:
            problems.append(f"{who}: a flexible link needs a positive length, got a = 0 m and d = 0 m")
        if self.body is not None:
            b = self.body
            if not (_finite(b.mass) and b.mass > 0):
                problems.append(f"{who}: mass = {b.mass!r} kg must be positive")
            inertia = np.asarray(b.inertia, dtype=float)
            if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T, rtol=1e-12, atol=1e-15):
                problems.append(f"{who}: inertia must be a symmetric 3x3 tensor in kg m^2")
            elif np.linalg.eigvalsh(inertia).min() < -1e-15:
                problems.append(f"{who}: inertia tensor (kg m^2) must be positive semi-definite")
            if np.asarray(b.center_of_mass).shape != (3,):
                problems.append(f"{who}: center_of_mass must have 3 components in m")
        if problems:
            raise ModelError(problems)
        object.__setattr__(self, "inertia", self._mass_properties())

    @property
    def length(self) -> float:
        """Beam length, m."""
        return math.hypot(self.dh.a, self.dh.d)

    @property
    def beam_mass(self) -> float:
        """Mass of the beam alone (rho A L), kg."""
        if self.section is None or self.material is None:
            return 0.0
        return self.material.rho * self.section.A * self.length

    @property
    def mass(self) -> float:
        """Total mass (beam + lumped, or the explicit mass), kg."""
        return self.inertia.mass

    def _mass_properties(self) -> RigidBodyInertia:
        masses: list[float] = []
        points: list[FloatArray] = []
        inertias: list[FloatArray] = []
        if self.body is not None:
            masses.append(float(self.body.mass))
            points.append(np.asarray(self.body.center_of_mass, dtype=float))
            inertias.append(np.asarray(self.body.inertia, dtype=float))
        start, end, axes = beam_frame(self.dh)
        if self.section is not None and self.material is not None and self.length > 0:
            rho, sec, L = self.material.rho, self.section, self.length
            m = rho * sec.A * L
            # slender uniform beam: polar term about its axis, rod term + section terms across it
            local = np.diag([rho * L * (sec.Iy + sec.Iz), m * L**2 / 12 + rho * L * sec.Iy, m * L**2 / 12 + rho * L * sec.Iz])
            masses.append(m)
            points.append(0.5 * (start + end))
            inertias.append(axes @ local @ axes.T)
        if self.lumped_mass > 0:
            masses.append(float(self.lumped_mass))
            points.append(start + self.lumped_position * (end - start))
            inertias.append(np.zeros((3, 3)))
        total = float(sum(masses))
        com = sum(m * p for m, p in zip(masses, points)) / total
        inertia = np.zeros((3, 3))
        for m, p, i_c in zip(masses, points, inertias):
            r = p - com
            inertia += i_c + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
        return RigidBodyInertia(mass=total, center_of_mass=np.asarray(com, dtype=float), inertia=inertia)


# ---------------------------------------------------------------------------------------------
# The arm
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class SerialArm:
    """A serial arm of revolute and prismatic joints, its joint laws and its run settings.

    Parameters
    ----------
    name
        Model name.
    links
        Links from the base outwards; link ``i`` is turned by joint ``i``.
    joint_laws
        One signal per joint giving ``q_i(t)``, rad (revolute) or m (prismatic) (any
        `flexdyn.model.signals.Signal`).
    tool
        Tool point (the stick's tip) in the last frame, m, shape (3,).
    gravity
        Gravitational acceleration in the base frame, m/s^2, shape (3,).
    move_time
        End of the commanded motion, s.
    end_time
        End of the analysis, s (not before ``move_time``).
    """

    name: str
    links: tuple[SerialLink, ...]
    joint_laws: tuple[Signal, ...]
    tool: FloatArray = field(default_factory=lambda: np.zeros(3))
    gravity: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    move_time: float = 1.0
    end_time: float = 1.0

    def __post_init__(self) -> None:
        problems = ProblemCollector()
        who = f"serial arm '{self.name}'"
        if len(self.links) == 0:
            problems.add(f"{who}: needs at least one link, got 0")
        if len(self.joint_laws) != len(self.links):
            problems.add(f"{who}: {len(self.joint_laws)} joint laws for {len(self.links)} links (need one per joint)")
        names = [link.name for link in self.links]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            problems.add(f"{who}: link names must be unique, repeated: {', '.join(dupes)}")
        tool = np.asarray(self.tool, dtype=float)
        gravity = np.asarray(self.gravity, dtype=float)
        if tool.shape != (3,) or not np.all(np.isfinite(tool)):
            problems.add(f"{who}: tool = {self.tool!r} must be 3 finite coordinates in m")
        if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
            problems.add(f"{who}: gravity = {self.gravity!r} must be 3 finite components in m/s^2")
        if not (_finite(self.move_time) and self.move_time > 0):
            problems.add(f"{who}: move_time = {self.move_time!r} s must be positive")
        if not (_finite(self.end_time) and self.end_time > 0):
            problems.add(f"{who}: end_time = {self.end_time!r} s must be positive")
        elif _finite(self.move_time) and self.end_time < self.move_time:
            problems.add(f"{who}: end_time = {self.end_time!r} s must not come before move_time = {self.move_time!r} s")
        problems.raise_if_any()
        object.__setattr__(self, "tool", tool)
        object.__setattr__(self, "gravity", gravity)
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "joint_laws", tuple(self.joint_laws))

    @property
    def n_joints(self) -> int:
        return len(self.links)

    @property
    def dh(self) -> DHTable:
        """The D-H table as arrays."""
        return DHTable.from_rows([link.dh for link in self.links])

    def link_masses(self) -> FloatArray:
        """Total mass of each link, kg, shape (n,)."""
        return np.array([link.mass for link in self.links])

    def inertial_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Link masses (n,) kg, centres of mass in their own frames (n, 3) m, inertias about the
        centres of mass in link-frame axes (n, 3, 3) kg m^2."""
        masses = np.array([link.inertia.mass for link in self.links])
        coms = np.array([link.inertia.center_of_mass for link in self.links])
        inertias = np.array([link.inertia.inertia for link in self.links])
        return masses, coms, inertias

    def joint_motion(self, t: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Joint variables, rates and accelerations at times ``t``.

        Returns
        -------
        q, qd, qdd
            Arrays of shape ``t.shape + (n,)`` in rad, rad/s, rad/s^2 (prismatic: m, m/s, m/s^2).
        """
        t = np.asarray(t, dtype=float)
        jets = [law.evaluate(t.ravel()) for law in self.joint_laws]
        q, qd, qdd = (np.stack([jet[k].reshape(t.shape) for jet in jets], axis=-1) for k in range(3))
        return q, qd, qdd

    def time_grid(self, n_samples: int) -> FloatArray:
        """``n_samples`` equally spaced times from 0 to ``end_time`` that include ``move_time``."""
        if n_samples < 3:
            raise ModelError(f"{self.name}: n_samples = {n_samples} must be at least 3")
        n_move = max(2, int(round((n_samples - 1) * self.move_time / self.end_time)) + 1)
        first = np.linspace(0.0, self.move_time, n_move)
        rest_n = n_samples - n_move
        if rest_n <= 0 or self.end_time == self.move_time:
            return first
        rest = np.linspace(self.move_time, self.end_time, rest_n + 1)[1:]
        return np.concatenate([first, rest])

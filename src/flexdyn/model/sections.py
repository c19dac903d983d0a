"""Beam cross-sections and their stress-recovery points.

Local axes: x along the beam, y and z in the section. A planar model bends in its x-y plane,
that is about the local z axis, so it uses ``Iz`` and the ``y`` coordinates of the points.

Stresses at a recovery point (N axial force, My, Mz bending moments, T torque, Vy, Vz shear):

    sigma = N/A + My*z/Iy - Mz*y/Iz
    tau   = c_T*T + c_Vy*Vy + c_Vz*Vz     (tangential to the section outline)
    von Mises = sqrt(sigma^2 + 3*tau^2)

The shear factors are signed along the counter-clockwise tangent of the outline, so the
torsional and transverse contributions add on one side of the section and cancel on the other.
Transverse shear uses Jourawski's formula V*Q/(I*b) at the neutral axis; torsion uses the exact
solution for circles, Bredt's formula for closed thin walls and Roark's table fit for
rectangles and open thin walls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from flexdyn.errors import ModelError


@dataclass(frozen=True, slots=True)
class StressPoint:
    """A point of a section where stresses are recovered.

    Parameters
    ----------
    label
        Short name, e.g. ``"top"``.
    y, z
        Coordinates in the section, m.
    c_T
        Tangential shear stress per unit torque, Pa/(N m).
    c_Vy, c_Vz
        Tangential shear stress per unit shear force, Pa/N.
    """

    label: str
    y: float
    z: float
    c_T: float = 0.0
    c_Vy: float = 0.0
    c_Vz: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SectionProperties:
    """Integral properties every section provides (SI).

    A: area, m^2; Iy, Iz: second moments about y and z, m^4; J: torsion constant, m^4;
    Asy, Asz: shear areas for shear along y and z, m^2.
    """

    A: float
    Iy: float
    Iz: float
    J: float
    Asy: float
    Asz: float


def _check_positive(problems: list[str], kind: str, name: str, **values: float) -> None:
    for key, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            problems.append(f"section '{name}' ({kind}): {key} = {value!r} m must be positive")


def _raise(problems: list[str]) -> None:
    if problems:
        raise ModelError(problems)


@dataclass(frozen=True, slots=True, kw_only=True)
class Section:
    """Base of every section: a name, integral properties and stress points."""

    name: str
    props: SectionProperties = field(init=False, repr=False)
    points: tuple[StressPoint, ...] = field(init=False, repr=False)

    @property
    def A(self) -> float:
        return self.props.A

    @property
    def Iy(self) -> float:
        return self.props.Iy

    @property
    def Iz(self) -> float:
        return self.props.Iz

    @property
    def J(self) -> float:
        return self.props.J

    @property
    def Asy(self) -> float:
        return self.props.Asy

    @property
    def Asz(self) -> float:
        return self.props.Asz

    def _set(self, props: SectionProperties, points: tuple[StressPoint, ...]) -> None:
        object.__setattr__(self, "props", props)
        object.__setattr__(self, "points", points)


def _ring_points(r: float, c_T: float, tau_na_per_V: float, n: int = 8) -> tuple[StressPoint, ...]:
    """Points on a circle of radius r at angles k*360/n, measured from +y towards +z."""
    pts = []
    for k in range(n):
        phi = 2.0 * math.pi * k / n
        s, c = math.sin(phi), math.cos(phi)
        # tangent (CCW in the y-z plane) is (-sin, cos): Vy shear acts along +y at the neutral axis
        pts.append(
            StressPoint(
                label=f"{round(math.degrees(phi))}deg",
                y=r * c,
                z=r * s,
                c_T=c_T,
                c_Vy=-tau_na_per_V * s,
                c_Vz=tau_na_per_V * c,
            )
        )
    return tuple(pts)


@dataclass(frozen=True, slots=True, kw_only=True)
class CircleSection(Section):
    """Solid circle (``inner_radius = 0``) or hollow circular tube, radii in m."""

    outer_radius: float
    inner_radius: float = 0.0

    def __post_init__(self) -> None:
        problems: list[str] = []
        _check_positive(problems, "circle", self.name, outer_radius=self.outer_radius)
        ri = self.inner_radius
        if not (isinstance(ri, (int, float)) and math.isfinite(ri) and ri >= 0):
            problems.append(f"section '{self.name}' (circle): inner_radius = {ri!r} m must be non-negative")
        elif not problems and ri >= self.outer_radius:
            problems.append(
                f"section '{self.name}' (circle): inner radius {ri:g} m must be below the outer radius "
                f"{self.outer_radius:g} m"
            )
        _raise(problems)
        ro = self.outer_radius
        A = math.pi * (ro**2 - ri**2)
        I = math.pi * (ro**4 - ri**4) / 4.0
        J = 2.0 * I
        # Jourawski at the neutral axis: Q = 2/3 (ro^3 - ri^3), width 2 (ro - ri)
        tau_na = (2.0 / 3.0) * (ro**3 - ri**3) / (I * 2.0 * (ro - ri))
        # Timoshenko shear coefficient of a tube (Cowper, nu = 0.3), m = ri/ro
        m = ri / ro
        nu = 0.3
        k = 6 * (1 + nu) * (1 + m**2) ** 2 / ((7 + 6 * nu) * (1 + m**2) ** 2 + (20 + 12 * nu) * m**2)
        self._set(SectionProperties(A=A, Iy=I, Iz=I, J=J, Asy=k * A, Asz=k * A), _ring_points(ro, ro / J, tau_na))


@dataclass(frozen=True, slots=True, kw_only=True)
class RectangleSection(Section):
    """Solid rectangle: ``height`` along y, ``width`` along z, m."""

    height: float
    width: float

    def __post_init__(self) -> None:
        problems: list[str] = []
        _check_positive(problems, "rectangle", self.name, height=self.height, width=self.width)
        _raise(problems)
        h, b = self.height, self.width
        A = h * b
        Iz = b * h**3 / 12.0
        Iy = h * b**3 / 12.0
        a_long, b_short = max(h, b), min(h, b)
        r = b_short / a_long
        # Roark: J = beta a b^3, tau_max = T / (alpha a b^2) at the middle of the long sides
        J = a_long * b_short**3 * (1.0 / 3.0 - 0.21 * r * (1.0 - r**4 / 12.0))
        alpha = 1.0 / (3.0 + 1.8 * r)
        tau_long = 1.0 / (alpha * a_long * b_short**2)
        tau_short = tau_long * (0.742 + 0.258 * r**2)
        tau_on_y_faces = tau_long if h <= b else tau_short  # faces y = +-h/2 have length b
        tau_on_z_faces = tau_short if h <= b else tau_long
        s = 1.5 / A  # Jourawski at the neutral axis of a rectangle
        pts = (
            StressPoint("top", h / 2, 0.0, c_T=tau_on_y_faces, c_Vz=s),
            StressPoint("bottom", -h / 2, 0.0, c_T=tau_on_y_faces, c_Vz=-s),
            StressPoint("right", 0.0, b / 2, c_T=tau_on_z_faces, c_Vy=-s),
            StressPoint("left", 0.0, -b / 2, c_T=tau_on_z_faces, c_Vy=s),
            StressPoint("corner++", h / 2, b / 2),
            StressPoint("corner+-", h / 2, -b / 2),
            StressPoint("corner-+", -h / 2, b / 2),
            StressPoint("corner--", -h / 2, -b / 2),
        )
        self._set(SectionProperties(A=A, Iy=Iy, Iz=Iz, J=J, Asy=5 / 6 * A, Asz=5 / 6 * A), pts)


@dataclass(frozen=True, slots=True, kw_only=True)
class HollowRectangleSection(Section):
    """Rectangular box: outer ``height`` (y) and ``width`` (z), wall thicknesses, m.

    ``web_thickness`` is the wall on the faces z = +-width/2 (it carries Vy), ``flange_thickness``
    the wall on the faces y = +-height/2. If only ``thickness`` is given it is used for both.
    """

    height: float
    width: float
    web_thickness: float
    flange_thickness: float

    def __post_init__(self) -> None:
        problems: list[str] = []
        _check_positive(
            problems,
            "hollow rectangle",
            self.name,
            height=self.height,
            width=self.width,
            web_thickness=self.web_thickness,
            flange_thickness=self.flange_thickness,
        )
        if not problems:
            if 2 * self.web_thickness >= self.width:
                problems.append(
                    f"section '{self.name}' (hollow rectangle): two webs of {self.web_thickness:g} m must be "
                    f"thinner than the width {self.width:g} m"
                )
            if 2 * self.flange_thickness >= self.height:
                problems.append(
                    f"section '{self.name}' (hollow rectangle): two flanges of {self.flange_thickness:g} m must "
                    f"be thinner than the height {self.height:g} m"
                )
        _raise(problems)
        h, b, tw, tf = self.height, self.width, self.web_thickness, self.flange_thickness
        hi, bi = h - 2 * tf, b - 2 * tw
        A = h * b - hi * bi
        Iz = (b * h**3 - bi * hi**3) / 12.0
        Iy = (h * b**3 - hi * bi**3) / 12.0
        # Bredt on the mid-line: Am = (h - tf)(b - tw), J = 4 Am^2 / sum(ds/t)
        hm, bm = h - tf, b - tw
        Am = hm * bm
        J = 4.0 * Am**2 / (2.0 * hm / tw + 2.0 * bm / tf)
        # Jourawski at the neutral axes: first moment of the half section
        Qz = (b * h**2 - bi * hi**2) / 8.0
        Qy = (h * b**2 - hi * bi**2) / 8.0
        s_y = Qz / (Iz * 2 * tw)  # Vy carried by the two webs
        s_z = Qy / (Iy * 2 * tf)
        # Bredt's shear flow T / (2 Am) runs round the whole wall, corners included, where the
        # biaxial bending stress peaks; the thinner wall meeting there governs.
        c_corner = 1 / (2 * Am * min(tw, tf))
        pts = (
            StressPoint("top", h / 2, 0.0, c_T=1 / (2 * Am * tf), c_Vz=s_z),
            StressPoint("bottom", -h / 2, 0.0, c_T=1 / (2 * Am * tf), c_Vz=-s_z),
            StressPoint("right", 0.0, b / 2, c_T=1 / (2 * Am * tw), c_Vy=-s_y),
            StressPoint("left", 0.0, -b / 2, c_T=1 / (2 * Am * tw), c_Vy=s_y),
            StressPoint("corner++", h / 2, b / 2, c_T=c_corner),
            StressPoint("corner+-", h / 2, -b / 2, c_T=c_corner),
            StressPoint("corner-+", -h / 2, b / 2, c_T=c_corner),
            StressPoint("corner--", -h / 2, -b / 2, c_T=c_corner),
        )
        Asy = 2 * h * tw
        Asz = 2 * b * tf
        self._set(SectionProperties(A=A, Iy=Iy, Iz=Iz, J=J, Asy=Asy, Asz=Asz), pts)


@dataclass(frozen=True, slots=True, kw_only=True)
class ISection(Section):
    """Doubly symmetric I-section: ``height`` along y, flange ``width`` along z, thicknesses, m."""

    height: float
    width: float
    web_thickness: float
    flange_thickness: float

    def __post_init__(self) -> None:
        problems: list[str] = []
        _check_positive(
            problems,
            "I-section",
            self.name,
            height=self.height,
            width=self.width,
            web_thickness=self.web_thickness,
            flange_thickness=self.flange_thickness,
        )
        if not problems:
            if 2 * self.flange_thickness >= self.height:
                problems.append(
                    f"section '{self.name}' (I-section): two flanges of {self.flange_thickness:g} m must be "
                    f"thinner than the height {self.height:g} m"
                )
            if self.web_thickness >= self.width:
                problems.append(
                    f"section '{self.name}' (I-section): web thickness {self.web_thickness:g} m must be below "
                    f"the flange width {self.width:g} m"
                )
        _raise(problems)
        h, b, tw, tf = self.height, self.width, self.web_thickness, self.flange_thickness
        hw = h - 2 * tf
        A = 2 * b * tf + hw * tw
        Iz = (b * h**3 - (b - tw) * hw**3) / 12.0
        Iy = (2 * tf * b**3 + hw * tw**3) / 12.0
        J = (2 * b * tf**3 + (h - tf) * tw**3) / 3.0
        Qz = b * tf * (h - tf) / 2 + tw * hw**2 / 8
        s_web = Qz / (Iz * tw)
        s_flange = (tf * b**2 / 8) / (Iy * tf) * 2  # Vz shared by the two flanges
        pts = (
            StressPoint("flange tip ++", h / 2, b / 2),
            StressPoint("flange tip +-", h / 2, -b / 2),
            StressPoint("flange tip -+", -h / 2, b / 2),
            StressPoint("flange tip --", -h / 2, -b / 2),
            StressPoint("top flange centre", h / 2, 0.0, c_T=tf / J, c_Vz=s_flange / 2),
            StressPoint("bottom flange centre", -h / 2, 0.0, c_T=tf / J, c_Vz=-s_flange / 2),
            StressPoint("web centre", 0.0, 0.0, c_T=tw / J, c_Vy=s_web),
        )
        self._set(
            SectionProperties(A=A, Iy=Iy, Iz=Iz, J=J, Asy=h * tw, Asz=5 / 6 * 2 * b * tf),
            pts,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class GenericSection(Section):
    """A section given by its properties (SI): A, Iy, Iz, J and optional shear areas (m^2).

    Stress recovery needs the extreme fibre distances ``c_y`` and ``c_z`` (m); without them the
    section has no stress points and stress recovery reports that. ``torsion_modulus`` (m^3)
    gives tau = T / Wt; without it torsional shear is estimated as T*c/J with c = max(c_y, c_z).
    """

    A: float
    Iy: float
    Iz: float
    J: float
    shear_area_y: float | None = None
    shear_area_z: float | None = None
    c_y: float | None = None
    c_z: float | None = None
    torsion_modulus: float | None = None

    def __post_init__(self) -> None:
        problems: list[str] = []
        units = {"A": "m^2", "Iy": "m^4", "Iz": "m^4", "J": "m^4", "shear_area_y": "m^2", "shear_area_z": "m^2",
                 "c_y": "m", "c_z": "m", "torsion_modulus": "m^3"}
        for key, unit in units.items():
            value = getattr(self, key)
            if value is None and key not in ("A", "Iy", "Iz", "J"):
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                problems.append(f"section '{self.name}' (generic): {key} = {value!r} {unit} must be positive")
        _raise(problems)
        asy = self.shear_area_y if self.shear_area_y is not None else 5 / 6 * self.A
        asz = self.shear_area_z if self.shear_area_z is not None else 5 / 6 * self.A
        pts: tuple[StressPoint, ...] = ()
        if self.c_y is not None and self.c_z is not None:
            c = max(self.c_y, self.c_z)
            cT = 1 / self.torsion_modulus if self.torsion_modulus else c / self.J
            pts = (
                StressPoint("+y", self.c_y, 0.0, c_T=cT, c_Vz=1.5 / self.A),
                StressPoint("-y", -self.c_y, 0.0, c_T=cT, c_Vz=-1.5 / self.A),
                StressPoint("+z", 0.0, self.c_z, c_T=cT, c_Vy=-1.5 / self.A),
                StressPoint("-z", 0.0, -self.c_z, c_T=cT, c_Vy=1.5 / self.A),
            )
        props = SectionProperties(A=self.A, Iy=self.Iy, Iz=self.Iz, J=self.J, Asy=asy, Asz=asz)
        object.__setattr__(self, "props", props)
        object.__setattr__(self, "points", pts)

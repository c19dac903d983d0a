"""Stresses at a section's recovery points from section forces.

At each `flexdyn.model.sections.StressPoint` (coordinates ``y, z`` in the section):

    sigma = N/A + My z / Iy - Mz y / Iz
    tau   = c_T T + c_Vy Vy + c_Vz Vz          (tangential to the outline)
    von Mises = sqrt(sigma^2 + 3 tau^2)

Planar models give ``[N V M]``: ``V`` is ``Vy`` and ``M`` is ``Mz`` (bending in the x-y plane);
spatial models give ``[N Vy Vz T My Mz]`` (the order of `flexdyn.fem.frame3d.end_forces`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError
from flexdyn.model.sections import Section

FloatArray = NDArray[np.float64]

__all__ = ["SectionStress", "section_stresses", "spatial_forces"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SectionStress:
    """Stresses at the recovery points, Pa.

    ``sigma``, ``tau`` and ``von_mises`` have shape ``(..., n_points)`` where ``...`` is the shape
    of the force array without its last axis; ``max_von_mises`` is ``(...)`` and
    ``critical_point`` the index of the point where it occurs.
    """

    labels: tuple[str, ...]
    sigma: FloatArray
    tau: FloatArray
    von_mises: FloatArray
    max_von_mises: FloatArray
    critical_point: NDArray[np.int64]


def spatial_forces(forces: ArrayLike) -> FloatArray:
    """Promote planar ``[N V M]`` (..., 3) to spatial ``[N Vy Vz T My Mz]`` (..., 6)."""
    f = np.asarray(forces, dtype=float)
    if f.shape[-1] == 6:
        return f
    if f.shape[-1] != 3:
        raise ValueError(f"section forces must end in 3 ([N V M]) or 6 ([N Vy Vz T My Mz]) values, got {f.shape}")
    out = np.zeros(f.shape[:-1] + (6,))
    out[..., 0] = f[..., 0]
    out[..., 1] = f[..., 1]
    out[..., 5] = f[..., 2]
    return out


def section_stresses(section: Section, forces: ArrayLike) -> SectionStress:
    """Normal, shear and von Mises stress at every recovery point of ``section``.

    Parameters
    ----------
    section
        The cross-section (its properties and `StressPoint` s).
    forces
        Section forces in N and N m: (..., 3) planar ``[N V M]`` or (..., 6) spatial
        ``[N Vy Vz T My Mz]``.

    Raises
    ------
    ModelError
        If the section has no stress points (a generic section without ``c_y``/``c_z``).
    """
    if not section.points:
        raise ModelError(
            f"section '{section.name}': no stress-recovery points; a generic section needs c_y and c_z (m)"
        )
    f = spatial_forces(forces)
    y = np.array([p.y for p in section.points])
    z = np.array([p.z for p in section.points])
    cT = np.array([p.c_T for p in section.points])
    cVy = np.array([p.c_Vy for p in section.points])
    cVz = np.array([p.c_Vz for p in section.points])
    N, Vy, Vz, T, My, Mz = (f[..., i, None] for i in range(6))
    sigma = N / section.A + My * z / section.Iy - Mz * y / section.Iz
    tau = cT * T + cVy * Vy + cVz * Vz
    vm = np.sqrt(sigma**2 + 3.0 * tau**2)
    crit = np.argmax(vm, axis=-1)
    return SectionStress(
        labels=tuple(p.label for p in section.points),
        sigma=sigma,
        tau=tau,
        von_mises=vm,
        max_von_mises=np.max(vm, axis=-1),
        critical_point=crit.astype(np.int64),
    )

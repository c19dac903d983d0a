"""Stress recovery along beams: section forces, then normal, shear and von Mises stress.

Section forces come from each element's strains at its midpoint (where the one-point element
is most accurate), and are interpolated linearly in arc length between midpoints (extrapolated
over the half elements at the beam ends). Stresses at a section's `StressPoint`s follow the
formulas of `flexdyn.model.sections`:

    sigma = N/A + My z/Iy - Mz y/Iz,   tau = c_T T + c_Vy Vy + c_Vz Vz,
    von Mises = sqrt(sigma^2 + 3 tau^2)

In 2D, ``Mz = M`` and ``Vy = V``; the other components are zero.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError
from flexdyn.model.sections import Section

FloatArray = NDArray[np.float64]


def interpolate_along(values: FloatArray, length: float, s: float) -> FloatArray:
    """Interpolate element-midpoint values (n_t, n_el, k) of a beam of ``length`` (m) at arc length ``s``.

    Returns (n_t, k). Linear between midpoints; linear extrapolation from the two nearest
    midpoints at the ends (one element: the constant value).
    """
    n_el = values.shape[1]
    if n_el == 1:
        return values[:, 0, :]
    h = length / n_el
    xm = (np.arange(n_el) + 0.5) * h
    i = int(np.clip(np.searchsorted(xm, s) - 1, 0, n_el - 2))
    w = (s - xm[i]) / h
    return (1.0 - w) * values[:, i, :] + w * values[:, i + 1, :]


def section_stresses(section: Section, forces: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Normal, shear and von Mises stress (Pa) at every stress point of ``section``.

    Parameters
    ----------
    forces
        (n, 3) planar [N, V, M] (N, N, N m) or (n, 6) spatial [N, Vy, Vz, T, My, Mz].

    Returns
    -------
    sigma, tau, von_mises : (n, n_points) each, Pa.
    """
    if not section.points:
        raise ModelError(
            f"section '{section.name}': has no stress points (a generic section needs c_y and c_z) - cannot recover stresses"
        )
    F = np.atleast_2d(np.asarray(forces, dtype=float))
    if F.shape[1] == 3:
        N, Vy, Mz = F[:, 0], F[:, 1], F[:, 2]
        Vz = T = My = np.zeros_like(N)
    elif F.shape[1] == 6:
        N, Vy, Vz, T, My, Mz = (F[:, k] for k in range(6))
    else:
        raise ValueError(f"section forces must have 3 (2D) or 6 (3D) columns, got {F.shape[1]}")
    pts = section.points
    y = np.array([p.y for p in pts])
    z = np.array([p.z for p in pts])
    cT = np.array([p.c_T for p in pts])
    cVy = np.array([p.c_Vy for p in pts])
    cVz = np.array([p.c_Vz for p in pts])
    sigma = N[:, None] / section.A + My[:, None] * z[None, :] / section.Iy - Mz[:, None] * y[None, :] / section.Iz
    tau = T[:, None] * cT[None, :] + Vy[:, None] * cVy[None, :] + Vz[:, None] * cVz[None, :]
    vm = np.sqrt(sigma**2 + 3.0 * tau**2)
    return sigma, tau, vm


def max_von_mises(section: Section, forces: FloatArray) -> FloatArray:
    """Maximum von Mises stress over the section's stress points, (n,) Pa."""
    return section_stresses(section, forces)[2].max(axis=1)

"""Section forces of the KED beam elements from the elastic displacements (stress recovery).

The members move rigidly in KED's frozen structures, so an element keeps its length along the
motion and one local stiffness serves every instant (`flexdyn.fem.frame2d.end_forces_from_stiffness`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexdyn.fem.frame2d import end_forces_from_stiffness, local_stiffness
from flexdyn.ked.structure import InstantaneousStructure

FloatArray = NDArray[np.float64]

__all__ = ["element_section_forces"]


def element_section_forces(structure: InstantaneousStructure, q: FloatArray, z: FloatArray) -> FloatArray:
    """Section forces ``[N1 V1 M1 N2 V2 M2]`` of every element, (n_t, n_el, 6), for rigid
    configurations ``q`` (n_t, 3 n_bodies) and elastic displacements ``z`` (n_t, n_dof)."""
    s = structure
    n_t = len(q)
    n_el = len(s.el_nodes)
    if n_el == 0:
        return np.zeros((n_t, 0, 6))
    xy = s.positions_along(q, s.node_body, s.node_local)  # (n_t, n_nodes, 2)
    xy1, xy2 = xy[:, s.el_nodes[:, 0]], xy[:, s.el_nodes[:, 1]]
    u = z[:, s._el_dofs]  # (n_t, n_el, 6)
    # the members move rigidly, so every element keeps its length: one stiffness for all instants
    d = xy2 - xy1
    length = np.linalg.norm(d, axis=2)
    k_local = local_stiffness(s.el_E, s.el_A, s.el_I, length[0], phi=s.el_phi)
    return end_forces_from_stiffness(k_local, d[..., 0] / length, d[..., 1] / length, u)

"""A KED run that starts from a given elastic state, and the state a run ends in (issue 12).

The file is the initial-state CSV of `flexdyn.model.state_file` (``part,node,ux,uy,rz,vx,vy,wz``;
docs/model-format.md) on KED's mesh of the mechanism: a flexible member is a part whose nodes
are its finite-element nodes in KED's order (each segment's end points where they first appear,
then the inner nodes from the segment's start: `mesh_parts`), every other body a part with one
node at its centre of mass. ``ux, uy, rz`` are the elastic displacement from the rigid pose at
the run's start (global axes), ``vx, vy, wz`` the elastic velocity (relative to the rigid motion).
`write_ked_state` writes a run's last instant in this form, so a run whose case starts where
another ended continues it.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError
from flexdyn.ked.structure import InstantaneousStructure
from flexdyn.model.state_file import PartState, read_part_states, write_state_csv

FloatArray = NDArray[np.float64]

__all__ = ["mesh_parts", "read_ked_state", "write_ked_state", "JOINT_TOL"]

#: a written state satisfies the joints to round-off; 1e-6 of its size admits hand rounding
JOINT_TOL = 1e-6


def mesh_parts(structure: InstantaneousStructure) -> dict[str, NDArray[np.int64]]:
    """Part name -> first DOF of each of its nodes in KED's coordinates."""
    bodies = structure.mechanism.bodies
    parts = {bodies[i].name: np.asarray(structure.node_dof)[np.asarray(nodes, dtype=np.int64)]
             for i, nodes in structure._member_nodes.items()}
    parts.update({bodies[int(b)].name: np.array([int(d)]) for b, d in zip(structure.rigid_body, structure.rigid_dof)})
    return parts


def read_ked_state(path: str | os.PathLike[str], structure: InstantaneousStructure, T: FloatArray,
                   to_frame: Callable[[FloatArray], FloatArray]) -> tuple[FloatArray, FloatArray]:
    """Elastic displacements and velocities (n_dof,) from the file, turned by ``to_frame`` from
    global axes into the integrator's coordinates, and checked against the joints there: both
    must lie in the range of the start's constraint basis ``T`` (orthonormal columns, the same
    coordinates) within `JOINT_TOL` of their size."""
    parts = mesh_parts(structure)
    states = read_part_states(path, {name: len(d) for name, d in parts.items()}, structure.mechanism.name)
    z = np.zeros(structure.n_dof)
    v = np.zeros(structure.n_dof)
    for name, dofs in parts.items():
        for i, d in enumerate(dofs):
            z[d: d + 3] = states[name].displacement[i]
            v[d: d + 3] = states[name].velocity[i]
    z, v = to_frame(z), to_frame(v)
    for what, x in (("displacements", z), ("velocities", v)):
        off = x - T @ (T.T @ x)
        size = float(np.max(np.abs(x))) if x.size else 0.0
        if float(np.max(np.abs(off), initial=0.0)) > JOINT_TOL * max(size, 1e-300) and size > 0:
            worst = int(np.argmax(np.abs(off)))
            part = next(n for n, dofs in parts.items() if any(d <= worst < d + 3 for d in dofs))
            raise ModelError(f"initial state file: the {what} do not satisfy the joints and supports at the start "
                             f"(part '{part}': {float(off[worst]):.3g} off, more than {JOINT_TOL:g} of the largest "
                             f"{size:.3g}); start from a state a run wrote, or one that moves the pins together",
                             str(path))
    return z, v


def ked_part_states(structure: InstantaneousStructure, z: FloatArray, zdot: FloatArray) -> dict[str, PartState]:
    """The elastic state ``z``, ``zdot`` (n_dof,) (global axes) per part of the KED mesh."""
    out: dict[str, PartState] = {}
    for name, dofs in mesh_parts(structure).items():
        idx = np.asarray(dofs)[:, None] + np.arange(3)[None, :]
        out[name] = PartState(np.asarray(z)[idx].copy(), np.asarray(zdot)[idx].copy())
    return out


def write_ked_state(path: str | os.PathLike[str], structure: InstantaneousStructure, z: FloatArray, zdot: FloatArray
                    ) -> Path:
    """Write the elastic state ``z``, ``zdot`` (n_dof,) (global axes, e.g. a run's last
    instant ``run.z[-1]``, ``run.zdot[-1]``) as an initial-state file."""
    return write_state_csv(path, ked_part_states(structure, z, zdot))

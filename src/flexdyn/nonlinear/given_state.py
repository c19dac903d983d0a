"""Start a planar nonlinear run from a given elastic state, and write a run's state for the next.

The file format (nodal displacements and velocities per beam and rigid body) is read and checked
by `flexdyn.model.state_file`; here it becomes the `System2D` start configuration and velocity,
checked against the supports (a clamped DOF cannot move) and the joints (positions must close).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.state_file import PartState, read_state_csv, write_state_csv

FloatArray = NDArray[np.float64]

# a state a run wrote closes its joints to Newton's tolerance (1e-8 of the longest beam by
# default); 1e-6 of it admits rounding in hand-made files yet catches a mistaken row
CLOSURE_TOL = 1e-6
# supports are imposed exactly in every run, so a written state has 0 there up to float rounding
SUPPORT_TOL = 1e-9
_NAMES = ("ux", "uy", "rz")
_RATE_NAMES = ("vx", "vy", "wz")


def _part_nodes(system: Any) -> dict[str, Any]:
    nodes: dict[str, Any] = {name: idx for name, idx in system.beam_nodes.items()}
    nodes.update({name: np.array([k]) for name, k in system.body_node.items()})
    return nodes


def reference_configuration(system: Any) -> FloatArray:
    """The model's reference configuration (n_tan,) of ``system`` (as built, before any start)."""
    from flexdyn.nonlinear.system2d import System2D

    return np.asarray(System2D(system.model).initial_state()[0], dtype=float)


def apply_state_file(system: Any, path: str | os.PathLike[str], t: float = 0.0) -> None:
    """Make the file's state the start of ``system`` (a `System2D`): sets its start configuration
    and ``initial_velocity`` (the joints' closure is checked at time ``t``, the run's start).

    Raises
    ------
    ModelError
        For a bad file (see `read_state_csv`), a moving support, or joints that do not close.
    """
    src = str(path)
    states = read_state_csv(path, system.model)
    q = reference_configuration(system)
    v = np.zeros(system.n_tan)
    label: dict[int, str] = {}
    for name, nodes in _part_nodes(system).items():
        st = states[name]
        for i, n in enumerate(nodes):
            q[3 * n: 3 * n + 3] += st.displacement[i]
            v[3 * n: 3 * n + 3] = st.velocity[i]
            label.update({3 * n + k: f"part '{name}' node {i}" for k in range(3)})
    pc = ProblemCollector(src)
    q_ref = reference_configuration(system)
    for dof in system.fixed_dofs:
        k = int(dof) % 3
        du = q[dof] - q_ref[dof]
        if abs(du) > SUPPORT_TOL * system.dof_scale[dof] or abs(v[dof]) > SUPPORT_TOL * system.dof_scale[dof]:
            pc.add(f"{label[int(dof)]}: {_NAMES[k]} = {du:.6g}, {_RATE_NAMES[k]} = {v[dof]:.6g} on a supported "
                   f"DOF; a support holds it at 0 (tolerance {SUPPORT_TOL:g} of its scale)")
    pc.raise_if_any()
    if system.n_con:
        g = system.constraint_values(q, t)
        scale = float(np.max(system.dof_scale))
        worst = int(np.argmax(np.abs(g)))
        if abs(g[worst]) > CLOSURE_TOL * scale:
            raise ModelError(f"the given positions do not close {system.describe_constraint(worst)}: residual "
                             f"{g[worst]:.6g} (m or rad) exceeds {CLOSURE_TOL:g} of the longest beam "
                             f"({scale:.4g} m); start from a state a run wrote, or one satisfying the joints", src)
    system.node_X0 = np.column_stack((q[0::3], q[1::3]))
    system.node_theta0 = q[2::3].copy()
    system.initial_velocity = v


def part_states(system: Any, q: FloatArray, v: FloatArray) -> dict[str, PartState]:
    """The displacements from the reference and the velocities of every part at state ``(q, v)``."""
    du = np.asarray(q, dtype=float) - reference_configuration(system)
    vv = np.asarray(v, dtype=float)
    return {name: PartState(du.reshape(-1, 3)[nodes].copy(), vv.reshape(-1, 3)[nodes].copy())
            for name, nodes in _part_nodes(system).items()}


def write_final_state(path: str | os.PathLike[str], system: Any, trajectory: Any) -> Path:
    """Write the last state of ``trajectory`` (from `simulate_trajectory`) as a state file."""
    return write_state_csv(path, part_states(system, trajectory.q[-1], trajectory.v[-1]))


__all__ = ["apply_state_file", "part_states", "write_final_state", "reference_configuration"]

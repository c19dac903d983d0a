"""Start a 3D nonlinear run from a given elastic state, and write a run's state for the next.

The file (`flexdyn.model.state_file`, 3D columns) gives each node's displacement ``u`` and
rotation vector ``r`` from the reference configuration and its velocity ``v`` and angular
velocity ``w``, global axes. On a `System3D` node (position ``x``, rotation ``R``, velocity
coordinates ``[xdot, W]`` with ``W`` in the node's frame) that is ``x = x_ref + u``,
``R = exp(hat(r)) R_ref``, ``xdot = v``, ``W = R^T w``. The positions must close the joints,
sliders and distances (as for planar files, 1e-6 of the longest beam), and the velocities their
rates (`flexdyn.nonlinear.given_state.check_velocity_closure`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError
from flexdyn.model.state_file import PartState, read_state_csv, write_state_csv
from flexdyn.nonlinear.given_state import CLOSURE_TOL, check_velocity_closure
from flexdyn.nonlinear.spatial.rotations import exp_so3, log_so3
from flexdyn.nonlinear.spatial.system3d import Configuration, System3D

FloatArray = NDArray[np.float64]

__all__ = ["state_from_file", "part_states_3d", "write_final_state_3d"]


def _part_nodes(system: System3D) -> dict[str, Any]:
    nodes: dict[str, Any] = dict(system.beam_nodes)
    nodes.update({name: np.array([k]) for name, k in system.body_node.items()})
    return nodes


def state_from_file(system: System3D, path: str | os.PathLike[str], t0: float = 0.0) -> tuple[Configuration, FloatArray]:
    """The start ``(q0, v0)`` of ``system`` that the state file at ``path`` gives.

    Raises
    ------
    ModelError
        For a bad file (see `read_state_csv`) or positions that do not close the joints at ``t0``.
    """
    states = read_state_csv(path, system.model)
    x = system.x0.copy()
    R = system.R0.copy()
    w = np.zeros((system.n_nodes, 3))
    xdot = np.zeros((system.n_nodes, 3))
    for name, nodes in _part_nodes(system).items():
        st = states[name]
        x[nodes] += st.displacement[:, :3]
        R[nodes] = exp_so3(st.displacement[:, 3:]) @ system.R0[nodes]
        xdot[nodes], w[nodes] = st.velocity[:, :3], st.velocity[:, 3:]
    q = Configuration(x, R)
    W = np.einsum("nji,nj->ni", R, w)  # R^T w: body-frame angular velocity
    v = np.concatenate((xdot, W), axis=1).ravel()
    if system.n_con:
        g = system.constraints(q, t0)[0]
        worst = int(np.argmax(np.abs(g)))
        if abs(g[worst]) > CLOSURE_TOL * system.length_scale:
            raise ModelError(f"the given positions do not close {system.describe_constraint(worst)}: residual "
                             f"{g[worst]:.6g} (m or rad) exceeds {CLOSURE_TOL:g} of the longest beam "
                             f"({system.length_scale:.4g} m); start from a state a run wrote, or one satisfying "
                             "the joints", str(path))
        # the rate rows by a central difference along the motion on the rotation group
        delta = 1e-6
        rate = (system.constraints(system.integrate(q, delta * v), t0 + delta)[0]
                - system.constraints(system.integrate(q, -delta * v), t0 - delta)[0]) / (2 * delta)
        check_velocity_closure(rate, xdot, w, system.length_scale, system.describe_constraint, str(path))
    return q, v


def part_states_3d(system: System3D, q: Configuration, v: FloatArray) -> dict[str, PartState]:
    """Displacements and rotation vectors from the reference, velocities (global axes) of every part."""
    u = q.x - system.x0
    r = log_so3(q.R @ np.swapaxes(system.R0, -1, -2))
    vv = np.asarray(v, dtype=float).reshape(-1, 6)
    w = np.einsum("nij,nj->ni", q.R, vv[:, 3:])  # R W: global angular velocity
    disp = np.concatenate((u, r), axis=1)
    vel = np.concatenate((vv[:, :3], w), axis=1)
    return {name: PartState(disp[nodes].copy(), vel[nodes].copy()) for name, nodes in _part_nodes(system).items()}


def write_final_state_3d(path: str | os.PathLike[str], system: System3D, trajectory: Any) -> Path:
    """Write the last state of ``trajectory`` (from `simulate_trajectory`) as a 3D state file."""
    return write_state_csv(path, part_states_3d(system, trajectory.q[-1], trajectory.v[-1]))

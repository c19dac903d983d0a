"""Start a planar nonlinear run from a given elastic state, and write a run's state for the next.

The file format (nodal displacements and velocities per beam and rigid body) is read and checked
by `flexdyn.model.state_file`; here it becomes the `System2D` start configuration and velocity,
checked against the supports (a clamped DOF cannot move) and the joints (positions must close).
"""

from __future__ import annotations

import os
from pathlib import Path
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.model.state_file import PartState, read_state_csv, write_state_csv

FloatArray = NDArray[np.float64]

# a state a run wrote closes its joints to Newton's tolerance (1e-8 of the longest beam by
# default); 1e-6 of it admits rounding in hand-made files yet catches a mistaken row
CLOSURE_TOL = 1e-6
# a run's velocities meet the joints' rate rows only to the index-3 scheme's accuracy: measured
# (elastic slider-crank, worst instant of the run) 7.4e-6 / 1.0e-6 / 1.5e-7 of the speed scale at
# h omega = 0.015 / 0.0037 / 0.00093, order 1.4 in h; at the engine's limit of 0.1 rad per step
# that extrapolates to 1e-4 (order 1.4) to 3.3e-4 (order 2). 1e-3 admits every written state and
# still refuses a velocity that breaks a joint by 0.1 % of the motion's speed (the first step
# would snap it back through an impulse in the joint forces)
VELOCITY_CLOSURE_TOL = 1e-3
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


def apply_state_file(system: Any, path: str | os.PathLike[str], t: float = 0.0,
                     base_velocity: FloatArray | None = None) -> None:
    """Make the file's state the start of ``system`` (a `System2D`): sets its start configuration
    and ``initial_velocity``, the file's velocities added to ``base_velocity`` (n_tan,; a
    mechanism's rigid motion; default at rest). The joints' closure is checked at time ``t``, the
    run's start, for the positions and for the total velocity.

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
    if base_velocity is not None:
        v = v + np.asarray(base_velocity, dtype=float)
    if system.n_con:
        _check_velocity_closure(system, q, v, t, src)
    system.node_X0 = np.column_stack((q[0::3], q[1::3]))
    system.node_theta0 = q[2::3].copy()
    system.initial_velocity = v


def _check_velocity_closure(system: Any, q: FloatArray, v: FloatArray, t: float, src: str) -> None:
    # the rate rows by a central difference along the motion (exact for the linear part)
    delta = 1e-6
    rate = (system.constraint_values(q + delta * v, t + delta) - system.constraint_values(q - delta * v, t - delta)) / (2 * delta)
    nodal = v.reshape(-1, 3)
    check_velocity_closure(rate, nodal[:, :2], nodal[:, 2], float(np.max(system.dof_scale)),
                           system.describe_constraint, src)


def check_velocity_closure(rate: FloatArray, velocity: FloatArray, spin: FloatArray, length: float,
                           describe: Callable[[int], str], src: str) -> None:
    """Refuse a start whose joints' rate rows ``d/dt g(q(t), t) = G v + g_t`` (``rate``, m/s or
    rad/s) exceed `VELOCITY_CLOSURE_TOL` of the motion's speed scale: the largest nodal
    ``velocity`` component (m/s) plus ``length`` (m) times the largest ``spin`` (rad/s)."""
    speed = float(np.max(np.abs(velocity), initial=0.0) + length * np.max(np.abs(spin), initial=0.0))
    worst = int(np.argmax(np.abs(rate)))
    # the central difference's round-off, ~eps |g| / delta ~ 1e-10 of the length per second,
    # is what a start at rest shows: 100x that is accepted whatever the speed
    if abs(rate[worst]) > VELOCITY_CLOSURE_TOL * speed + 1e-8 * length:
        raise ModelError(f"the given velocities break {describe(worst)}: its rate is {rate[worst]:.6g} (m/s or "
                         f"rad/s), above {VELOCITY_CLOSURE_TOL:g} of the motion's speed scale {speed:.4g} m/s "
                         f"(translations plus the longest beam, {length:.4g} m, times the rotation rates); start "
                         "from a state a run wrote, or velocities that move with the joints", src)


def part_states(system: Any, q: FloatArray, v: FloatArray) -> dict[str, PartState]:
    """The displacements from the reference and the velocities of every part at state ``(q, v)``."""
    du = np.asarray(q, dtype=float) - reference_configuration(system)
    vv = np.asarray(v, dtype=float)
    return {name: PartState(du.reshape(-1, 3)[nodes].copy(), vv.reshape(-1, 3)[nodes].copy())
            for name, nodes in _part_nodes(system).items()}


def write_final_state(path: str | os.PathLike[str], system: Any, trajectory: Any) -> Path:
    """Write the last state of ``trajectory`` (from `simulate_trajectory`) as a state file."""
    return write_state_csv(path, part_states(system, trajectory.q[-1], trajectory.v[-1]))


__all__ = ["apply_state_file", "check_velocity_closure", "part_states", "write_final_state", "reference_configuration"]

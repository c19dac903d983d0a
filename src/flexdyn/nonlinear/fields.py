"""The deformed mesh of a nonlinear run (`flexdyn.results.FieldHistory`), 2D and 3D engines.

Nodes: every beam node (the finite-element nodes), then one node per rigid body (its reference
point), per anchor that is not a plain beam end (points on rigid bodies, points offset from a
beam), and per ground point of a cylinder. Cells: the beam elements, the cylinders (distance
constraints and oil springs, pin to pin) and rigid edges from a body's node (or a beam end) to
each of its anchors.

The reference pose is the undeformed model. Split of the motion:

* generic (`system_fields`): each beam's rigid motion is that of the tangent frame at its first
  node (the floating frame of a beam clamped at its start: a cantilever, a link of a serial arm,
  a hub-driven beam), the rest is elastic; rigid bodies and their anchors move rigidly (no
  elastic part);
* given a ``rigid_motion`` (a mechanism: `flexdyn.nonlinear.method`): the rigid-body motion of
  the body carrying each node, from the rigid kinematics, so that ``elastic`` is the deviation
  from the rigid path, as in the ``deviation:`` signals.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.results import FieldHistory, decimation

FloatArray = NDArray[np.float64]

__all__ = ["system_fields", "RigidMotion"]

#: rigid motion of a body of the model: (body name, or None for the ground; reference positions
#: (k, dim) m) -> (positions (n_s, k, dim) m on the stored instants, turn since the reference
#: (n_s,) rad in the plane, or None in space)
RigidMotion = Callable[[str | None, FloatArray], tuple[FloatArray, FloatArray | None]]


def _fresh(model: Any) -> Any:
    """A new system of ``model`` (its initial state is the undeformed reference pose, whatever a
    static start did to the system that ran)."""
    if model.dim == 2:
        from flexdyn.nonlinear.system2d import System2D

        return System2D(model)
    from flexdyn.nonlinear.spatial.system3d import System3D

    return System3D(model)


def _node_states(system: Any, qs: Any, dim: int) -> tuple[FloatArray, FloatArray]:
    """Positions (n_t, n_nodes, dim) and rotations (2D: angles (n_t, n_nodes); 3D: matrices
    (n_t, n_nodes, 3, 3)) of every node."""
    if dim == 2:
        q = np.asarray(qs, dtype=float)
        n = q.shape[1] // 3
        return np.stack([q[:, 0::3], q[:, 1::3]], axis=2)[:, :n], q[:, 2::3]
    return np.array([c.x for c in qs]), np.array([c.R for c in qs])


def _anchors(model: Any) -> list[tuple[Any, str, str]]:
    """Every anchor of the model with what uses it: (anchor, kind, name)."""
    out: list[tuple[Any, str, str]] = []
    for j in model.joints:
        out += [(a, "joint", j.name) for a in (j.a, j.b) if a is not None]
    for group in (model.distances, getattr(model, "cylinders", ())):
        for c in group:
            out += [(a, "cylinder", c.name) for a in (c.a, c.b) if a is not None]
    out += [(o.at, "output", o.name) for o in model.outputs]
    out += [(m.at, "mass", m.name) for m in model.point_masses]
    out += [(f.at, "load", f.name) for f in model.loads]
    return out


def _key(anchor: Any) -> tuple[str, str | None, tuple[float, ...]]:
    return (anchor.body, anchor.end, tuple(float(v) for v in anchor.offset) if anchor.offset else ())


def _rotvec(R: FloatArray) -> FloatArray:
    """Rotation vectors of rotation matrices (..., 3, 3): the spatial engine's `log_so3` (its
    matrices are orthonormal to round-off; scipy's `Rotation.from_matrix` re-orthonormalised
    them at 5x the cost)."""
    from flexdyn.nonlinear.spatial.rotations import log_so3

    return log_so3(R)


def system_fields(
    model: Any,
    system: Any,
    qs: Any,
    time: FloatArray,
    section_forces: FloatArray,
    von_mises: FloatArray,
    *,
    cylinder_forces: dict[str, FloatArray] | None = None,
    rigid_motion: RigidMotion | None = None,
    every: int = 1,
) -> FieldHistory:
    """The mesh fields of a nonlinear trajectory (configurations ``qs`` at ``time``).

    ``section_forces`` (n_t, n_el, k) at the element midpoints (2D ``[N, V, M]``, 3D
    ``[N, Vy, Vz, T, My, Mz]``), ``von_mises`` (n_t, n_el) Pa (NaN without a section),
    ``cylinder_forces`` the axial force (N, tension positive) per cylinder name (NaN if absent)."""
    dim = model.dim
    keep = decimation(len(time), every)
    qk = np.asarray(qs)[keep] if dim == 2 else [qs[i] for i in keep]
    ref_system = _fresh(model)
    q_ref = ref_system.initial_state()[0]
    x_all, rot_all = _node_states(system, qk, dim)
    x_ref, rot_ref = _node_states(ref_system, [q_ref] if dim == 3 else q_ref[None], dim)
    x_ref, rot_ref = x_ref[0], rot_ref[0]
    beam_nodes = [system.beam_nodes[b.name] for b in model.beams]
    n_fe = int(sum(len(n) for n in beam_nodes))
    names: list[str] = []
    for b, nodes in zip(model.beams, beam_nodes):
        names += [f"{b.name}#{k}" for k in range(len(nodes))]
    n_s = len(keep)
    # rigid (chord-frame) motion of each beam's nodes, elastic rest
    rigid_fe = np.zeros((n_s, n_fe, dim))
    rot_fe = np.zeros((n_s, n_fe, 1 if dim == 2 else 3))
    for nodes in beam_nodes:
        X = x_ref[nodes] - x_ref[nodes[0]]
        if dim == 2:
            phi = rot_all[:, nodes[0]] - rot_ref[nodes[0]]
            cs, sn = np.cos(phi), np.sin(phi)
            turned = np.stack([cs[:, None] * X[:, 0] - sn[:, None] * X[:, 1], sn[:, None] * X[:, 0] + cs[:, None] * X[:, 1]], axis=2)
            rot_fe[:, nodes, 0] = rot_all[:, nodes] - rot_ref[nodes] - phi[:, None]
        else:
            Q = rot_all[:, nodes[0]] @ rot_ref[nodes[0]].T  # the first node's frame turn
            turned = X @ np.swapaxes(Q, 1, 2)  # (t, n, i) = Q[t] X[n]
            # Q^T R R_ref^T per node (stacked matmuls: the 3-operand einsum took seconds)
            R_el = np.swapaxes(Q, 1, 2)[:, None] @ rot_all[:, nodes] @ np.swapaxes(rot_ref[nodes], 1, 2)[None]
            rot_fe[:, nodes, :] = _rotvec(R_el)
        rigid_fe[:, nodes] = x_all[:, nodes[0]][:, None, :] + turned
    # extra nodes: body reference points, anchors that are not plain beam ends, ground points
    extra_x: list[FloatArray] = []
    extra_ref: list[FloatArray] = []
    extra_names: list[str] = []
    extra_body: list[str | None] = []
    node_of: dict[tuple[str, str | None, tuple[float, ...]], int] = {}
    for b, nodes in zip(model.beams, beam_nodes):
        offset = int(sum(len(n) for n in beam_nodes[: [bb.name for bb in model.beams].index(b.name)]))
        node_of[(b.name, "start", ())] = offset
        node_of[(b.name, "end", ())] = offset + len(nodes) - 1
    cells: list[tuple[int, int]] = []
    kind: list[str] = []
    owner: list[str] = []
    for body in model.bodies:
        n = system.body_node[body.name]
        node_of[(body.name, None, ())] = n_fe + len(extra_x)
        extra_x.append(x_all[:, n])
        extra_ref.append(x_ref[n])
        extra_names.append(body.name)
        extra_body.append(body.name)
    for anchor, _, _ in _anchors(model):
        k = _key(anchor)
        if k in node_of:
            continue
        node_of[k] = n_fe + len(extra_x)
        extra_x.append(system.anchor_positions(qk, anchor))
        extra_ref.append(ref_system.anchor_positions([q_ref] if dim == 3 else q_ref[None], anchor)[0])
        extra_body.append(anchor.body)
        extra_names.append(f"{anchor.body}@{','.join(f'{v:.4g}' for v in k[2])}" if k[2] else f"{anchor.body}:{anchor.end}")
        base = (anchor.body, anchor.end if anchor.body in system.beam_nodes else None, ())
        cells.append((node_of[base], node_of[k]))
        kind.append("rigid")
        owner.append(anchor.body)
    cyl_cells: list[tuple[int, int]] = []
    cyl_names: list[str] = []
    for group in (model.distances, getattr(model, "cylinders", ())):
        for c in group:
            if c.a is not None:
                a_node = node_of[_key(c.a)]
            else:
                a_node = n_fe + len(extra_x)
                gp = np.asarray(c.ground_point, dtype=float)
                extra_x.append(np.tile(gp, (n_s, 1)))
                extra_ref.append(gp)
                extra_names.append(f"{c.name}:ground")
                extra_body.append(None)
            cyl_cells.append((a_node, node_of[_key(c.b)]))
            cyl_names.append(c.name)
    n_extra = len(extra_x)
    pos = np.concatenate([x_all[:, :n_fe], np.stack(extra_x, axis=1) if n_extra else np.zeros((n_s, 0, dim))], axis=1)
    ref = np.concatenate([x_ref[:n_fe], np.array(extra_ref).reshape(-1, dim)], axis=0)
    rigid_pos = np.concatenate([rigid_fe, pos[:, n_fe:]], axis=1)
    rotation = np.concatenate([rot_fe, np.zeros((n_s, n_extra, rot_fe.shape[2]))], axis=1)
    if rigid_motion is not None:
        groups: list[tuple[str | None, NDArray[np.int64]]] = []
        start = 0
        for b, nodes in zip(model.beams, beam_nodes):
            groups.append((b.name, np.arange(start, start + len(nodes))))
            start += len(nodes)
        groups += [(body, np.array([n_fe + i])) for i, body in enumerate(extra_body)]
        for body, idx in groups:
            where, turn = rigid_motion(body, ref[idx])
            rigid_pos[:, idx] = where
            if dim == 2 and turn is not None and idx[0] < n_fe:
                rotation[:, idx, 0] = rot_all[:, idx] - rot_ref[idx] - turn[:, None]
    # cells in order: beam elements, cylinders, rigid edges
    beam_cells = [tuple(int(v) for v in e) for e in system.conn]
    el_owner = [""] * len(beam_cells)
    for b in model.beams:
        for e in range(*system.beam_elements[b.name].indices(len(beam_cells))):
            el_owner[e] = b.name
    all_cells = beam_cells + cyl_cells + cells
    k_sf = section_forces.shape[2]
    sf = np.zeros((n_s, len(all_cells), k_sf))
    sf[:, : len(beam_cells)] = section_forces[keep]
    for i, name in enumerate(cyl_names):
        f = (cylinder_forces or {}).get(name)
        sf[:, len(beam_cells) + i, 0] = f[keep] if f is not None else np.nan
    vm = np.full((n_s, len(all_cells)), np.nan)
    vm[:, : len(beam_cells)] = von_mises[keep]
    all_names = names + extra_names
    for o in model.outputs:  # a node that carries an output point is named by it
        all_names[node_of[_key(o.at)]] = o.name
    labels = ("N", "V", "M") if dim == 2 else ("N", "Vy", "Vz", "T", "My", "Mz")
    return FieldHistory(
        index=keep, time=np.asarray(time)[keep], nodes=ref, n_fe_nodes=n_fe, node_names=tuple(all_names),
        cells=np.asarray(all_cells, dtype=np.int64).reshape(-1, 2),
        cell_kind=tuple(["beam"] * len(beam_cells) + ["cylinder"] * len(cyl_cells) + kind),
        cell_owner=tuple(el_owner + cyl_names + owner), rigid=rigid_pos - ref[None], elastic=pos - rigid_pos,
        rotation=rotation, section_force=sf, von_mises=vm, section_force_labels=labels,
    )

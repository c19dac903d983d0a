"""A given initial elastic state: nodal displacements and velocities on the beam mesh, as CSV.

Format (docs/model-format.md, "Initial state file"): a header row and one row per node.
Planar models: ``part,node,ux,uy,rz,vx,vy,wz``; 3D models:
``part,node,ux,uy,uz,rx,ry,rz,vx,vy,vz,wx,wy,wz``. ``part`` names a beam (``node`` 0 ..
``n_elements``, from its start) or a rigid body (``node`` 0, its reference point); ``ux, uy,
uz`` (m) are the displacement from the model's reference configuration, global axes; ``rz``
(2D, rad) the rotation from it, and in 3D ``rx, ry, rz`` (rad) the rotation vector from it,
global axes (the node's orientation is ``exp(hat(r)) R_ref``); ``vx, vy, vz`` (m/s) and ``wz``
or ``wx, wy, wz`` (rad/s, global axes) the velocities. Every node of every beam and body
appears exactly once. A run's end state written by `write_state_csv` is such a file, so a run
can be continued from where another ended.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError, ProblemCollector
from flexdyn.io import atomic_write_text
from flexdyn.model.fields import TableReader
from flexdyn.model.flexible import FlexibleSystem

FloatArray = NDArray[np.float64]

STATE_COLUMNS_2D = ("part", "node", "ux", "uy", "rz", "vx", "vy", "wz")
STATE_COLUMNS_3D = ("part", "node", "ux", "uy", "uz", "rx", "ry", "rz", "vx", "vy", "vz", "wx", "wy", "wz")
_UNITS = {**{k: "m" for k in ("ux", "uy", "uz")}, **{k: "rad" for k in ("rx", "ry", "rz")},
          **{k: "m/s" for k in ("vx", "vy", "vz")}, **{k: "rad/s" for k in ("wx", "wy", "wz")}}


def state_columns(dim: int) -> tuple[str, ...]:
    """The header of a state file for a ``dim``-D model."""
    return STATE_COLUMNS_2D if dim == 2 else STATE_COLUMNS_3D
_MAX_BYTES = 64 * 1024 * 1024  # a state file is one row per node; refuse anything absurd before reading


@dataclass(frozen=True, slots=True)
class PartState:
    """Displacements and velocities of one part's nodes: 2D (n_nodes, 3) ``[ux, uy, rz]`` (m, m,
    rad) and ``[vx, vy, wz]``; 3D (n_nodes, 6) ``[ux, uy, uz, rx, ry, rz]`` (m, rad: a global
    rotation vector) and ``[vx, vy, vz, wx, wy, wz]`` (m/s, rad/s, global axes)."""

    displacement: FloatArray
    velocity: FloatArray


def part_node_counts(model: FlexibleSystem) -> dict[str, int]:
    """The nodes each part carries in a state file: a beam n_elements + 1, a rigid body 1."""
    counts = {b.name: b.n_elements + 1 for b in model.beams}
    counts.update({b.name: 1 for b in model.bodies})
    return counts


def read_state_csv(path: str | os.PathLike[str], model: FlexibleSystem) -> dict[str, PartState]:
    """Read and check an initial-state file for ``model`` (see the module docstring).

    Raises
    ------
    ModelError
        Naming the file, the line, the column, the value and the rule broken (all problems
        together).
    """
    return read_part_states(path, part_node_counts(model), model.name, dim=model.dim)


def read_part_states(path: str | os.PathLike[str], counts: dict[str, int], model_name: str, *, dim: int = 2
                     ) -> dict[str, PartState]:
    """`read_state_csv` for any mesh: ``counts`` maps each part to its number of nodes (KED's
    mechanism mesh, `flexdyn.ked.given_state`, as well as a `FlexibleSystem`'s)."""
    p = Path(path)
    src = str(p)
    columns = state_columns(dim)
    k = (len(columns) - 2) // 2  # values per node in each of displacement and velocity
    if not p.is_file():
        raise ModelError("initial state file: not found, or not a regular file", src)
    if p.stat().st_size > _MAX_BYTES:
        raise ModelError(f"initial state file: {p.stat().st_size} bytes exceeds the limit {_MAX_BYTES}", src)
    pc = ProblemCollector(src)
    seen: dict[tuple[str, int], int] = {}
    data = {name: (np.zeros((n, k)), np.zeros((n, k))) for name, n in counts.items()}
    with p.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ModelError(f"initial state file: empty; the first row must be the header {','.join(columns)}", src)
    header = [h.strip() for h in rows[0]]
    if tuple(header) != columns:
        raise ModelError(f"initial state file, line 1: header {','.join(header)!r} must be exactly "
                         f"{','.join(columns)!r} (a {dim}D model)", src)
    for line_no, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(columns):
            pc.add(f"line {line_no}: {len(row)} values, the header has {len(columns)}")
            continue
        part, node_text = row[0].strip(), row[1].strip()
        if part not in counts:
            pc.add(f"line {line_no}, column part: {part!r} is no beam or rigid body of model '{model_name}' "
                   f"(known: {', '.join(sorted(counts))})")
            continue
        try:
            node = int(node_text)
        except ValueError:
            pc.add(f"line {line_no}, column node: {node_text!r} is not an integer")
            continue
        if not 0 <= node < counts[part]:
            pc.add(f"line {line_no}, column node: {node} is outside 0 .. {counts[part] - 1} for part '{part}' "
                   f"({counts[part]} nodes)")
            continue
        if (part, node) in seen:
            pc.add(f"line {line_no}: part '{part}' node {node} repeats line {seen[(part, node)]}")
            continue
        seen[(part, node)] = line_no
        values = []
        for col, cell in zip(columns[2:], row[2:]):
            try:
                x = float(cell)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                pc.add(f"line {line_no}, column {col}: {cell.strip()!r} must be a finite number ({_UNITS[col]})")
            values.append(x)
        u, v = data[part]
        u[node], v[node] = values[:k], values[k:]
    missing = [f"'{name}' node {i}" for name, n in counts.items() for i in range(n) if (name, i) not in seen]
    if missing:
        shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
        pc.add(f"every node needs one row; missing: {shown}")
    pc.raise_if_any()
    return {name: PartState(u, v) for name, (u, v) in data.items()}


def state_file_key(reader: TableReader, source: str | None) -> str | None:
    """The optional ``state_file`` key of a model file's table (``[system]``, a serial arm's
    ``[flexible]``): the path of a state file, relative to the model file's folder (or absolute),
    returned absolute; the file must exist. ``None`` when the key is absent or bad (the problem
    is collected)."""
    if not reader.has("state_file"):
        return None
    value = reader.string("state_file")
    if value is None:
        return None
    folder = Path(source).parent if source else Path.cwd()
    path = Path(value) if Path(value).is_absolute() else folder / value
    if not path.is_file():
        reader.collector.add(f"{reader.field('state_file')} = {value!r}: no such file ({path}); the path is "
                             "relative to the model file's folder")
        return None
    return str(path.resolve())


def write_state_csv(path: str | os.PathLike[str], states: dict[str, PartState]) -> Path:
    """Write ``states`` (part name to `PartState`) as an initial-state file, atomically (the 2D
    or 3D header by the states' width)."""
    parts: list[str] = []
    nodes: list[int] = []
    rows: list[FloatArray] = []
    for name, st in states.items():
        for i in range(len(st.displacement)):
            parts.append(name)
            nodes.append(i)
            rows.append(np.concatenate((st.displacement[i], st.velocity[i])))
    width = 2 * next((st.displacement.shape[1] for st in states.values()), 3)
    values = np.asarray(rows, dtype=float).reshape(-1, width)
    buffer = io.StringIO()  # part names are text, so not atomic_write_csv's numeric table
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(STATE_COLUMNS_2D if width == 6 else STATE_COLUMNS_3D)
    for name, i, vals in zip(parts, nodes, values):
        w.writerow([name, i, *("%.17g" % x for x in vals)])  # round-trips a float64 exactly
    return atomic_write_text(path, buffer.getvalue())


__all__ = ["STATE_COLUMNS_2D", "STATE_COLUMNS_3D", "state_columns", "state_file_key", "PartState", "part_node_counts", "read_part_states", "read_state_csv", "write_state_csv"]

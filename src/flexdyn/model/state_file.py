"""A given initial elastic state: nodal displacements and velocities on the beam mesh, as CSV.

Format (planar ``[system]`` models; docs/model-format.md, "Initial state file"): a header row
``part,node,ux,uy,rz,vx,vy,wz`` and one row per node. ``part`` names a beam (``node`` 0 ..
``n_elements``, from its start) or a rigid body (``node`` 0, its reference point); ``ux, uy``
(m) and ``rz`` (rad) are the displacement and rotation from the model's reference
configuration, global axes; ``vx, vy`` (m/s) and ``wz`` (rad/s) the velocities. Every node of
every beam and body appears exactly once. A run's end state written by `write_state_csv` is
such a file, so a run can be continued from where another ended.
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
from flexdyn.model.flexible import FlexibleSystem

FloatArray = NDArray[np.float64]

STATE_COLUMNS_2D = ("part", "node", "ux", "uy", "rz", "vx", "vy", "wz")
_UNITS = {"ux": "m", "uy": "m", "rz": "rad", "vx": "m/s", "vy": "m/s", "wz": "rad/s"}
_MAX_BYTES = 64 * 1024 * 1024  # a state file is one row per node; refuse anything absurd before reading


@dataclass(frozen=True, slots=True)
class PartState:
    """Displacements (n_nodes, 3) (m, m, rad) and velocities (n_nodes, 3) (m/s, m/s, rad/s) of one part."""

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
    if model.dim != 2:
        raise ModelError(f"initial state file: model '{model.name}' is {model.dim}D; state files are read for "
                         "planar (dim = 2) models only", str(path))
    return read_part_states(path, part_node_counts(model), model.name)


def read_part_states(path: str | os.PathLike[str], counts: dict[str, int], model_name: str) -> dict[str, PartState]:
    """`read_state_csv` for any mesh: ``counts`` maps each part to its number of nodes (KED's
    mechanism mesh, `flexdyn.ked.given_state`, as well as a `FlexibleSystem`'s)."""
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise ModelError("initial state file: not found, or not a regular file", src)
    if p.stat().st_size > _MAX_BYTES:
        raise ModelError(f"initial state file: {p.stat().st_size} bytes exceeds the limit {_MAX_BYTES}", src)
    pc = ProblemCollector(src)
    seen: dict[tuple[str, int], int] = {}
    data = {name: (np.zeros((n, 3)), np.zeros((n, 3))) for name, n in counts.items()}
    with p.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ModelError(f"initial state file: empty; the first row must be the header {','.join(STATE_COLUMNS_2D)}", src)
    header = [h.strip() for h in rows[0]]
    if tuple(header) != STATE_COLUMNS_2D:
        raise ModelError(f"initial state file, line 1: header {','.join(header)!r} must be exactly "
                         f"{','.join(STATE_COLUMNS_2D)!r}", src)
    for line_no, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(STATE_COLUMNS_2D):
            pc.add(f"line {line_no}: {len(row)} values, the header has {len(STATE_COLUMNS_2D)}")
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
        for col, cell in zip(STATE_COLUMNS_2D[2:], row[2:]):
            try:
                x = float(cell)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                pc.add(f"line {line_no}, column {col}: {cell.strip()!r} must be a finite number ({_UNITS[col]})")
            values.append(x)
        u, v = data[part]
        u[node], v[node] = values[:3], values[3:]
    missing = [f"'{name}' node {i}" for name, n in counts.items() for i in range(n) if (name, i) not in seen]
    if missing:
        shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
        pc.add(f"every node needs one row; missing: {shown}")
    pc.raise_if_any()
    return {name: PartState(u, v) for name, (u, v) in data.items()}


def write_state_csv(path: str | os.PathLike[str], states: dict[str, PartState]) -> Path:
    """Write ``states`` (part name to `PartState`) as an initial-state file, atomically."""
    parts: list[str] = []
    nodes: list[int] = []
    rows: list[FloatArray] = []
    for name, st in states.items():
        for i in range(len(st.displacement)):
            parts.append(name)
            nodes.append(i)
            rows.append(np.concatenate((st.displacement[i], st.velocity[i])))
    values = np.asarray(rows, dtype=float).reshape(-1, 6)
    buffer = io.StringIO()  # part names are text, so not atomic_write_csv's numeric table
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(STATE_COLUMNS_2D)
    for name, i, vals in zip(parts, nodes, values):
        w.writerow([name, i, *("%.17g" % x for x in vals)])  # round-trips a float64 exactly
    return atomic_write_text(path, buffer.getvalue())


__all__ = ["STATE_COLUMNS_2D", "PartState", "part_node_counts", "read_part_states", "read_state_csv", "write_state_csv"]

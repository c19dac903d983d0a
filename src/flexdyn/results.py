"""One result type for every method (rigid, KED, nonlinear).

Signals are named arrays sampled on one time grid; the first axis is time. Naming convention
(``<kind>:<object>``), so that post-processing and the CSV writer treat every method alike:

``point:<name>``             flexible (or rigid, for the rigid method) position, (n_t, dim) m
``rigid_point:<name>``       rigid-body position of the same point, (n_t, dim) m
``deviation:<name>``         flexible minus rigid position, (n_t, dim) m
``cylinder_length:<name>``   (n_t,) m
``cylinder_force:<name>``    axial force, tension positive, (n_t,) N
``cylinder_pressure:<name>`` (n_t,) Pa
``joint_force:<name>``       (n_t, dim) N
``joint_angle:<name>``       (n_t,) rad;   ``joint_torque:<name>`` (n_t,) N m
``frequency:<k>``            k-th natural frequency, (n_t,) Hz
``stress_vm_max:<member>``   maximum von Mises stress over the member, (n_t,) Pa

Flexible results also carry the mesh fields (`FieldHistory`, ``SimulationResult.fields``):
nodal displacements and rotations and per-element section forces and stresses on a stored
subset of the time grid, for export (ParaView) and animation (`flexdyn.post`).

`ModeShapes` is the result of `flexdyn.modes`: natural frequencies and mass-normalised shapes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.io import atomic_write_csv

FloatArray = NDArray[np.float64]


@dataclass(slots=True, kw_only=True)
class SolverStats:
    """Counters and outcome of a solve."""

    steps: int = 0
    newton_iterations: int = 0
    factorizations: int = 0
    eigensolves: int = 0
    wall_time_s: float = 0.0
    success: bool = True
    message: str = ""


#: kinds of line cells in a `FieldHistory`
CELL_KINDS = ("beam", "cylinder", "rigid")


@dataclass(frozen=True, slots=True, kw_only=True)
class FieldHistory:
    """The deformed mesh of a run on stored instants (nodal and per-cell fields).

    Positions at stored instant ``i`` are ``nodes + rigid[i] + elastic[i]``: ``rigid`` is the
    rigid-body motion of each node from the reference pose (the first instant of the run for a
    mechanism; the undeformed model for a structure), ``elastic`` the elastic displacement on top.

    Attributes
    ----------
    index
        Indices of the stored instants in the result's time grid, (n_s,).
    time
        The stored instants, s, (n_s,).
    nodes
        Reference coordinates of the nodes, (n_nodes, dim) m: the beam elements' nodes first
        (``n_fe_nodes`` of them), then the named points no beam node carries (rigid-body points,
        cylinder ends, ground points), so that every cell has its two end nodes.
    n_fe_nodes
        How many of ``nodes`` are finite-element (beam) nodes.
    node_names
        Name of each node: ``"<beam>#<k>"`` for a beam node, the point name otherwise; a beam
        node at a named point carries the point's name.
    cells
        Two-node line cells, (n_cells, 2) node indices.
    cell_kind
        ``"beam"`` (a beam element), ``"cylinder"`` (a hydraulic cylinder, pin to pin) or
        ``"rigid"`` (an edge of a rigid body, between two of its points), per cell.
    cell_owner
        The member, beam, cylinder or body each cell belongs to.
    rigid, elastic
        Nodal displacements (n_s, n_nodes, dim) m.
    rotation
        Elastic rotation of each node (n_s, n_nodes, n_rot) rad: ``n_rot = 1`` in the plane
        (about z), 3 in space (rotation vector).
    section_force
        Per cell (n_s, n_cells, k): planar ``[N, V, M]`` (N, N, N m), spatial ``[N, Vy, Vz, T,
        My, Mz]``, the mean of the element's two end values; a cylinder has its axial force
        (tension positive) as ``N`` and zeros; rigid edges zeros.
    von_mises
        Maximum von Mises stress over each beam element's recovery points (n_s, n_cells) Pa;
        NaN where not defined (cylinders, rigid edges, beams without a section).
    section_force_labels
        Names of the components of ``section_force``.
    """

    index: NDArray[np.int64]
    time: FloatArray
    nodes: FloatArray
    n_fe_nodes: int
    node_names: tuple[str, ...]
    cells: NDArray[np.int64]
    cell_kind: tuple[str, ...]
    cell_owner: tuple[str, ...]
    rigid: FloatArray
    elastic: FloatArray
    rotation: FloatArray
    section_force: FloatArray
    von_mises: FloatArray
    section_force_labels: tuple[str, ...] = ("N", "V", "M")

    def __post_init__(self) -> None:
        n_s, n_n, n_c = len(self.time), len(self.nodes), len(self.cells)
        checks = {
            "index": (self.index.shape, (n_s,)),
            "rigid": (self.rigid.shape, (n_s, n_n, self.dim)),
            "elastic": (self.elastic.shape, (n_s, n_n, self.dim)),
            "rotation": (self.rotation.shape[:2], (n_s, n_n)),
            "section_force": (self.section_force.shape[:2], (n_s, n_c)),
            "von_mises": (self.von_mises.shape, (n_s, n_c)),
        }
        for name, (have, want) in checks.items():
            if tuple(have) != want:
                raise ValueError(f"FieldHistory.{name} has shape {tuple(have)}, expected {want}")
        if len(self.cell_kind) != n_c or len(self.cell_owner) != n_c or len(self.node_names) != n_n:
            raise ValueError("FieldHistory: cell_kind, cell_owner and node_names must have one entry per cell / node")
        bad = sorted(set(self.cell_kind) - set(CELL_KINDS))
        if bad:
            raise ValueError(f"FieldHistory: cell kinds {bad} are not among {CELL_KINDS}")
        if n_c and (self.cells.min() < 0 or self.cells.max() >= n_n):
            raise ValueError(f"FieldHistory: cell node indices outside [0, {n_n})")

    @property
    def dim(self) -> int:
        return int(self.nodes.shape[1])

    def positions(self, i: int, *, magnification: float = 1.0) -> FloatArray:
        """Node positions at stored instant ``i``, the elastic part scaled by ``magnification``."""
        return self.nodes + self.rigid[i] + magnification * self.elastic[i]

    def decimated(self, every: int) -> FieldHistory:
        """Every ``every``-th stored instant (the last one always kept)."""
        if every < 1:
            raise ValueError(f"FieldHistory.decimated: every = {every} must be at least 1")
        keep = decimation(len(self.time), every)
        return FieldHistory(
            index=self.index[keep], time=self.time[keep], nodes=self.nodes, n_fe_nodes=self.n_fe_nodes,
            node_names=self.node_names, cells=self.cells, cell_kind=self.cell_kind, cell_owner=self.cell_owner,
            rigid=self.rigid[keep], elastic=self.elastic[keep], rotation=self.rotation[keep],
            section_force=self.section_force[keep], von_mises=self.von_mises[keep],
            section_force_labels=self.section_force_labels,
        )


def decimation(n: int, every: int) -> NDArray[np.int64]:
    """Indices ``0, every, 2 every, ...`` of ``n`` samples, with the last sample always included."""
    keep = np.arange(0, n, max(1, int(every)), dtype=np.int64)
    if n and keep[-1] != n - 1:
        keep = np.append(keep, n - 1)
    return keep


def every_for(n: int, max_instants: int) -> int:
    """The smallest decimation that stores at most ``max_instants`` of ``n`` samples (plus the last)."""
    if max_instants < 2:
        raise ValueError(f"max_instants = {max_instants} must be at least 2")
    return max(1, -(-(n - 1) // (max_instants - 1)))


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationResult:
    """Time histories of one run.

    Parameters
    ----------
    method
        ``"rigid"``, ``"ked"`` or ``"nonlinear"``.
    time
        Sample times, s, shape (n_t,).
    signals
        Named arrays whose first axis has length n_t (see the module docstring for names).
    units
        SI unit of each signal, for the CSV header.
    meta
        Free-form description of the run (model, case, solver settings).
    stats
        Solver counters.
    fields
        The deformed mesh on stored instants (`FieldHistory`), for flexible runs that keep it.
    end_state
        The elastic state at the last instant, part name -> `flexdyn.model.state_file.PartState`
        (displacements and velocities per node, the state-file layout of the method's mesh), for
        flexible runs; `flexdyn run` writes it as ``end_state.csv``, which a later run reads with
        ``--state-file`` to continue. None for rigid runs.
    """

    method: str
    time: FloatArray
    signals: dict[str, FloatArray]
    units: dict[str, str] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    stats: SolverStats = field(default_factory=SolverStats)
    fields: FieldHistory | None = None
    end_state: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        n = len(self.time)
        if self.fields is not None and len(self.fields.index) and (self.fields.index.max() >= n or self.fields.index.min() < 0):
            raise ValueError(f"fields: stored instants index outside the {n} times of the result")
        for name, values in self.signals.items():
            if len(values) != n:
                raise ValueError(f"signal '{name}' has {len(values)} samples for {n} times")

    def __getitem__(self, name: str) -> FloatArray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal '{name}' in this {self.method} result; have: {', '.join(sorted(self.signals))}") from None

    def names(self, kind: str) -> list[str]:
        """Object names having a signal of ``kind`` (e.g. ``"point"``), in insertion order."""
        prefix = kind + ":"
        return [k[len(prefix):] for k in self.signals if k.startswith(prefix)]

    def columns(self) -> tuple[list[str], list[FloatArray]]:
        """Flatten the signals into CSV columns: vector signals get ``_x``, ``_y``, ``_z`` suffixes."""
        header = ["time_s"]
        cols: list[FloatArray] = [self.time]
        for name, values in self.signals.items():
            unit = self.units.get(name, "")
            tag = f" [{unit}]" if unit else ""
            arr = np.asarray(values, dtype=float)
            if arr.ndim == 1:
                header.append(name + tag)
                cols.append(arr)
            else:
                flat = arr.reshape(len(arr), -1)
                labels = "xyz" if flat.shape[1] <= 3 else [str(i) for i in range(flat.shape[1])]
                for j in range(flat.shape[1]):
                    header.append(f"{name}_{labels[j]}{tag}")
                    cols.append(flat[:, j])
        return header, cols

    def to_csv(self, path: str | Path) -> Path:
        """Write every signal to a CSV file, atomically."""
        header, cols = self.columns()
        return atomic_write_csv(path, header, cols)

    def to_dataframe(self) -> Any:
        """The time histories as a `pandas.DataFrame`: index ``time`` (s), one column per scalar
        signal and per component of a vector signal (``point:tip_x``...). Units are carried in
        ``df.attrs["units"]`` (column -> SI unit); ``df.attrs`` also holds ``method`` and ``meta``."""
        import pandas as pd

        data: dict[str, FloatArray] = {}
        units: dict[str, str] = {"time": "s"}
        for name, values in self.signals.items():
            arr = np.asarray(values, dtype=float)
            unit = self.units.get(name, "")
            if arr.ndim == 1:
                data[name] = arr
                units[name] = unit
                continue
            flat = arr.reshape(len(arr), -1)
            labels = "xyz" if flat.shape[1] <= 3 else [str(i) for i in range(flat.shape[1])]
            for j in range(flat.shape[1]):
                data[f"{name}_{labels[j]}"] = flat[:, j]
                units[f"{name}_{labels[j]}"] = unit
        df = pd.DataFrame(data, index=pd.Index(np.asarray(self.time, dtype=float), name="time"))
        df.attrs.update({"units": units, "method": self.method, "meta": dict(self.meta)})
        return df


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeShapes:
    """Natural frequencies and mass-normalised mode shapes of a structure, or of a mechanism
    frozen into its instantaneous structure at one instant of its motion.

    Attributes
    ----------
    frequencies_hz
        Natural frequencies, Hz, ascending, (k,); 0 for rigid-body modes.
    shapes
        Mass-normalised shapes on the model's DOFs (``shapes.T M shapes = I``), (n_dof, k).
    points
        Displacement of each named point in each mode, (k, dim), m per (kg m^2)^(1/2) (the
        mass normalisation's unit).
    meta
        What was analysed (model, case, time, flexible parts, eigensolver).
    """

    frequencies_hz: FloatArray
    shapes: FloatArray
    points: dict[str, FloatArray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def omega(self) -> FloatArray:
        """Circular frequencies, rad/s."""
        return np.asarray(2.0 * np.pi * self.frequencies_hz)

    def to_dataframe(self) -> Any:
        """One row per mode: ``frequency`` (Hz), ``omega`` (rad/s); units in ``df.attrs``."""
        import pandas as pd

        df = pd.DataFrame({"frequency": self.frequencies_hz, "omega": self.omega},
                          index=pd.Index(np.arange(1, len(self.frequencies_hz) + 1), name="mode"))
        df.attrs.update({"units": {"frequency": "Hz", "omega": "rad/s"}, "meta": dict(self.meta)})
        return df

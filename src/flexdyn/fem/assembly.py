"""Sparse assembly, supports and linear constraints.

`assemble` is the one generic assembly function: element blocks of any size, their global DOF
numbers, summed into a CSR matrix. `ConstraintMap` eliminates supports (fixed DOFs) and linear
homogeneous multi-point constraints ``C u = 0`` by a transformation ``u = T y`` whose columns span
the null space of the constraints; the reduced system is ``T^T K T y = T^T f``.
`assemble_structure` builds the whole system (K, M, loads, supports) of a frame `Structure`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError
from flexdyn.model.structure import DOF_NAMES, Structure

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "assemble",
    "assemble_vector",
    "ConstraintMap",
    "constraint_map",
    "StructureSystem",
    "assemble_structure",
]


def assemble(n_dof: int, element_dofs: ArrayLike, blocks: ArrayLike) -> sp.csr_matrix:
    """Sum element blocks into a sparse global matrix.

    Parameters
    ----------
    n_dof
        Number of global DOFs.
    element_dofs
        Global DOF numbers of each element, integer array (n_el, k).
    blocks
        Element matrices (n_el, k, k) in the same DOF order.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n_dof, n_dof)
        Built in COO format; duplicate entries are summed.

    Raises
    ------
    ValueError
        If the shapes disagree or a DOF number lies outside ``[0, n_dof)``.
    """
    dofs = np.asarray(element_dofs)
    mats = np.asarray(blocks, dtype=float)
    if dofs.ndim != 2 or mats.ndim != 3 or mats.shape != (dofs.shape[0], dofs.shape[1], dofs.shape[1]):
        raise ValueError(f"element_dofs {dofs.shape} and blocks {mats.shape} must be (n_el, k) and (n_el, k, k)")
    if not np.issubdtype(dofs.dtype, np.integer):
        raise ValueError(f"element_dofs must be integers, got dtype {dofs.dtype}")
    if dofs.size and (dofs.min() < 0 or dofs.max() >= n_dof):
        raise ValueError(f"DOF numbers must lie in [0, {n_dof}), got [{dofs.min()}, {dofs.max()}]")
    k = dofs.shape[1]
    rows = np.repeat(dofs, k, axis=1).ravel()
    cols = np.tile(dofs, (1, k)).ravel()
    matrix = sp.coo_matrix((mats.ravel(), (rows, cols)), shape=(n_dof, n_dof))
    return matrix.tocsr()


def assemble_vector(n_dof: int, element_dofs: ArrayLike, vectors: ArrayLike) -> FloatArray:
    """Sum element vectors (n_el, k) into a global vector (n_dof,)."""
    dofs = np.asarray(element_dofs)
    vals = np.asarray(vectors, dtype=float)
    if vals.shape != dofs.shape:
        raise ValueError(f"element_dofs {dofs.shape} and vectors {vals.shape} must have the same shape")
    out = np.zeros(n_dof)
    np.add.at(out, dofs.ravel(), vals.ravel())
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstraintMap:
    """``u = T y``: full DOFs ``u`` (n_dof,) from independent DOFs ``y`` (n_free,).

    Attributes
    ----------
    n_dof
        Number of full DOFs.
    T
        Sparse (n_dof, n_free) transformation. Its columns satisfy every constraint.
    free
        When only supports were eliminated: the free DOF numbers (n_free,), so that reduction is
        plain slicing; ``None`` when multi-point constraints couple DOFs.
    n_redundant
        Number of constraint equations found linearly dependent on the others (dropped).
    """

    n_dof: int
    T: sp.csr_matrix
    free: IntArray | None = None
    n_redundant: int = 0
    _Tt: sp.csr_matrix = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_Tt", self.T.T.tocsr())

    @property
    def n_free(self) -> int:
        """Number of independent DOFs."""
        return int(self.T.shape[1])

    def reduce_matrix(self, A: sp.spmatrix | FloatArray) -> sp.csr_matrix:
        """``T^T A T`` as a sparse matrix, for a square ``A`` of size n_dof."""
        A_sp = sp.csr_matrix(A)
        if self.free is not None:
            return A_sp[self.free][:, self.free].tocsr()
        return (self._Tt @ A_sp @ self.T).tocsr()

    def reduce_vector(self, f: ArrayLike) -> FloatArray:
        """``T^T f`` for f of shape (n_dof,) or (n_dof, k)."""
        vec = np.asarray(f, dtype=float)
        if self.free is not None:
            return vec[self.free]
        return np.asarray(self._Tt @ vec)

    def expand(self, y: ArrayLike) -> FloatArray:
        """``T y`` for y of shape (n_free,) or (n_free, k)."""
        vec = np.asarray(y, dtype=float)
        if self.free is not None:
            out = np.zeros((self.n_dof,) + vec.shape[1:])
            out[self.free] = vec
            return out
        return np.asarray(self.T @ vec)


def constraint_map(
    n_dof: int,
    fixed: Iterable[int] = (),
    equations: sp.spmatrix | ArrayLike | None = None,
    *,
    rtol: float = 1e-10,
) -> ConstraintMap:
    """Build the transformation that eliminates supports and linear constraints.

    Parameters
    ----------
    n_dof
        Number of full DOFs.
    fixed
        DOF numbers held at zero (supports).
    equations
        Optional (m, n_dof) matrix ``C`` of homogeneous constraints ``C u = 0`` (for example
        ``u_a - u_b = 0`` ties two DOFs together, a rigid link or an inclined roller).
    rtol
        Relative tolerance of the rank decision in the pivoted QR of the constraint matrix.

    Returns
    -------
    ConstraintMap

    Notes
    -----
    Fixed DOFs are removed first. The remaining constraint rows are restricted to the DOFs they
    touch (usually few), and a column-pivoted QR picks one *slave* DOF per independent equation,
    so ``C_s u_s + C_m u_m = 0`` gives ``u_s = -C_s^{-1} C_m u_m``. ``T`` is the identity on the
    masters plus those rows: it stays sparse and exactly satisfies ``C T = 0``. Dependent
    (redundant) equations are dropped and counted.

    Raises
    ------
    ModelError
        If a fixed DOF number is out of range, or the constraints leave no free DOF.
    """
    fixed_arr = np.unique(np.fromiter((int(i) for i in fixed), dtype=np.int64))
    if fixed_arr.size and (fixed_arr[0] < 0 or fixed_arr[-1] >= n_dof):
        raise ModelError(f"supports: DOF numbers must lie in [0, {n_dof}), got {fixed_arr.tolist()}")
    free_mask = np.ones(n_dof, dtype=bool)
    free_mask[fixed_arr] = False
    free = np.flatnonzero(free_mask).astype(np.int64)

    C = None if equations is None else sp.csr_matrix(equations, dtype=float)
    if C is None or C.nnz == 0:
        if free.size == 0:
            raise ModelError("supports fix every DOF: nothing is left to solve for")
        T = sp.csr_matrix((np.ones(free.size), (free, np.arange(free.size))), shape=(n_dof, free.size))
        return ConstraintMap(n_dof=n_dof, T=T, free=free)
    if C.shape[1] != n_dof:
        raise ModelError(f"constraint matrix has {C.shape[1]} columns for {n_dof} DOFs")

    C_free = C[:, free].tocsc()
    touched = np.unique(C_free.nonzero()[1])
    m_rows = C_free.shape[0]
    dense = C_free[:, touched].toarray()
    scale = float(np.abs(dense).max()) if dense.size else 0.0
    if scale == 0.0:
        n_red = m_rows
        T = sp.csr_matrix((np.ones(free.size), (free, np.arange(free.size))), shape=(n_dof, free.size))
        return ConstraintMap(n_dof=n_dof, T=T, free=free, n_redundant=n_red)
    _, R, piv = scipy.linalg.qr(dense, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > rtol * max(diag[0], scale)))
    slaves_local = piv[:rank]
    masters_local = np.setdiff1d(np.arange(touched.size), slaves_local)
    # Solve with an orthonormal basis of the row space to drop dependent rows robustly.
    Q_rows, _, _ = scipy.linalg.qr(dense.T, mode="economic", pivoting=True)
    basis = Q_rows[:, :rank].T  # (rank, n_touched): independent equations spanning the row space
    Cs = basis[:, slaves_local]
    Cm = basis[:, masters_local]
    coupling = -np.linalg.solve(Cs, Cm)  # u_s = coupling @ u_m, (rank, n_masters_local)

    slave_free = touched[slaves_local]  # indices into `free`
    is_slave = np.zeros(free.size, dtype=bool)
    is_slave[slave_free] = True
    master_free = np.flatnonzero(~is_slave)
    column_of = -np.ones(free.size, dtype=np.int64)
    column_of[master_free] = np.arange(master_free.size)
    if master_free.size == 0:
        raise ModelError("supports and constraints fix every DOF: nothing is left to solve for")

    rows = [free[master_free]]
    cols = [np.arange(master_free.size)]
    vals = [np.ones(master_free.size)]
    master_cols = column_of[touched[masters_local]]
    coupling[np.abs(coupling) < 1e-14 * max(1.0, float(np.abs(coupling).max(initial=0.0)))] = 0.0
    r_idx, c_idx = np.nonzero(coupling)
    rows.append(free[slave_free[r_idx]])
    cols.append(master_cols[c_idx])
    vals.append(coupling[r_idx, c_idx])
    T = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dof, master_free.size)
    )
    return ConstraintMap(n_dof=n_dof, T=T, free=None, n_redundant=m_rows - rank)


# --- frame structures -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class StructureSystem:
    """The FE system of a `flexdyn.model.structure.Structure` (a workspace built from the model).

    Attributes
    ----------
    structure
        The model it was built from.
    K, M
        Sparse stiffness and mass on all DOFs (n_dof, n_dof), node DOFs in `DOF_NAMES` order.
    loads
        Static load vector (n_dof,): point loads plus self-weight of members and masses, N, N m.
    element_dofs
        Global DOFs of each element, (n_el, 2 * dofs_per_node).
    constraints
        Supports eliminated (``u = T y``).
    """

    structure: Structure
    K: sp.csr_matrix
    M: sp.csr_matrix
    loads: FloatArray
    element_dofs: IntArray
    constraints: ConstraintMap

    @property
    def dofs_per_node(self) -> int:
        return self.structure.dofs_per_node

    @property
    def n_dof(self) -> int:
        return int(self.K.shape[0])

    def node_displacements(self, u: ArrayLike) -> FloatArray:
        """Full DOF vector (n_dof,) -> per-node array (n_nodes, dofs_per_node)."""
        return np.asarray(u, dtype=float).reshape(-1, self.dofs_per_node)

    def element_section_forces(self, u: ArrayLike) -> FloatArray:
        """Internal section forces at both element ends (see `frame2d.end_forces`, `frame3d.end_forces`).

        Returns (n_el, 6) ``[N1 V1 M1 N2 V2 M2]`` in 2D or (n_el, 12) ``[N Vy Vz T My Mz]`` x 2 in 3D.
        """
        from flexdyn.fem import frame2d, frame3d

        s = self.structure
        mesh = s.mesh
        ue = np.asarray(u, dtype=float)[self.element_dofs]
        p = _element_properties(s)
        x1 = mesh.coords[mesh.elements[:, 0]]
        x2 = mesh.coords[mesh.elements[:, 1]]
        if s.dim == 2:
            return frame2d.end_forces(x1, x2, p["E"], p["A"], p["Iz"], ue)
        out = np.empty((mesh.n_elements, 12))
        for group in _orientation_groups(s):
            out[group.index] = frame3d.end_forces(
                x1[group.index], x2[group.index], p["E"][group.index], p["G"][group.index], p["A"][group.index],
                p["Iy"][group.index], p["Iz"][group.index], p["J"][group.index], ue[group.index], ref=group.ref,
                Asy=p["Asy"][group.index] if group.shear else None, Asz=p["Asz"][group.index] if group.shear else None,
            )
        return out


@dataclass(frozen=True, slots=True)
class _Group:
    index: IntArray
    ref: FloatArray | None
    shear: bool


def _orientation_groups(s: Structure) -> list[_Group]:
    """Elements grouped by (orientation vector, shear flag), so each group is one kernel call."""
    keys: dict[tuple[tuple[float, float, float] | None, bool], list[int]] = {}
    for k, m in enumerate(s.members):
        keys.setdefault((m.orientation, m.shear_deformation), []).append(k)
    owner = s.mesh.element_member
    groups = []
    for (ref, shear), member_ids in keys.items():
        idx = np.flatnonzero(np.isin(owner, member_ids)).astype(np.int64)
        groups.append(_Group(idx, None if ref is None else np.asarray(ref, dtype=float), shear))
    return groups


def _element_properties(s: Structure) -> dict[str, FloatArray]:
    owner = s.mesh.element_member
    table = {
        "E": [m.material.E for m in s.members],
        "G": [m.material.G for m in s.members],
        "rho": [m.material.rho for m in s.members],
        "A": [m.section.A for m in s.members],
        "Iy": [m.section.Iy for m in s.members],
        "Iz": [m.section.Iz for m in s.members],
        "J": [m.section.J for m in s.members],
        "Asy": [m.section.Asy for m in s.members],
        "Asz": [m.section.Asz for m in s.members],
    }
    return {key: np.asarray(values, dtype=float)[owner] for key, values in table.items()}


def assemble_structure(structure: Structure, *, lumped: bool = False, rotary_inertia: bool = False) -> StructureSystem:
    """Build stiffness, mass, loads and supports of a frame structure.

    Parameters
    ----------
    structure
        The model.
    lumped
        Planar models: lumped element mass (see `frame2d.local_mass`). Spatial models always use
        the consistent mass.
    rotary_inertia
        Spatial models: include the rotary inertia of bending in the element mass.

    Notes
    -----
    Self-weight is lumped to the element ends: each end of an element carries ``rho A L g / 2``;
    node masses carry ``m g`` at the node (plus the moment ``r x m g`` of an offset centre of
    mass).
    """
    from flexdyn.fem import frame2d, frame3d
    from flexdyn.fem.masses import node_mass_2d, node_mass_3d

    s = structure
    mesh = s.mesh
    d = s.dim
    dpn = s.dofs_per_node
    n_dof = mesh.n_nodes * dpn
    element_dofs = (dpn * mesh.elements[:, :, None] + np.arange(dpn)[None, None, :]).reshape(mesh.n_elements, 2 * dpn)
    p = _element_properties(s)
    x1 = mesh.coords[mesh.elements[:, 0]]
    x2 = mesh.coords[mesh.elements[:, 1]]
    if d == 2:
        Ke, Me = frame2d.element_matrices(x1, x2, p["E"], p["A"], p["Iz"], p["rho"], lumped=lumped)
    else:
        Ke = np.empty((mesh.n_elements, 12, 12))
        Me = np.empty((mesh.n_elements, 12, 12))
        for group in _orientation_groups(s):
            i = group.index
            Ke[i], Me[i] = frame3d.element_matrices(
                x1[i], x2[i], p["E"][i], p["G"][i], p["A"][i], p["Iy"][i], p["Iz"][i], p["J"][i], p["rho"][i],
                ref=group.ref, Asy=p["Asy"][i] if group.shear else None, Asz=p["Asz"][i] if group.shear else None,
                rotary_inertia=rotary_inertia,
            )
    K = assemble(n_dof, element_dofs, Ke)
    M = assemble(n_dof, element_dofs, Me)

    g = np.asarray(s.gravity, dtype=float)
    loads = np.zeros(n_dof)
    lengths = np.linalg.norm(x2 - x1, axis=1)
    half_weight = 0.5 * (p["rho"] * p["A"] * lengths)[:, None] * g[None, :]
    for end in (0, 1):
        np.add.at(loads, (dpn * mesh.elements[:, end])[:, None] + np.arange(d)[None, :], half_weight)

    if s.masses:
        blocks = []
        node_dofs = []
        for nm in s.masses:
            node = mesh.point_node[nm.point]
            offset = np.asarray(nm.offset if nm.offset else (0.0,) * d, dtype=float)
            try:
                if d == 2:
                    block = node_mass_2d(nm.mass, nm.inertia[0] if nm.inertia else 0.0, offset)
                else:
                    inertia = np.asarray(nm.inertia, dtype=float) if nm.inertia else np.zeros(3)
                    block = node_mass_3d(nm.mass, inertia.reshape(3, 3) if inertia.size == 9 else inertia, offset)
            except ValueError as exc:
                raise ModelError(f"mass '{nm.name}': {exc}") from None
            blocks.append(block)
            node_dofs.append(dpn * node + np.arange(dpn))
            weight = nm.mass * g
            loads[dpn * node + np.arange(d)] += weight
            if d == 2:
                loads[dpn * node + 2] += offset[0] * weight[1] - offset[1] * weight[0]
            else:
                loads[dpn * node + 3 + np.arange(3)] += np.cross(offset, weight)
        M = (M + assemble(n_dof, np.array(node_dofs), np.array(blocks))).tocsr()

    names = DOF_NAMES[d]
    fixed: list[int] = []
    for sup in s.supports:
        node = mesh.point_node[sup.point]
        fixed.extend(dpn * node + names.index(x) for x in sup.dofs)
    for ld in s.loads:
        node = mesh.point_node[ld.point]
        loads[dpn * node + np.arange(d)] += ld.force
        if d == 2:
            loads[dpn * node + 2] += ld.moment[0]
        else:
            loads[dpn * node + 3 + np.arange(3)] += ld.moment
    return StructureSystem(
        structure=s, K=K, M=M, loads=loads, element_dofs=element_dofs.astype(np.int64),
        constraints=constraint_map(n_dof, fixed),
    )

"""Sparse assembly, supports and linear constraints.

`assemble` is the one generic assembly function: element blocks of any size, their global DOF
numbers, summed into a CSR matrix. `ConstraintMap` eliminates supports (fixed DOFs) and linear
homogeneous multi-point constraints ``C u = 0`` by a transformation ``u = T y`` whose columns span
the null space of the constraints; the reduced system is ``T^T K T y = T^T f``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["assemble", "assemble_vector", "ConstraintMap", "constraint_map"]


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

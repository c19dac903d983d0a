"""Eigen-solutions and factorisations of the frozen structure, dense or sparse."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from flexdyn.errors import SolverError
from flexdyn.ked.system import Matrix, SegmentMatrices

FloatArray = NDArray[np.float64]

#: below this DOF count sparse matrices are densified and solved with LAPACK
DENSE_LIMIT = 2000
#: `stacked` copies arrays smaller than this (bytes) rather than checking they are views
VIEW_BYTES = 8192
#: eigenvalues omega^2 above -NEG_TOL * max(omega^2) count as round-off of a zero mode
NEG_TOL = 1e-10

__all__ = ["modes", "factorize", "static_solver", "dense", "DENSE_LIMIT", "stacked", "cholesky_solves", "cholesky_inverses"]


def stacked(arrays: Sequence[FloatArray]) -> FloatArray:
    """``np.stack(arrays)``, without the copy where the arrays are equally spaced views of one
    buffer (the per-instant views of a stack, `StackedStates.as_list`, or every other of them):
    then a read-only view of those same entries; the same array every time: a read-only
    broadcast view of it (stride 0). Arrays under `VIEW_BYTES` are copied: reading
    an array's address costs more than copying it (1.5 us; a 57 x 57 matrix copies in 4)."""
    first = arrays[0]
    if len(arrays) >= 2 and all(a is first for a in arrays):  # one shared array (the co-rotated M)
        return np.broadcast_to(first, (len(arrays), *first.shape))
    base = first.base
    if len(arrays) < 2 or base is None or first.nbytes < VIEW_BYTES:
        return np.stack(arrays)
    shape, strides = first.shape, first.strides
    for a in arrays:
        if a.base is not base or a.shape != shape or a.strides != strides or a.dtype != first.dtype:
            return np.stack(arrays)
    at = [a.__array_interface__["data"][0] for a in arrays]
    step = at[1] - at[0]
    if step == 0 or any(b - a != step for a, b in zip(at, at[1:])):
        return np.stack(arrays)
    # each view k starts at at[0] + k step inside base's buffer: the strided view is those entries
    return np.lib.stride_tricks.as_strided(first, shape=(len(arrays), *shape), strides=(step, *strides), writeable=False)


def cholesky_solves(A: FloatArray, B: FloatArray) -> tuple[FloatArray, int | None]:
    """``A^-1 B`` for each symmetric positive definite matrix of the stack ``A`` (n_s, r, r),
    ``B`` (n_s, r, k): LAPACK's Cholesky factorisation and its two triangular solves per matrix
    (numpy has no batched triangular solve: its general solves cost 6x as much). Also the index
    of the first matrix that is not positive definite (None if all are; from it on, X is not set)."""
    X = np.empty_like(B)
    for i, (a, b) in enumerate(zip(A, B)):
        # a.T is Fortran-ordered (no copy to reorder it); its upper triangle is a's lower one
        c, info = lapack.dpotrf(a.T, lower=0, clean=0)
        if info != 0:
            return X, i
        X[i], _ = lapack.dpotrs(c, b, lower=0)
    return X, None


def cholesky_inverses(A: FloatArray) -> tuple[FloatArray, int | None]:
    """``L^-1`` of the lower Cholesky factor ``L`` (``A = L L^T``) of each symmetric positive
    definite matrix of the stack ``A`` (n_s, r, r): LAPACK's factorisation and triangular
    inverse (a third of a general inverse's work; lower-triangular exactly). Also the index of
    the first matrix that is not positive definite (None if all are)."""
    out = np.zeros_like(A)
    for i, a in enumerate(A):
        # the upper factor U = L^T of a.T (Fortran-ordered), inverted in place: U^-1 = (L^-1)^T,
        # Fortran-ordered, so its transpose is L^-1 in C order without a reordering copy
        c, info = lapack.dpotrf(a.T, lower=0, clean=1)
        if info != 0:
            return out, i
        u, _ = lapack.dtrtri(c, lower=0, overwrite_c=1)
        out[i] = u.T
    return out, None


def dense(A: Matrix) -> FloatArray:
    if sp.issparse(A):
        return np.asarray(A.toarray(), dtype=float)
    return np.asarray(A, dtype=float)


def modes(M: Matrix, K: Matrix, n_modes: int, *, where: str = "") -> tuple[FloatArray, FloatArray]:
    """Lowest ``n_modes`` modes of ``K phi = omega^2 M phi``.

    Returns
    -------
    omega : (n_modes,) rad/s, ascending
    phi : (n_dof, n_modes), mass-normalised (``phi.T M phi = I``)

    Raises
    ------
    SolverError
        If ``M`` is not positive definite or ``K`` has a clearly negative eigenvalue.
    """
    n = M.shape[0]
    try:
        if n <= DENSE_LIMIT or not sp.issparse(K):
            subset = None if n_modes >= n else (0, n_modes - 1)
            lam, phi = sla.eigh(dense(K), dense(M), subset_by_index=subset, check_finite=False)
        else:
            lam, phi = spla.eigsh(K.tocsc(), k=n_modes, M=M.tocsc(), sigma=0.0, which="LM")
            order = np.argsort(lam)
            lam, phi = lam[order], phi[:, order]
            norms = np.sqrt(np.einsum("ij,ij->j", phi, M @ phi))
            phi = phi / norms
    except (np.linalg.LinAlgError, sla.LinAlgError, ValueError) as exc:
        raise SolverError(f"eigen-solution of the frozen structure failed ({exc}); is M positive definite?", where=[where] if where else []) from exc
    scale = max(float(np.max(np.abs(lam))), 1e-300)
    if lam[0] < -NEG_TOL * scale:
        raise SolverError(
            f"the frozen structure has a negative eigenvalue omega^2 = {lam[0]:.6g} rad^2/s^2 "
            "(K is not positive semi-definite)",
            where=[where] if where else [],
        )
    omega = np.sqrt(np.clip(lam, 0.0, None))
    return omega, np.ascontiguousarray(phi)


def factorize(A: Matrix, *, name: str, where: str = "") -> Callable[[FloatArray], FloatArray]:
    """A solve function for the symmetric positive definite ``A`` (Cholesky, or sparse LU)."""
    n = A.shape[0]
    if sp.issparse(A) and n > DENSE_LIMIT:
        try:
            lu = spla.splu(A.tocsc())
        except RuntimeError as exc:
            raise SolverError(f"{name} is singular ({exc})", where=[where] if where else []) from exc
        return lambda b: np.asarray(lu.solve(b), dtype=float)
    try:
        cf = sla.cho_factor(dense(A), lower=False, check_finite=False)
    except (np.linalg.LinAlgError, sla.LinAlgError) as exc:
        raise SolverError(
            f"{name} is not positive definite ({exc}): the structure is not held (free rigid-body "
            "mode) or a matrix is wrong",
            where=[where] if where else [],
        ) from exc
    return lambda b: sla.cho_solve(cf, b, check_finite=False)


def static_solver(mats: SegmentMatrices, *, where: str = "") -> Callable[[FloatArray], FloatArray]:
    """``P -> K^-1 P`` of the (constrained) structure: ``T (T^T K T)^-1 T^T P`` with constraints."""
    if mats.T is None:
        return factorize(mats.K, name="K", where=where)
    _, Kr, T = mats.reduced()
    assert T is not None
    solve = factorize(Kr, name="reduced stiffness T^T K T", where=where)
    return lambda P: T @ solve(T.T @ P)

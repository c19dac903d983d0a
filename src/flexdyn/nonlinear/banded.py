"""Banded LU with partial pivoting (compiled): the planar engine's iteration matrix.

The iteration matrix of a planar mechanism is banded once its unknowns are ordered along the
members (reverse Cuthill-McKee over its sparsity pattern, `band_ordering`): the beam elements
couple neighbouring nodes only and each joint's rows touch two nodes. Factorising the band costs
``n kl (kl + ku)`` instead of ``n^3 / 3`` (dense) and needs no sparse-matrix set-up per
factorisation (SuperLU), so the cost per step grows linearly with the element count.

Storage is LAPACK's ``dgbtrf`` layout: entry ``A[i, j]`` at ``AB[kl + ku + i - j, j]``, the first
``kl`` rows kept for the fill-in of the row interchanges. `band_factor` is LAPACK's unblocked
``dgbtf2``, `band_solve` its ``dgbtrs`` (no transpose); the tests check both against a dense solve.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import reverse_cuthill_mckee

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_jit = numba.njit(cache=True, nogil=True)


def band_ordering(rows: IntArray, cols: IntArray, n: int) -> tuple[IntArray, int]:
    """Position of every unknown in the banded system (``perm[i]``) and the half bandwidth of a
    matrix whose nonzeros are at ``(rows, cols)`` (structurally symmetric, n x n)."""
    pattern = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr()
    pattern = pattern + pattern.T + sp.identity(n, format="csr")
    order = np.asarray(reverse_cuthill_mckee(pattern.tocsr(), symmetric_mode=True), dtype=np.int64)
    perm = np.empty(n, dtype=np.int64)
    perm[order] = np.arange(n)
    bw = int(np.max(np.abs(perm[rows] - perm[cols]))) if len(rows) else 0
    return perm, bw


@_jit
def band_factor(AB: FloatArray, n: int, kl: int, ku: int, ipiv: IntArray) -> int:  # pragma: no cover - compiled
    """LU-factorise the band matrix in ``AB`` in place (row pivots into ``ipiv``); returns 0, or
    ``j + 1`` when the pivot of column ``j`` is zero (singular)."""
    kv = ku + kl
    for j in range(n):  # the fill-in rows start at zero
        for i in range(kl):
            AB[i, j] = 0.0
    ju = 0
    for j in range(n):
        km = min(kl, n - 1 - j)
        jp = 0
        best = abs(AB[kv, j])
        for t in range(1, km + 1):
            if abs(AB[kv + t, j]) > best:
                best = abs(AB[kv + t, j])
                jp = t
        ipiv[j] = j + jp
        if AB[kv + jp, j] == 0.0:
            return j + 1
        ju = max(ju, min(j + ku + jp, n - 1))
        if jp != 0:
            for c in range(j, ju + 1):
                tmp = AB[kv + j - c, c]
                AB[kv + j - c, c] = AB[kv + j + jp - c, c]
                AB[kv + j + jp - c, c] = tmp
        if km > 0:
            inv = 1.0 / AB[kv, j]
            for t in range(1, km + 1):
                AB[kv + t, j] *= inv
            for c in range(j + 1, ju + 1):
                ajc = AB[kv + j - c, c]
                if ajc != 0.0:
                    for t in range(1, km + 1):
                        AB[kv + j + t - c, c] -= AB[kv + t, j] * ajc
    return 0


@_jit
def band_solve(AB: FloatArray, n: int, kl: int, ku: int, ipiv: IntArray, b: FloatArray) -> None:  # pragma: no cover
    """Solve ``A x = b`` in place with the factors of `band_factor`."""
    kv = ku + kl
    for j in range(n - 1):
        km = min(kl, n - 1 - j)
        p = ipiv[j]
        if p != j:
            tmp = b[p]
            b[p] = b[j]
            b[j] = tmp
        bj = b[j]
        for t in range(1, km + 1):
            b[j + t] -= AB[kv + t, j] * bj
    for j in range(n - 1, -1, -1):
        b[j] /= AB[kv, j]
        bj = b[j]
        for i in range(max(0, j - kv), j):
            b[i] -= AB[kv + i - j, j] * bj

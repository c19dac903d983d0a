"""The spatial engine's iteration matrix on a fixed sparsity pattern (large models).

The generalized-alpha iteration matrix of a `System3D` (`flexdyn.nonlinear.integrator`) is

    [ M + gamma' (C_gyro + alpha M + beta K) + beta' K T ,  G^T ]
    [ G T                                                ,  0   ]

with ``K`` the beams' elastic tangent (12 x 12 per element), ``C_gyro`` the nodes' gyroscopic
3 x 3 blocks, ``T = blockdiag(I, Jr(dtheta_i))`` and ``G`` the constraint rows. Its structure
never changes during a run: 6 x 6 blocks on every node and on the two nodes of every element,
and each constraint row on the 6 columns of the one or two nodes it joins. `IterationPattern`
lays that pattern out once per model, as the band of a reverse Cuthill-McKee ordering
(`flexdyn.nonlinear.banded`, the planar engine's banded LU), with the position of every entry
in the band storage, and `fill_band` (compiled) writes each new matrix's values in place.

Why not scipy's sparse constructors: at 128 elements they cost more than the factorisation
(COO -> CSR per tangent, the product with ``T`` and `bmat`); docs/decisions.md, "fixed pattern
for the 3D iteration matrix", has the measurements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from flexdyn.nonlinear import banded

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["IterationPattern", "TangentBlocks", "BandFactor", "fill_band"]

_jit = numba.njit(cache=True, nogil=True)


@dataclass(frozen=True, slots=True)
class TangentBlocks:
    """A tangent on the fixed pattern: the element tangents (n_el, 12, 12) and the nodes'
    gyroscopic blocks ``d(W x J W)/dW`` (n_nodes, 3, 3)."""

    elements: FloatArray
    gyro: FloatArray


class BandFactor:
    """A banded LU of the iteration matrix (`flexdyn.nonlinear.banded`), solving in the
    system's own order (the band's permutation applied on the way in and out)."""

    def __init__(self, AB: FloatArray, perm: IntArray, bw: int) -> None:
        self.AB, self.perm, self.bw = AB, perm, bw
        self.ipiv = np.empty(len(perm), dtype=np.int64)
        if banded.band_factor(AB, len(perm), bw, bw, self.ipiv) != 0:
            raise ValueError("singular")

    def solve(self, b: FloatArray) -> FloatArray:
        x = np.empty(len(self.perm))
        x[self.perm] = b
        banded.band_solve(self.AB, len(self.perm), self.bw, self.bw, self.ipiv, x)
        return np.asarray(x[self.perm])


class IterationPattern:
    """The iteration matrix's pattern for a system of ``n_nodes`` nodes, elements ``conn``
    (n_el, 2) and constraint rows joining the nodes ``row_nodes[k]`` (each a tuple of one or
    two node indices), laid out as a band; ``mass`` (6 n_nodes, 6 n_nodes) must lie on the
    element and node blocks (it does: consistent beam mass, nodal inertias).

    Attributes: ``n`` unknowns (tangent DOFs + rows); ``perm``, ``bw`` the band ordering and
    half bandwidth; ``shape`` of the band storage; ``el_pos`` (n_el, 12, 12), ``node_pos``
    (n_nodes, 6, 6) positions (flat, in the band storage) of the element and node blocks;
    ``con_row``, ``con_node`` (n_entries,) and ``con_lower``, ``con_upper`` (n_entries, 6) the
    positions of ``G T`` and ``G^T`` per (row, node); ``mass_band`` the mass on the band.
    """

    def __init__(self, n_nodes: int, conn: IntArray, row_nodes: list[tuple[int, ...]], mass: FloatArray) -> None:
        n_tan = 6 * n_nodes
        n_con = len(row_nodes)
        self.n_tan, self.n_con, self.n = n_tan, n_con, n_tan + n_con
        c6 = np.arange(6)
        edofs = np.concatenate((6 * conn[:, :1] + c6, 6 * conn[:, 1:] + c6), axis=1)  # (n_el, 12)
        ndofs = 6 * np.arange(n_nodes)[:, None] + c6  # (n_nodes, 6)
        con_row = np.array([k for k, nodes in enumerate(row_nodes) for _ in nodes], dtype=np.int64)
        con_node = np.array([nd for nodes in row_nodes for nd in nodes], dtype=np.int64)
        cdofs = 6 * con_node[:, None] + c6  # (n_entries, 6)
        crow = n_tan + np.repeat(con_row, 6).reshape(-1, 6)
        rows = np.concatenate((np.repeat(edofs, 12, axis=1).ravel(), np.repeat(ndofs, 6, axis=1).ravel(),
                               crow.ravel(), cdofs.ravel()))
        cols = np.concatenate((np.tile(edofs, (1, 12)).ravel(), np.tile(ndofs, (1, 6)).ravel(),
                               cdofs.ravel(), crow.ravel()))
        self.perm, self.bw = banded.band_ordering(rows, cols, self.n)
        kv = 2 * self.bw  # kl + ku, the diagonal's row in LAPACK's band layout (kl rows of fill-in above)
        self.shape = (3 * self.bw + 1, self.n)

        def pos(r: IntArray, c: IntArray) -> IntArray:
            pr, pc = self.perm[r], self.perm[c]
            return np.asarray((kv + pr - pc) * self.n + pc, dtype=np.int64)

        self.el_pos = pos(edofs[:, :, None], edofs[:, None, :])
        self.node_pos = pos(ndofs[:, :, None], ndofs[:, None, :])
        self.con_row, self.con_node = con_row, con_node
        self.con_lower = pos(crow, cdofs)
        self.con_upper = pos(cdofs, crow)
        # the mass on the band (its entries on the element and node blocks)
        mass_band = np.zeros(self.shape[0] * self.n)
        r, c = np.nonzero(mass)
        # every mass entry must join a node to itself or to an element neighbour
        pairs = sp.coo_matrix((np.ones(2 * len(conn) + n_nodes),
                               (np.concatenate((conn[:, 0], conn[:, 1], np.arange(n_nodes))),
                                np.concatenate((conn[:, 1], conn[:, 0], np.arange(n_nodes))))),
                              shape=(n_nodes, n_nodes)).tocsr()
        if r.size and np.any(np.asarray(pairs[r // 6, c // 6]).ravel() == 0.0):
            raise ValueError("IterationPattern: the mass matrix has entries outside the element and node blocks")
        mass_band[pos(r, c)] = mass[r, c]
        self.mass_band = mass_band

    def factor(self, blocks: FloatArray, conn: IntArray, gyro: FloatArray, G: FloatArray, Jr: FloatArray,
               bp: float, gp: float, alpha: float, beta: float) -> BandFactor:
        """Fill the band with the iteration matrix (see the module docstring; ``blocks`` (n_el,
        12, 12) the element tangents, ``gyro`` (n_nodes, 3, 3) ``dC/dW``, ``G`` (n_con, n_tan),
        ``Jr`` (n_nodes, 3, 3)) and LU-factorise it."""
        AB = np.empty(self.shape)
        fill_band(AB.reshape(-1), self.mass_band, 1.0 + gp * alpha, blocks, conn, self.el_pos, bp, gp * beta,
                  gyro, self.node_pos, gp, np.ascontiguousarray(G), self.con_row, self.con_node, self.con_lower,
                  self.con_upper, Jr)
        return BandFactor(AB, self.perm, self.bw)


@_jit
def fill_band(data: FloatArray, mass_band: FloatArray, mass_factor: float, blocks: FloatArray, conn: IntArray,
              el_pos: IntArray, bp: float, damp_k: float, gyro: FloatArray, node_pos: IntArray, gp: float,
              G: FloatArray, con_row: IntArray, con_node: IntArray, con_lower: IntArray, con_upper: IntArray,
              Jr: FloatArray) -> None:  # pragma: no cover - compiled
    """``data`` = the iteration matrix on the band: ``mass_factor M + damp_k K + bp K T + gp
    C_gyro`` on the node blocks, ``G T`` and ``G^T`` on the constraint entries."""
    for i in range(data.shape[0]):
        data[i] = mass_factor * mass_band[i]
    for e in range(blocks.shape[0]):
        for b in range(2):
            J = Jr[conn[e, b]]
            for r in range(12):
                row = blocks[e, r]
                for c in range(3):  # translation columns: T = I
                    k = row[6 * b + c]
                    data[el_pos[e, r, 6 * b + c]] += (bp + damp_k) * k
                for c in range(3):  # rotation columns: (K Jr)
                    kt = 0.0
                    for d in range(3):
                        kt += row[6 * b + 3 + d] * J[d, c]
                    data[el_pos[e, r, 6 * b + 3 + c]] += bp * kt + damp_k * row[6 * b + 3 + c]
    for nd in range(gyro.shape[0]):
        for r in range(3):
            for c in range(3):
                data[node_pos[nd, 3 + r, 3 + c]] += gp * gyro[nd, r, c]
    for p in range(con_row.shape[0]):
        k, nd = con_row[p], con_node[p]
        o = 6 * nd
        J = Jr[nd]
        for c in range(3):
            data[con_lower[p, c]] = G[k, o + c]
            data[con_upper[p, c]] = G[k, o + c]
            gt = 0.0
            for d in range(3):
                gt += G[k, o + 3 + d] * J[d, c]
            data[con_lower[p, 3 + c]] = gt
            data[con_upper[p, 3 + c]] = G[k, o + 3 + c]


"""The elastic displacements of a structure's attachments (named points, cylinder ends), batched.

An attachment moves with its host's DOF triple ``(u, v, theta)``: ``u_P = u - r_y theta``,
``v_P = v + r_x theta`` with ``r`` its offset turned by its body's angle, and in co-rotated
coordinates the triple's ``(u, v)`` is first turned to global axes by its own body's angle
(`flexdyn.ked.corotation`). Everything but the elastic field depends on the rigid motion only:
`AttachmentFrames` computes it once per structure and motion, and every run on them (the
self-check's levels, a case's variants) reuses it. One compiled pass over the samples reads
each sample's host DOFs once (numpy took a dozen passes over (attachments x samples) arrays);
its arithmetic is that of `flexdyn.ked.simulate.point_displacements` on
`flexdyn.ked.corotation.to_global`'s output, operation for operation, so the results are the same
bit for bit (tests/test_ked_point_frames.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from flexdyn.ked.corotation import triple_bodies
from flexdyn.ked.structure import InstantaneousStructure

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["AttachmentFrames", "attachment_frames"]


@dataclass(frozen=True, slots=True)
class AttachmentFrames:
    """What turns elastic fields into attachment displacements along one rigid motion.

    ``row[a]`` is attachment ``a``'s row in the stacks (absent: on the ground or hosted by it,
    no elastic displacement); ``dofs`` (3 n_rows,) the host triples' DOFs, row by row; ``c``,
    ``s`` (n_rows, n_t) the cosine and sine of each host triple's body angle; ``rx``, ``ry``
    (n_rows, n_t) the attachment's offset in global axes."""

    row: dict[int, int]
    dofs: IntArray
    c: FloatArray
    s: FloatArray
    rx: FloatArray
    ry: FloatArray
    n_t: int

    def displacements(self, field: FloatArray, corotated: bool, columns: IntArray | None = None) -> FloatArray:
        """Displacements (n_rows, n_t, 2) m of the rows' attachments from the elastic ``field``
        (n_t, n_dof): co-rotated (``corotated``) or in global axes. ``columns``: where each of
        `dofs` is in ``field`` when it holds some DOFs only (default: all, in order)."""
        if field.shape[0] != self.n_t:
            raise ValueError(f"attachment frames of {self.n_t} samples given a field of {field.shape[0]}")
        cols = self.dofs if columns is None else np.ascontiguousarray(columns, dtype=np.int64)
        if cols.shape != self.dofs.shape or (len(cols) and not 0 <= int(cols.min()) <= int(cols.max()) < field.shape[1]):
            raise ValueError(f"attachment frames: columns {cols.tolist()} do not pick the {len(self.dofs)} host DOFs "
                             f"from a field of {field.shape[1]}")
        out = np.empty((len(self.row), self.n_t, 2))
        _displacements(np.ascontiguousarray(field, dtype=float), cols, self.c, self.s, self.rx, self.ry,
                       bool(corotated), out)
        return out


@numba.njit(cache=True, nogil=True)
def _displacements(field: FloatArray, dofs: IntArray, c: FloatArray, s: FloatArray, rx: FloatArray, ry: FloatArray,
                   corotated: bool, out: FloatArray) -> None:  # pragma: no cover (compiled)
    n_rows, n_t = c.shape
    for i in range(n_t):
        for r in range(n_rows):
            u = field[i, dofs[3 * r]]
            v = field[i, dofs[3 * r + 1]]
            theta = field[i, dofs[3 * r + 2]]
            if corotated:
                u, v = c[r, i] * u - s[r, i] * v, s[r, i] * u + c[r, i] * v
            out[r, i, 0] = u - ry[r, i] * theta
            out[r, i, 1] = v + rx[r, i] * theta


def attachment_frames(structure: InstantaneousStructure, q: FloatArray, attachments: list[int]) -> AttachmentFrames:
    """`AttachmentFrames` of ``attachments`` (indices into ``structure.att``) at the rigid
    configurations ``q`` (n_t, 3 n_bodies)."""
    att = structure.att
    hosted = list(dict.fromkeys(a for a in attachments if a >= 0 and att.host[a][0] >= 0))
    owner = triple_bodies(structure)
    dofs = np.array([att.host[a] for a in hosted], dtype=np.int64).reshape(-1, 3)
    host_angle = q[:, 3 * owner[dofs[:, 0] // 3] + 2].T
    body_angle = q[:, 3 * att.body[np.array(hosted, dtype=np.int64)] + 2].T
    off = att.offset[np.array(hosted, dtype=np.int64)]
    cb, sb = np.cos(body_angle), np.sin(body_angle)
    return AttachmentFrames(
        row={a: i for i, a in enumerate(hosted)},
        dofs=np.ascontiguousarray(dofs.ravel()),
        c=np.ascontiguousarray(np.cos(host_angle)),
        s=np.ascontiguousarray(np.sin(host_angle)),
        rx=np.ascontiguousarray(cb * off[:, :1] - sb * off[:, 1:]),
        ry=np.ascontiguousarray(sb * off[:, :1] + cb * off[:, 1:]),
        n_t=len(q),
    )

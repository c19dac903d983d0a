"""The linear time-varying system that KED integrates.

KED (DESIGN.md 3.5) freezes the mechanism at instants ``t_k`` and integrates

    M_k z'' + C_k z' + K_k z = P_k          on the segment [t_k, t_k+1],

with ``M_k``, ``K_k`` and ``P_k`` held constant over the segment (the seed's piecewise-constant
method). The elastic coordinates ``z`` (n_dof,) are continuous across segment boundaries, and so
are their rates ``z'``; only the matrices and the load jump. The number of DOFs stays the same
along the motion.

A *system* is anything with an ``n_dof`` attribute and a ``matrices(t)`` method that returns the
frozen `SegmentMatrices` at time ``t``; the integrators decide at which time of a segment they
sample it (its start, as the seed does, or its midpoint). Returning the *same* array objects for
``M`` and ``K`` from one call to the next tells the integrators that the matrices are unchanged,
so that eigen-solutions and factorisations are reused without comparing the entries.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeAlias, runtime_checkable

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import ModelError

FloatArray = NDArray[np.float64]
#: a dense array or a scipy.sparse matrix/array
Matrix: TypeAlias = Any

__all__ = [
    "SegmentMatrices",
    "KedSystem",
    "ConstantSystem",
    "FunctionSystem",
    "SegmentSequence",
    "same_matrix",
]


def _as_matrix(value: object, name: str, owner: str) -> Matrix:
    if sp.issparse(value):
        return value.tocsr()  # type: ignore[attr-defined]
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2:
        raise ModelError(f"{owner}: {name} must be a 2-D matrix, got shape {arr.shape}")
    return arr


@dataclass(frozen=True, slots=True, kw_only=True)
class SegmentMatrices:
    """The system held constant over one segment.

    Parameters
    ----------
    M
        Mass matrix, (n_dof, n_dof), kg (or kg m^2 on rotations); dense or scipy.sparse,
        symmetric positive definite.
    K
        Stiffness matrix, (n_dof, n_dof), N/m (N m/rad on rotations); symmetric positive
        definite (the structure must be held: no rigid-body modes).
    P
        Load vector, (n_dof,), N (N m on rotations).
    T
        Optional constraint basis, (n_dof, n_red): the admissible displacements are ``z = T y``
        (supports, pins, rigid links eliminated; `flexdyn.fem.assembly.ConstraintMap.T`). The
        solvers then work with ``T^T M T``, ``T^T K T``, ``T^T P``, while the state stays in the
        full coordinates, whose count must not change; ``T`` itself may change from segment to
        segment (the constraint directions turn with the mechanism). ``None``: no constraints.
    modes
        Optional precomputed modes of the (constrained) structure: ``(omega, phi)``, omega
        (n_red,) rad/s ascending, phi (n_dof, n_red) mass-normalised in the full coordinates
        (``phi^T M phi = I``, columns in the range of ``T``). The modal solver then skips its
        own eigen-solution (a caller that has many segments can solve them in one batch).
    label
        Optional description, used in error messages (e.g. ``"t = 1.2 s"``).
    damping
        Optional damping ratio of each of ``modes`` (n_red,), 1: the modal solver then takes
        these instead of its ``damping_ratio`` (Rayleigh and dashpots, `flexdyn.model.damping`).
    omega_ends
        Optional natural angular frequencies (rad/s, each (n_red,), ascending like ``modes``) of
        the structure at the segment's start and end, when ``modes`` are those of its middle: the
        modal solver then lets each mode's frequency drift along the segment (a quadratic through
        the three values, `flexdyn.ked.modal_samples.drifting_samples`) instead of holding it.

    Notes
    -----
    The shapes and the finiteness of ``P`` are checked here; symmetry and definiteness are
    checked by the solvers when they factorise (a failed Cholesky factorisation or a
    non-positive eigenvalue raises `SolverError` naming the segment).
    """

    M: Matrix
    K: Matrix
    P: FloatArray
    T: Matrix | None = None
    modes: tuple[FloatArray, FloatArray] | None = None
    label: str = ""
    damping: FloatArray | None = None
    omega_ends: tuple[FloatArray, FloatArray] | None = None

    def __post_init__(self) -> None:
        owner = f"KED segment {self.label!r}" if self.label else "KED segment"
        M = _as_matrix(self.M, "M", owner)
        K = _as_matrix(self.K, "K", owner)
        P = np.asarray(self.P, dtype=float)
        problems: list[str] = []
        n = M.shape[0]
        if M.shape != (n, n):
            problems.append(f"{owner}: M must be square, got shape {M.shape}")
        if K.shape != (n, n):
            problems.append(f"{owner}: K has shape {K.shape}, must be ({n}, {n}) like M")
        if P.shape != (n,):
            problems.append(f"{owner}: P has shape {P.shape}, must be ({n},) like M")
        elif not np.all(np.isfinite(P)):
            problems.append(f"{owner}: P has non-finite entries (N)")
        if self.T is not None:
            T = _as_matrix(self.T, "T", owner)
            if T.shape[0] != n or not 0 < T.shape[1] <= n:
                problems.append(f"{owner}: T has shape {T.shape}, must be ({n}, r) with 0 < r <= {n}")
            elif T is not self.T:
                object.__setattr__(self, "T", T)
        if self.modes is not None:
            omega, phi = self.modes
            r = n if self.T is None else int(self.T.shape[1])
            if np.shape(omega) != (r,) or np.shape(phi) != (n, r):
                problems.append(f"{owner}: modes must be omega ({r},) and phi ({n}, {r}), got {np.shape(omega)} and {np.shape(phi)}")
        if problems:
            raise ModelError(problems)
        if M is not self.M:
            object.__setattr__(self, "M", M)
        if K is not self.K:
            object.__setattr__(self, "K", K)
        if P is not self.P:
            object.__setattr__(self, "P", P)

    @classmethod
    def unchecked(cls, M: FloatArray, K: FloatArray, P: FloatArray, T: FloatArray | None = None,
                  modes: tuple[FloatArray, FloatArray] | None = None, label: str = "",
                  damping: FloatArray | None = None, omega_ends: tuple[FloatArray, FloatArray] | None = None
                  ) -> "SegmentMatrices":
        """The same without the checks of ``__post_init__``: for matrices KED assembled itself
        (dense float arrays of the right shapes; `flexdyn.ked.simulate` builds thousands per
        run). A non-finite load still surfaces as the solver's non-finite-output error."""
        obj = object.__new__(cls)
        put = object.__setattr__  # unrolled: ~50 000 of these in the forging study
        put(obj, "M", M)
        put(obj, "K", K)
        put(obj, "P", P)
        put(obj, "T", T)
        put(obj, "modes", modes)
        put(obj, "label", label)
        put(obj, "damping", damping)
        put(obj, "omega_ends", omega_ends)
        return obj

    @property
    def n_dof(self) -> int:
        return int(self.M.shape[0])

    @property
    def n_reduced(self) -> int:
        """Independent DOFs: ``T.shape[1]``, or ``n_dof`` without constraints."""
        return int(self.M.shape[0] if self.T is None else self.T.shape[1])

    def reduced(self) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """Dense ``(T^T M T, T^T K T, T)`` (``T`` dense, or ``None`` without constraints)."""
        M = np.asarray(self.M.toarray() if sp.issparse(self.M) else self.M, dtype=float)
        K = np.asarray(self.K.toarray() if sp.issparse(self.K) else self.K, dtype=float)
        if self.T is None:
            return M, K, None
        T = np.asarray(self.T.toarray() if sp.issparse(self.T) else self.T, dtype=float)
        Mr, Kr = T.T @ M @ T, T.T @ K @ T
        return 0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T), T


def same_segment_matrices(a: SegmentMatrices, M: Matrix | None, K: Matrix | None, T: Matrix | None) -> bool:
    """Whether ``a`` has the given M, K and T (same objects or entries; ``T`` both ``None`` ok)."""
    if not (same_matrix(a.M, M) and same_matrix(a.K, K)):
        return False
    if a.T is None or T is None:
        return a.T is None and T is None
    return same_matrix(a.T, T)


@runtime_checkable
class KedSystem(Protocol):
    """What the integrators need: the DOF count and the matrices at a time ``t`` (s)."""

    @property
    def n_dof(self) -> int: ...

    def matrices(self, t: float) -> SegmentMatrices: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstantSystem:
    """Constant ``M`` and ``K`` with a load that may vary in time.

    Parameters
    ----------
    M, K
        Mass (kg) and stiffness (N/m) matrices, (n_dof, n_dof).
    load
        Either a constant load vector (n_dof,) in N, or a function ``load(t) -> (n_dof,)``.
    """

    M: Matrix
    K: Matrix
    load: ArrayLike | Callable[[float], ArrayLike] = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        M = _as_matrix(self.M, "M", "ConstantSystem")
        K = _as_matrix(self.K, "K", "ConstantSystem")
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "K", K)
        if not callable(self.load):
            P = np.asarray(self.load, dtype=float)
            if P.size == 0:
                P = np.zeros(M.shape[0])
            object.__setattr__(self, "load", P)
        # validate once
        self.matrices(0.0)

    @property
    def n_dof(self) -> int:
        return int(self.M.shape[0])

    def matrices(self, t: float) -> SegmentMatrices:
        P = self.load(t) if callable(self.load) else self.load
        return SegmentMatrices(M=self.M, K=self.K, P=np.asarray(P, dtype=float))


@dataclass(frozen=True, slots=True, kw_only=True)
class FunctionSystem:
    """A system given by a function ``func(t) -> SegmentMatrices``."""

    n_dof: int
    func: Callable[[float], SegmentMatrices]

    def matrices(self, t: float) -> SegmentMatrices:
        mats = self.func(t)
        if mats.n_dof != self.n_dof:
            raise ModelError(
                f"FunctionSystem: matrices at t = {t:.6g} s have {mats.n_dof} DOFs, "
                f"the system declares n_dof = {self.n_dof}; the DOF count must stay constant"
            )
        return mats


@dataclass(frozen=True, slots=True, kw_only=True)
class SegmentSequence:
    """Precomputed segments: ``segments[k]`` holds on ``[times[k], times[k+1])``.

    Parameters
    ----------
    times
        Segment boundaries, s, strictly increasing, shape (n_seg + 1,).
    segments
        One `SegmentMatrices` per segment, all with the same DOF count.
    """

    times: FloatArray
    segments: Sequence[SegmentMatrices]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        object.__setattr__(self, "times", t)
        problems: list[str] = []
        if t.ndim != 1 or len(t) < 2 or not np.all(np.diff(t) > 0):
            problems.append("SegmentSequence: times must be a strictly increasing 1-D array of >= 2 values (s)")
        elif len(self.segments) != len(t) - 1:
            problems.append(f"SegmentSequence: {len(self.segments)} segments for {len(t)} boundaries; need {len(t) - 1}")
        if self.segments:
            n = self.segments[0].n_dof
            bad = [k for k, s in enumerate(self.segments) if s.n_dof != n]
            if bad:
                problems.append(f"SegmentSequence: segments {bad[:5]} do not have {n} DOFs like segment 0")
        if problems:
            raise ModelError(problems)

    @property
    def n_dof(self) -> int:
        return self.segments[0].n_dof

    def matrices(self, t: float) -> SegmentMatrices:
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        k = min(max(k, 0), len(self.segments) - 1)
        return self.segments[k]


def same_matrix(a: Matrix | None, b: Matrix | None) -> bool:
    """Whether two matrices are the same object or hold the same entries."""
    if a is None or b is None:
        return False
    if a is b:
        return True
    if a.shape != b.shape:
        return False
    a_sparse, b_sparse = sp.issparse(a), sp.issparse(b)
    if a_sparse and b_sparse:
        return bool((a != b).nnz == 0)
    if a_sparse or b_sparse:
        return False
    # the held matrices of consecutive segments nearly always differ, and a few entries spread
    # over them say so (a whole comparison costs ~5 us of numpy overhead, ~17000 of them in the
    # forging study); only where those agree are all entries compared
    flat_a, flat_b = np.ravel(a), np.ravel(b)
    size = flat_a.shape[0]
    for i in (0, size // 3, size // 2, (2 * size) // 3, size - 1):
        if size and flat_a[i] != flat_b[i]:
            return False
    return bool(np.array_equal(a, b))

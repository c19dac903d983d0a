"""KED of a planar mechanism: `simulate_ked` (method ``"ked"``).

1. The rigid motion (`flexdyn.rigid.solve_rigid_motion`) gives ``q, q', q''`` on the case's grid.
2. At the segment boundaries (a subset of that grid) the mechanism is frozen into its
   instantaneous structure (`flexdyn.ked.structure`): ``M_k, K_k``, the constraint basis ``T_k``
   and the loads ``P_k`` (gravity, external forces and the d'Alembert loads of the rigid motion).
3. The elastic response ``M z'' + K z = P`` is integrated with `flexdyn.ked.integrate` (modal
   Duhamel or Newmark), the matrices held per segment.
4. The total motion is ``X = U + Z``: every named point's flexible path is its rigid path plus its
   elastic displacement.

The quasi-static split (``split="quasi-static"``, default)
---------------------------------------------------------
Holding ``K`` constant per segment turns the smooth change of the static deflection along the
motion into steps, and every step kicks the structure into vibration by the change of the
deflection over one segment (tens of mm on the forging lift with 40 segments, where the true
dynamic deviation is 0.16 mm). Writing ``z = z_s + w`` with the quasi-static response
``z_s(t) = K(t)^-1 P(t)`` (a cubic spline through its values at the segment boundaries) leaves

    M w'' + K w = -M z_s''

for the dynamic remainder ``w``, which is small, so that the held matrices kick it only by
``dK w``. This is the same equation, not a different model: with ``split="none"`` the plain
seed recursion on ``z`` is integrated, and both converge to one solution as the segments shrink
(tests/test_ked_structure.py). The rigid accelerations, and with them the inertial loads and
``z_s``, may jump (a sine-ramp drive starts and stops with an acceleration step); a spline
cannot follow a jump, so the motion is cut into *pieces* at the grid intervals where the
accelerations jump (`acceleration_jumps`): each jump interval is one plain segment (``z``
integrated directly, the load linear across it), and each piece between jumps has its own
spline. The state ``z, z'`` is carried across. The static start is at rest under gravity
and the external loads at ``t_0``; the inertial loads are not in it, so a drive that starts with
an acceleration step (the seed's sine ramp) rings from the first instant, as it physically
would.

Outputs
-------
``point:<p>`` flexible path, ``rigid_point:<p>``, ``deviation:<p>`` (flexible minus rigid),
``static_deviation:<p>`` (the sag under gravity alone, ``K^-1 P_gravity`` at each configuration),
``dynamic_deviation:<p>`` (deviation minus static sag: the part the motion causes),
``cylinder_force:<c>`` (flexible cylinders: spring force ``k e^T (u_rod - u_base)``; rigid
cylinders: the rigid model's force), ``cylinder_length:<c>``, ``cylinder_pressure:<c>``,
``stress_vm_max:<member>`` (maximum von Mises stress over the member's elements and recovery
points, from the elastic section forces), ``frequency:<k>`` (natural frequencies of each
segment's structure, Hz).
"""

from __future__ import annotations

import bisect
import dataclasses
import time as _time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from flexdyn.errors import ModelError, SolverError
from flexdyn.fem.stress import section_stresses
from flexdyn.ked.corotation import rotate_triples, to_global, triple_angles
from flexdyn.ked.cubic_samples import cubic_samples
from flexdyn.ked.given_state import ked_part_states, read_ked_state
from flexdyn.ked.geometric import centrifugal_softening_along, geometric_stiffness_along, quasi_static_stacked
from flexdyn.ked.fields import ked_fields
from flexdyn.ked.integrate import integrate
from flexdyn.ked.linalg import cholesky_inverses, cholesky_solves, stacked
from flexdyn.ked.options import KedOptions
from flexdyn.ked.point_frames import AttachmentFrames, attachment_frames
from flexdyn.ked.reactions import constraint_forces, split_reactions
from flexdyn.ked.selfcheck import Level, estimate_run_error
from flexdyn.ked.resolution import broadband_start, fastest_rate, modes_below_cutoff, segments_for_motion
from flexdyn.ked.section_forces import element_section_forces
from flexdyn.ked.structure import InstantaneousStructure, StructureState, build_structure
from flexdyn.ked.system import SegmentMatrices, SegmentSequence
from flexdyn.ked.threads import single_blas_thread
from flexdyn.model.damping import Damping
from flexdyn.model.mechanism import LoadCase, Mechanism
from flexdyn.results import SimulationResult, SolverStats
from flexdyn.rigid.dense_output import resample_motion
from flexdyn.rigid.simulate import RigidMotion, solve_rigid_motion

FloatArray = NDArray[np.float64]
Frame = Literal["co-rotated", "global"]

__all__ = ["simulate_ked", "KedRun", "run_ked", "run_ked_checked", "with_reactions", "segment_times", "release_instants"]

def _free_dofs(states: list[StructureState]) -> NDArray[np.int64] | None:
    """The states' common `StructureState.free_dofs` (T's first columns their unit vectors), or
    None where they are not known or not the same for all."""
    free = states[0].free_dofs
    if free is None or len(free) == 0:
        return None
    for s in states:
        if s.free_dofs is not free and (s.free_dofs is None or not np.array_equal(s.free_dofs, free)):
            return None
    return np.asarray(free, dtype=np.int64)


def _held(T: FloatArray, free: NDArray[np.int64]) -> tuple[NDArray[np.int64], FloatArray]:
    """The DOFs a joint holds and T's other columns on them, ``U`` (n_s, n_held, r - n_free):
    ``T = [E_free, E_held U]`` (``E``: unit columns of those DOFs)."""
    held = np.setdiff1d(np.arange(T.shape[1]), free)
    return held, T[:, held, len(free):]


def _reduce(T: FloatArray, A: FloatArray, free: NDArray[np.int64] | None = None) -> FloatArray:
    """``T^T A T`` (symmetrised) of stacks ``T`` (n_s, n, r), ``A`` (n_s, n, n; a broadcast view of
    one matrix where the states share it). With ``free`` (`_free_dofs`): ``[[A_ff, A_fh U],
    [U^T A_hf, U^T A_hh U]]``, the free DOFs' part gathered, the products on the held DOFs alone
    (17 of 57 on the forging structure: a tenth of the dense products)."""
    if free is None:
        Ar = np.transpose(T, (0, 2, 1)) @ A @ T
        Ar += np.transpose(Ar, (0, 2, 1))  # numpy copies the overlapping operand first
        Ar *= 0.5  # the same bits as 0.5 * (Ar + Ar^T), without its two temporaries
        return np.asarray(Ar)
    m, (ns, _, r) = len(free), T.shape
    held, U = _held(T, free)
    A = A[:1] if A.strides[0] == 0 else A  # one shared matrix: its blocks once, broadcast
    Ar = np.empty((ns, r, r))
    Aff = A[:, free[:, None], free]
    Ar[:, :m, :m] = Aff
    Ar[:, :m, :m] += np.transpose(Aff, (0, 2, 1))
    Ar[:, :m, :m] *= 0.5
    Afh = A[:, free[:, None], held] @ U
    Ar[:, :m, m:] = Afh
    Ar[:, m:, :m] = np.transpose(Afh, (0, 2, 1))
    Ahh = np.transpose(U, (0, 2, 1)) @ A[:, held[:, None], held] @ U
    Ar[:, m:, m:] = 0.5 * (Ahh + np.transpose(Ahh, (0, 2, 1)))
    return Ar


def _stack(states: list[StructureState], field: str) -> FloatArray:
    """The states' ``field`` stacked: a view where they are consecutive views of one stack
    (`flexdyn.ked.linalg.stacked`; a batch of `prepared_states` is) or one shared array, else a copy."""
    return stacked([getattr(s, field) for s in states])


def reduced_stiffness(states: list[StructureState]) -> FloatArray:
    """``T^T K T`` (symmetrised) of every state, (n_s, r, r): what `static_responses` and
    `natural_modes` both reduce (either takes it given, so an instant needing both reduces once;
    each instant's product is its own, whatever the batch)."""
    return _reduce(_stack(states, "T"), _stack(states, "K"), _free_dofs(states))


def _definite(result: tuple[FloatArray, int | None], states: list[StructureState]) -> FloatArray:
    """The value of a batched Cholesky step (`flexdyn.ked.linalg.cholesky_solves`,
    `cholesky_inverses`), or `SolverError` naming the first state whose matrix is not positive
    definite."""
    value, bad = result
    if bad is not None:
        raise SolverError(
            f"the instantaneous structure is not positive definite at {states[bad].label}: a free (mechanism) mode or a massless DOF"
        )
    return value


def static_responses(states: list[StructureState], Kr: FloatArray | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Static responses ``K^-1 P``, ``K^-1 P_gravity``, ``K^-1 (P_gravity + P_external)`` of
    every state (batched Cholesky of ``T^T K T``, or of ``Kr``: their `reduced_stiffness`, and
    its triangular solves), each (n_states, n_dof)."""
    T, free = _stack(states, "T"), _free_dofs(states)
    Kr = _reduce(T, _stack(states, "K"), free) if Kr is None else Kr
    P, Pg = _stack(states, "P"), _stack(states, "P_gravity")
    rhs = np.stack([P, Pg, Pg + _stack(states, "P_external")], axis=2)  # (n_s, n, 3)
    z = T @ _definite(cholesky_solves(Kr, np.transpose(T, (0, 2, 1)) @ rhs), states)
    return z[:, :, 0], z[:, :, 1], z[:, :, 2]


def mass_factor_inverses(states: list[StructureState]) -> FloatArray:
    """``L^-1`` (n_s, r, r) of the Cholesky factor ``L`` of every state's ``T^T M T``
    (triangular inverses: lower-triangular exactly). Where the states share one ``M`` and give
    their free DOFs, by blocks (`_shared_mass_factor_inverses`)."""
    T, M, free = _stack(states, "T"), _stack(states, "M"), _free_dofs(states)
    if free is not None and M.strides[0] == 0 and len(free) < T.shape[2]:
        return _shared_mass_factor_inverses(T, M[0], free, states)
    return _definite(cholesky_inverses(_reduce(T, M, free)), states)


def _shared_mass_factor_inverses(T: FloatArray, M: FloatArray, free: NDArray[np.int64], states: list[StructureState]) -> FloatArray:
    """`mass_factor_inverses` for one shared ``M`` (n, n) and ``T = [E_free, E_held U]``:
    ``T^T M T = [[M_ff, B], [B^T, U^T M_hh U]]`` (``B = M_fh U``) has the Cholesky factor
    ``[[L11, 0], [L21, L22]]`` with ``L11`` that of the constant ``M_ff`` (once),
    ``L21 = (L11^-1 B)^T`` and ``L22`` that of the small Schur complement
    ``U^T M_hh U - L21 L21^T`` (r - n_free square); its inverse is
    ``[[L11^-1, 0], [-L22^-1 L21 L11^-1, L22^-1]]``. The same factor as the whole matrix's, by
    blocks: per instant only the held DOFs' products."""
    m, (ns, _, r) = len(free), T.shape
    held, U = _held(T, free)
    L11i = _definite(cholesky_inverses(np.ascontiguousarray(M[free[:, None], free])[None]), states[:1])[0]
    L21T = L11i @ (M[free[:, None], held] @ U)  # (ns, m, r - m)
    L21 = np.transpose(L21T, (0, 2, 1))
    S = np.transpose(U, (0, 2, 1)) @ M[held[:, None], held] @ U - L21 @ L21T
    S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
    L22i = _definite(cholesky_inverses(S), states)
    Li = np.zeros((ns, r, r))
    Li[:, :m, :m] = L11i
    Li[:, m:, m:] = L22i
    Li[:, m:, :m] = -(L22i @ L21 @ L11i)
    return Li


def natural_modes(states: list[StructureState], Kr: FloatArray | None = None, Linv: FloatArray | None = None
                  ) -> list[tuple[FloatArray, FloatArray]]:
    """Natural angular frequencies (rad/s) and mass-normalised modes (in the full coordinates) of
    every state: batched Cholesky of ``T^T M T`` and the standard symmetric eigenproblem of
    ``L^-1 (T^T K T) L^-T`` (``Kr``: the states' `reduced_stiffness`, ``Linv`` their
    `mass_factor_inverses`, if known). Without ``Kr`` and the free DOFs (`_free_dofs`), the
    problem is reduced by ``W = T L^-T`` at once, ``W^T K W``, and the modes are ``W V``: the
    same products in fewer operations (no ``T^T K T``, one product less for the modes)."""
    T, free = _stack(states, "T"), _free_dofs(states)
    Linv = mass_factor_inverses(states) if Linv is None else Linv
    LinvT = np.transpose(Linv, (0, 2, 1))
    by_W = Kr is None and free is None
    if by_W:
        W = T @ LinvT
        A = _reduce(W, _stack(states, "K"))
    else:
        Kr = _reduce(T, _stack(states, "K"), free) if Kr is None else Kr
        A = Linv @ Kr @ LinvT
        A += np.transpose(A, (0, 2, 1))  # symmetrised in place (the bits of 0.5 * (A + A^T))
        A *= 0.5
    lam, V = np.linalg.eigh(A)
    if np.any(lam[:, 0] <= 0):
        bad = states[int(np.argmax(lam[:, 0] <= 0))].label
        raise SolverError(f"the instantaneous structure is not positive definite at {bad}: a free (mechanism) mode")
    phi = W @ V if by_W else T @ (LinvT @ V)  # (gathering the free DOFs' rows is no faster)
    omega = np.sqrt(np.clip(lam, 0.0, None))
    return [(omega[i], phi[i]) for i in range(len(states))]


def static_responses_and_modes(states: list[StructureState]) -> tuple[FloatArray, FloatArray, FloatArray, list[tuple[FloatArray, FloatArray]]]:
    """`static_responses` and `natural_modes` of every state (``T^T K T`` reduced once)."""
    Kr = reduced_stiffness(states)
    return (*static_responses(states, Kr), natural_modes(states, Kr))


def mode_damping_ratios(damping: Damping, state: StructureState, modes: tuple[FloatArray, FloatArray]
                        ) -> tuple[FloatArray, float]:
    """Per-mode damping ratios of ``state`` (modes ``(omega, phi)``) under ``damping``, and how
    far the cylinders' dashpots are from proportional damping.

    ``zeta_i = zeta_0 + alpha / (2 omega_i) + beta omega_i / 2 + (phi_i^T C phi_i) / (2 omega_i)``:
    exact for the modal ratio and Rayleigh (``C = alpha M + beta K`` is diagonal in the modes);
    the dashpots' ``C`` (`StructureState.C`) is not, and the modal solver keeps its diagonal. The
    second value is the largest off-diagonal term of the modal damping matrix relative to the
    geometric mean of its two diagonal terms, ``|c_ij| / sqrt(c_ii c_jj)`` (0: proportional)."""
    omega, phi = modes
    zeta = damping.modal_ratios(omega)
    coupling = 0.0
    if state.C is not None:
        Cm = phi.T @ state.C @ phi
        d = np.diag(Cm).copy()
        zeta = zeta + d / (2.0 * omega)
        full = np.diag(2.0 * zeta * omega)  # the modal damping matrix the solver takes, diagonal
        full = full + Cm - np.diag(d)
        scale = np.sqrt(np.outer(np.diag(full), np.diag(full)))
        off = np.abs(full - np.diag(np.diag(full)))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(scale > 0, off / scale, 0.0)
        coupling = float(np.max(ratio)) if ratio.size else 0.0
    return np.asarray(zeta), coupling


def acceleration_jumps(qdd: FloatArray, *, ratio: float = 20.0) -> NDArray[np.int64]:
    """Grid intervals ``i`` (between samples i and i+1) across which the rigid accelerations
    jump: the largest component change, scaled by that component's range, exceeds ``ratio``
    times the median change (a sine-ramp drive starts and stops with an acceleration step).
    The inertial loads step there; KED puts a one-interval segment around each jump."""
    if len(qdd) < 3:
        return np.zeros(0, dtype=np.int64)
    scale = np.max(np.abs(qdd), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    d = np.max(np.abs(np.diff(qdd, axis=0)) / scale, axis=1)
    med = float(np.median(d))
    return np.flatnonzero((d > ratio * max(med, 1e-12)) & (d > 1e-6)).astype(np.int64)


def _jump_time(case: LoadCase, t0: float, t1: float, n: int = 257) -> float:
    """Where in ``[t0, t1]`` the drives' accelerations jump (largest step of any driver signal's
    second derivative on ``n`` sub-samples); the middle if none of them shows one."""
    sub = np.linspace(t0, t1, n)
    best, where = 0.0, 0.5 * (t0 + t1)
    for signal in case.drivers.values():
        acc = np.asarray(signal.evaluate(sub)[2], dtype=float)
        d = np.abs(np.diff(acc))
        if len(d) and float(d.max()) > best:
            k = int(np.argmax(d))
            best, where = float(d[k]), 0.5 * (sub[k] + sub[k + 1])
    return float(where)


def prepared_states(
    structure: InstantaneousStructure,
    rigid: RigidMotion,
    rows: NDArray[np.int64],
    *,
    frame: Frame = "co-rotated",
    geometric: bool = True,
    centrifugal: bool = True,
    cylinder_damping: FloatArray | None = None,
    like: list[StructureState] | None = None,
) -> list[StructureState]:
    """The structures KED integrates, at the rigid grid samples ``rows``: assembled (batched) in
    `frame` (co-rotated: in body axes from the start, every state sharing the one constant
    `InstantaneousStructure.body_mass`), stiffened by the geometric stiffness of the
    kineto-static forces (and, co-rotated, the centrifugal softening);
    ``cylinder_damping`` (N s/m per flexible cylinder) adds the dashpots' ``C``.

    ``like`` (with ``geometric=False``): the same instants prepared with the geometric stiffness
    (same frame and dashpots): their ``M``, ``T`` and loads are those of the seed's structure bit
    for bit (the geometric stiffness changes ``K`` alone), so only ``K`` is assembled."""
    q = rigid.q[rows]
    if like is not None and not geometric:  # the same structure but for K_geo: K alone is assembled
        K = structure.stiffness_along(q, cylinder_stiffness=structure.cylinder_stiffness_along(q), frame=frame)
        return [dataclasses.replace(st, K=K[i]) for i, st in enumerate(like)]
    scales = rigid.mass_model.force_scale(rigid.time[rows]) if len(structure.force_att) else np.zeros((0, len(rows)))
    force_scales = scales.T if len(scales) else None
    # on the stacks over the instants throughout (`StackedStates`), assembled in the frame
    # itself (co-rotated: one shared M); the states are views of them
    stack = structure.stacked_states(
        q, rigid.qd[rows], rigid.qdd[rows], rigid.time[rows],
        force_scales=force_scales, cylinder_stiffness=structure.cylinder_stiffness_along(q),
        cylinder_damping=cylinder_damping, frame=frame,
    )
    if geometric:
        z_static = quasi_static_stacked(stack.K, stack.T, stack.P, stack.free_dofs)  # the frame's; the member forces want it global
        if frame == "co-rotated":
            z_static = to_global(structure, q, z_static)
        if frame == "co-rotated":  # symmetric as assembled: added in place
            geometric_stiffness_along(structure, rigid, rows, z_static, force_scales, frame=frame, into=stack.K)
            if centrifugal:
                centrifugal_softening_along(structure, stack.M, rigid.qd[rows], into=stack.K)
        else:
            stack.K += geometric_stiffness_along(structure, rigid, rows, z_static, force_scales, frame=frame)
    return stack.as_list()


def _inertial_loads(states: list[StructureState], acc: FloatArray) -> FloatArray:
    """``-M z''`` of each state (n_s, n_dof) for the accelerations ``acc`` (n_s, n_dof): one
    product where the states share their mass matrix (co-rotated: the body mass)."""
    M0 = states[0].M
    if all(st.M is M0 for st in states):
        return np.asarray(-(acc @ M0.T))
    return np.asarray(-np.einsum("kij,kj->ki", np.stack([st.M for st in states]), acc))


def _strain_energy(instant: dict[str, Any]) -> float:
    """``z_q^T K z_q / 2`` of a prepared instant's quasi-static response ``z_q`` (J), kept on it:
    every run through the instant needs it (its divergence watch's allowance)."""
    if "strain_energy" not in instant:
        zq = instant["static"][0]
        instant["strain_energy"] = float(0.5 * zq @ instant["state"].K @ zq)
    return float(instant["strain_energy"])


def release_instants(cache: dict[str, Any], flexible: str | Sequence[str], *, geometric: bool) -> int:
    """Forget ``cache``'s prepared instants of one structure (a flexibility choice, with or
    without the geometric stiffness), for a caller whose later runs on the cache need them no
    more (their memory: ~100 kB an instant of a 57-DOF structure). Returns how many it forgot.
    A later run of that structure prepares them again, with the same values."""
    flex_key = flexible if isinstance(flexible, str) else tuple(flexible)
    instants = cache.get("instants", {})
    gone = [key for key in instants if key[0] == flex_key and key[2] == geometric]
    return sum(len(instants.pop(key)) for key in gone)


def _geometric_twin(instants: dict[Any, dict[float, dict[str, Any]]], key: tuple[Any, ...]) -> dict[float, dict[str, Any]]:
    """The prepared instants of ``key``'s structure with the geometric stiffness, where ``key``
    (``(flexible, frame, geometric, centrifugal, dashpots)`` of `_run`'s cache) is without it
    (any centrifugal choice: it acts through the geometric stiffness only); else empty."""
    flex_key, frame, geometric, _, dashpots = key
    if geometric:
        return {}
    return next((v for k, v in instants.items() if k[0] == flex_key and k[1] == frame and k[2] and k[4] == dashpots), {})


def _prepare_instants(structure: InstantaneousStructure, rigid: RigidMotion, times: FloatArray, known: dict[float, dict[str, Any]],
                      twin: dict[float, dict[str, Any]], **prepare: Any) -> None:
    """`prepared_states` at ``times`` (the rigid motion's dense output where off its grid) into
    ``known``; the instants ``twin`` holds (`_geometric_twin`) are made ``like`` them (K alone)."""
    shared = np.array([t for t in times if float(t) in twin], dtype=float)
    fresh = np.array([t for t in times if float(t) not in twin], dtype=float)
    for todo, like in ((shared, True), (fresh, False)):
        if len(todo):
            motion, rows = _motion_at(rigid, todo)
            states = prepared_states(structure, motion, rows, like=[twin[float(t)]["state"] for t in todo] if like else None, **prepare)
            known.update({float(t): {"state": states[i]} for i, t in enumerate(todo)})


def segment_times(grid: FloatArray, n_segments: int, jumps: NDArray[np.int64]
                  ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Segment boundaries, their middles and which segments are jump intervals.

    The boundaries are at exact uniform times ``t_0 + (t_N - t_0) k / n`` (not on the rigid
    grid), so that the boundaries and middles of ``n`` segments are the boundaries of ``2 n``,
    bit for bit: the self-check's doublings then reuse every prepared instant of the level
    before (`run_ked_checked`). Each grid interval across which the rigid accelerations jump
    (``jumps``, `acceleration_jumps`) is one segment of its own; uniform boundaries inside it or
    closer than a quarter segment to it are dropped (no slivers). Returns ``(boundaries (n+1,),
    middles (n,), is_jump (n,))``; the middles of uniform segments are exact too."""
    t0, t1 = float(grid[0]), float(grid[-1])
    span = t1 - t0
    n = int(n_segments)
    uniform = t0 + span * (np.arange(n + 1) / n)
    uniform[-1] = t1
    if len(jumps) == 0:
        return uniform, t0 + span * (np.arange(1, 2 * n, 2) / (2 * n)), np.zeros(n, dtype=bool)
    ja, jb = grid[jumps], grid[jumps + 1]
    quarter = 0.25 * span / n
    near = np.any((uniform[:, None] > ja[None, :] - quarter) & (uniform[:, None] < jb[None, :] + quarter), axis=1)
    seg = np.unique(np.concatenate([uniform[~near], ja, jb]))
    is_jump = np.zeros(len(seg) - 1, dtype=bool)
    k = np.searchsorted(seg, ja)
    is_jump[k] = seg[k + 1] == jb
    mid = 0.5 * (seg[:-1] + seg[1:])
    # segments between two consecutive uniform boundaries take the lattice's exact middle
    pos = np.searchsorted(uniform, seg)
    on_lattice = (pos <= n) & (uniform[np.minimum(pos, n)] == seg)
    lattice_seg = on_lattice[:-1] & on_lattice[1:] & (pos[1:] == pos[:-1] + 1)
    mid[lattice_seg] = t0 + span * ((2 * pos[:-1][lattice_seg] + 1) / (2 * n))
    return seg, mid, is_jump


def _motion_at(rigid: RigidMotion, times: FloatArray) -> tuple[RigidMotion, NDArray[np.int64]]:
    """``(motion, rows)`` with ``motion.time[rows] == times``: the rigid motion itself where every
    instant is a grid sample, else its dense output (`flexdyn.rigid.dense_output`) there."""
    rows = np.searchsorted(rigid.time, times)
    rows = np.clip(rows, 0, len(rigid.time) - 1)
    if np.array_equal(rigid.time[rows], times):
        return rigid, rows.astype(np.int64)
    padded = times if len(times) >= 2 else np.array([times[0], rigid.time[-1] if times[0] < rigid.time[-1] else rigid.time[0]])
    order = np.argsort(padded)
    motion = resample_motion(rigid, padded[order])
    return motion, np.argsort(order)[: len(times)].astype(np.int64)


class _States:
    """A `KedSystem` over precomputed structures: ``boundary[k]`` at the segment boundaries
    ``times[k]`` (their loads), ``held[k]`` anywhere inside segment k (the held matrices)."""

    def __init__(self, times: FloatArray, boundary: list[SegmentMatrices], held: list[SegmentMatrices]) -> None:
        self.times = times
        self.boundary = boundary
        self.held = held
        # the integrator asks once or twice per segment: a list's bisection, not numpy's per call
        self._times = [float(t) for t in times]
        self._near = 1e-12 * float(times[-1] - times[0])

    @property
    def n_dof(self) -> int:
        return self.boundary[0].n_dof

    def matrices(self, t: float) -> SegmentMatrices:
        k = bisect.bisect_right(self._times, t) - 1
        if 0 <= k < len(self._times) and abs(t - self._times[k]) <= self._near:
            return self.boundary[k]
        return self.held[min(max(k, 0), len(self.held) - 1)]


class ElasticFields(Mapping[str, FloatArray]):
    """A run's full elastic fields (``"z"``, ``"zdot"``, ``"zddot"``, ``"z_static"``, each
    (n_t, n_dof)): given, or made on first use by ``make`` (the run again with every DOF and the
    rates: a self-check level computes its attachments' host DOFs only, `KedRun.hosts`)."""

    def __init__(self, values: dict[str, FloatArray] | None = None,
                 make: Callable[[], dict[str, FloatArray]] | None = None) -> None:
        if (values is None) == (make is None):
            raise ValueError("ElasticFields: give the values or how to make them, not both")
        self._values, self._make = values, make

    def _fields(self) -> dict[str, FloatArray]:
        if self._values is None:
            assert self._make is not None
            self._values, self._make = self._make(), None
        return self._values

    @property
    def made(self) -> bool:
        """Whether the fields exist (given, or made since)."""
        return self._values is not None

    def __getitem__(self, name: str) -> FloatArray:
        return self._fields()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._fields())

    def __len__(self) -> int:
        return len(self._fields())


@dataclass(frozen=True, slots=True, kw_only=True)
class KedRun:
    """Everything a KED run computed, before it is flattened into a `SimulationResult`.

    Attributes: ``structure``, ``rigid`` (`RigidMotion`), ``segment_times`` (the segment
    boundaries, s), ``time`` (output grid, s), ``elastic`` (the elastic displacements (m, rad),
    velocities, accelerations and the sag under gravity alone, each (n_t, n_dof), in the
    integrator's coordinates: co-rotated if ``options["frame"]`` is, `flexdyn.ked.corotation`),
    ``omega`` (rad/s, (n_seg, n_modes)), ``options``, ``stats``, ``reactions``
    (`with_reactions`), ``held`` and ``boundary`` (the structures the integrator held on each
    segment and those at the boundaries, in its coordinates), ``frames`` (what turns the elastic
    fields into the named points' and the flexible cylinders' ends' displacements,
    `flexdyn.ked.point_frames`: shared by the runs on one structure and motion; ``None``: made on
    first use). ``z``, ``zdot``, ``zddot``, ``z_static``: the same in global axes, turned on first
    use (a self-check run needs the points' displacements only). ``hosts``: ``"z"`` and
    ``"z_static"`` at the DOFs ``host_rows`` alone (those of the ``frames``' attachments), what
    a run that is not ``full`` computes (its ``elastic`` fields are then made again on first
    use); ``end``: the full displacement and velocity at the last output time.
    """

    structure: InstantaneousStructure
    rigid: RigidMotion
    segment_times: FloatArray
    time: FloatArray
    elastic: Mapping[str, FloatArray]
    omega: FloatArray
    options: dict[str, Any]
    stats: SolverStats
    held: list[StructureState]
    boundary: list[StructureState]
    reactions: dict[str, FloatArray] = dataclasses.field(default_factory=dict)
    frames: AttachmentFrames | None = None
    hosts: dict[str, FloatArray] = dataclasses.field(default_factory=dict)
    host_rows: NDArray[np.int64] | None = None
    end: tuple[FloatArray, FloatArray] | None = None
    _global: dict[str, FloatArray] = dataclasses.field(default_factory=dict, init=False, repr=False, compare=False)
    #: the attachments' displacements (`attachment_deviations`) per field, and the frames if made here
    _attached: dict[str, Any] = dataclasses.field(default_factory=dict, init=False, repr=False, compare=False)

    def _in_global_axes(self, name: str) -> FloatArray:
        if name not in self._global:
            local = self.elastic[name]
            corotated = self.options["frame"] == "co-rotated"
            self._global[name] = to_global(self.structure, self.rigid.q, local) if corotated else local
        return self._global[name]

    @property
    def z(self) -> FloatArray:
        return self._in_global_axes("z")

    @property
    def zdot(self) -> FloatArray:
        return self._in_global_axes("zdot")

    @property
    def zddot(self) -> FloatArray:
        return self._in_global_axes("zddot")

    @property
    def z_static(self) -> FloatArray:
        return self._in_global_axes("z_static")


def with_reactions(run: KedRun) -> KedRun:
    """``run`` with its joint and cylinder forces (`flexdyn.ked.reactions`: rigid plus elastic
    inertia) at its output times."""
    # the held structures act on the integrator's coordinates
    mu = constraint_forces(run.structure, run.rigid.q, run.held, run.boundary, run.segment_times, run.time,
                           run.elastic["z"], run.elastic["zddot"], corotated=run.options["frame"] == "co-rotated")
    return dataclasses.replace(run, reactions=split_reactions(run.structure, mu))


def run_ked(
    mechanism: Mechanism,
    case: str | LoadCase | None = None,
    options: KedOptions | None = None,
    *,
    rigid: RigidMotion | None = None,
    cache: dict[str, Any] | None = None,
    progress: bool = False,
) -> KedRun:
    """One KED run with ``options`` (default `KedOptions()`), without the self-check: the raw
    `KedRun` (see `simulate_ked`; ``n_segments=None`` takes the segments from the bodies'
    rotations)."""
    o = options if options is not None else KedOptions()
    case_obj = case if isinstance(case, LoadCase) else mechanism.case(case)
    return _run(mechanism, case_obj, o, rigid=rigid, n_segments=o.n_segments, n_modes=o.n_modes, reactions=o.reactions,
                cache=cache, progress=progress, full=True)


def _run(
    mechanism: Mechanism,
    case_obj: LoadCase,
    o: KedOptions,
    *,
    rigid: RigidMotion | None,
    n_segments: int | None,
    n_modes: int | None,
    reactions: bool,
    cache: dict[str, Any] | None,
    progress: bool,
    full: bool,
) -> KedRun:
    """`run_ked` with the segments, the modes kept and the joint forces given apart from the
    options (the self-check varies them; ``o`` is validated once, when it is made). Not ``full``:
    the elastic displacements of the attachments' host DOFs alone (`KedRun.hosts`, what the
    self-check compares), the full fields made again on first use."""
    start = _time.perf_counter()
    flexible, solver, initial_state, split, load, hold = o.flexible, o.solver, o.initial_state, o.split, o.load, o.hold
    frame, geometric, centrifugal, mode_cutoff = o.frame, o.geometric, o.centrifugal, o.mode_cutoff
    solver_options = o.solver_options()
    damping = mechanism.damping.overridden_by(o)
    state_file = o.state_file if o.state_file is not None else case_obj.state_file
    solver_options["damping_ratio"] = damping.modal_ratio
    if solver != "modal" and (damping.rayleigh or any(damping.cylinder_damping(c.name) > 0 for c in mechanism.cylinders)):
        raise ModelError(f"KED {solver} solver: Rayleigh damping and cylinder dashpots need the modal solver "
                         "(solver = 'modal'); this solver takes a modal damping ratio only")
    if n_modes is not None:
        solver_options["n_modes"] = int(n_modes)
    else:
        solver_options.pop("n_modes", None)
    if rigid is None:
        rigid = solve_rigid_motion(mechanism, case_obj.name, progress=progress)
    elif rigid.case.name != case_obj.name or rigid.mechanism is not mechanism:
        raise ModelError(f"KED: the rigid motion given is of case '{rigid.case.name}', not '{case_obj.name}'")
    build_start = _time.perf_counter()
    # the cache (`run_ked_checked`) keeps the structures, and per rigid motion the prepared instants
    cache = {} if cache is None else cache
    flex_key = flexible if isinstance(flexible, str) else tuple(flexible)
    structures = cache.setdefault("structures", {})
    if (case_obj.name, flex_key) not in structures:
        structures[(case_obj.name, flex_key)] = build_structure(mechanism, case_obj, flexible)
    structure = structures[(case_obj.name, flex_key)]
    cached_motion: RigidMotion | None = cache.get("rigid")
    if cached_motion is not rigid:
        cache["rigid"], cache["instants"], cache["frames"] = rigid, {}, {}
        cache["jumps"] = acceleration_jumps(rigid.qdd)  # a property of the motion: once for all its runs
    frames = cache.setdefault("frames", {})
    if (case_obj.name, flex_key) not in frames:
        frames[(case_obj.name, flex_key)] = attachment_frames(structure, rigid.q, output_attachments(structure))
    grid = rigid.time
    n_t = len(grid)
    if n_t < 2:
        raise ModelError(f"KED: case '{case_obj.name}' has {n_t} time samples; need at least 2")
    capped = False
    if n_segments is None:  # from the bodies' rotations (flexdyn.ked.resolution)
        n_seg = segments_for_motion(rigid, o.max_rotation)
    else:
        n_seg = int(n_segments)
    if n_seg < 1:
        raise ModelError(f"KED: n_segments = {n_segments!r} must be at least 1")
    jumps = cache["jumps"] if "jumps" in cache else acceleration_jumps(rigid.qdd)
    seg_t, uniform_mid, is_jump = segment_times(grid, n_seg, jumps)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=2 * len(seg_t), desc=f"ked {case_obj.name} ({structure.n_dof} DOF)", unit="seg", leave=False, disable=None)

    # matrices are held at each segment's middle (second order in the segment length; off the
    # grid, the rigid motion's dense output gives the instant), loads are taken at the boundaries
    mid_t = uniform_mid if hold == "midpoint" else seg_t[:-1].copy()
    every_t = np.unique(np.concatenate([seg_t, mid_t]))
    dashpots = np.array([damping.cylinder_damping(c.name) for c in structure.cyl_flex])
    dashpots_on = bool(np.any(dashpots > 0))
    instants_key = (flex_key, frame, geometric, centrifugal, tuple(dashpots) if dashpots_on else ())
    known = cache["instants"].setdefault(instants_key, {})
    todo_t = np.array([t for t in every_t if float(t) not in known])
    with single_blas_thread(structure.n_dof <= 1000):
        twin = _geometric_twin(cache["instants"], instants_key)
        if len(todo_t):
            _prepare_instants(structure, rigid, todo_t, known, twin, frame=frame,
                              geometric=geometric, centrifugal=centrifugal, cylinder_damping=dashpots if dashpots_on else None)

        def fill(times: FloatArray, what: str) -> None:  # the static responses or the modes where missing
            missing = [float(t) for t in times if what not in known[float(t)]]
            if not missing:
                return
            if what == "static":
                sts = [known[t]["state"] for t in missing]
                # T^T K T once per instant: the static responses leave it for the modes
                Kr = reduced_stiffness(sts)
                for i, (t, v) in enumerate(zip(missing, zip(*static_responses(sts, Kr)))):
                    known[t]["static"] = v
                    if "modes" not in known[t]:
                        known[t]["Kr"] = Kr[i]
                return
            # the instants with their T^T K T left reduce by it, the others by T L^-T
            # (`natural_modes`); the mass factors are not kept for the structure without the
            # geometric stiffness (same M and T): recomputing them costs less than the first
            # touch of the pages that would keep them (docs/decisions.md)
            with_Kr = [t for t in missing if "Kr" in known[t]]
            for group, reduced in ((with_Kr, True), ([t for t in missing if "Kr" not in known[t]], False)):
                if group:
                    Kr_kept = stacked([known[t].pop("Kr") for t in group]) if reduced else None
                    for t, mode in zip(group, natural_modes([known[t]["state"] for t in group], Kr_kept)):
                        known[t]["modes"] = mode

        # the static responses are needed at the boundaries (loads, split), the modes where the
        # matrices are held, at both ends of a jump interval, at the boundaries of a damped split
        # (its residual load) and everywhere where the modes kept are chosen (`mode_cutoff`)
        fill(seg_t, "static")
        damped = damping.modal_ratio > 0 or damping.rayleigh or dashpots_on
        choose_modes = (solver == "modal" and "n_modes" not in solver_options and mode_cutoff is not None
                        and not broadband_start(rigid, jumps, "undeformed" if state_file is not None else initial_state))
        jump_ends = np.flatnonzero(is_jump)
        drifting = solver == "modal" and hold == "midpoint" and o.frequencies == "drifting"
        if solver == "modal":
            fill(mid_t, "modes")
            fill(every_t if choose_modes else seg_t if damped or drifting else seg_t[np.concatenate([jump_ends, jump_ends + 1])],
                 "modes")
    states = [known[float(t)]["state"] for t in seg_t]
    z_qs, z_grav, z_rest = (np.stack([known[float(t)]["static"][j] for t in seg_t]) for j in range(3))
    held_states = [known[float(t)]["state"] for t in mid_t]
    held_modes = [known[float(t)].get("modes") for t in mid_t]
    modes = [known[float(t)].get("modes") for t in seg_t]
    # per-mode damping ratios of every structure with modes (`flexdyn.model.damping`): the modal
    # ratio and Rayleigh exactly, the dashpots by their diagonal modal projection
    ratios_of: dict[float, FloatArray] = {}
    coupling = 0.0
    if damped and solver == "modal":
        for t in np.unique(np.concatenate([seg_t, mid_t])):
            entry = known[float(t)]
            if entry.get("modes") is not None:
                zeta_t, c_t = mode_damping_ratios(damping, entry["state"], entry["modes"])
                ratios_of[float(t)] = zeta_t
                coupling = max(coupling, c_t)
    held_zeta = [ratios_of.get(float(t)) for t in mid_t]
    zetas = [ratios_of.get(float(t)) for t in seg_t]
    modes_all = [known[float(t)].get("modes") for t in every_t]
    if bar is not None:
        bar.update(len(seg_t))
    build_time = _time.perf_counter() - build_start

    # pieces: runs of segments between acceleration jumps; a jump interval is one plain segment
    jump_seg = set(int(j) for j in np.flatnonzero(is_jump))
    pieces: list[tuple[int, int, str]] = []  # (first boundary, last boundary, "split"|"plain"|"jump")
    smooth = "split" if split == "quasi-static" else "plain"
    j0 = 0
    for j in range(len(seg_t) - 1):
        if j in jump_seg:
            if j > j0:
                pieces.append((j0, j, smooth))
            pieces.append((j, j + 1, "jump"))
            j0 = j + 1
    if j0 < len(seg_t) - 1:
        pieces.append((j0, len(seg_t) - 1, smooth))
    # the output samples of each piece: the grid's samples from its first to its last boundary
    first_row = np.searchsorted(grid, seg_t, side="left")
    last_row = np.searchsorted(grid, seg_t, side="right") - 1

    n = structure.n_dof
    # a self-check level needs the displacements of its attachments' host DOFs only (`hosts`):
    # the full fields are then made again on first use (`ElasticFields`)
    rows = None if full else np.unique(frames[(case_obj.name, flex_key)].dofs)
    n_out = n if rows is None else len(rows)
    z = np.zeros((n_t, n_out))
    zdot = np.zeros((n_t, n if rows is None else 0))  # fresh zero pages (zeros_like would write every entry once more)
    zddot = np.zeros_like(zdot)
    z_static = np.zeros((n_t, n_out))
    z_grav_out = z_grav if rows is None else z_grav[:, rows]
    omegas: list[FloatArray] = []
    steps = eig = fac = 0
    if state_file is not None:  # a given elastic state (flexdyn.ked.given_state)
        angles0 = triple_angles(structure, rigid.q[:1])

        def to_frame(x: FloatArray) -> FloatArray:
            return rotate_triples(x[None], angles0, inverse=True)[0] if frame == "co-rotated" else x

        z_now, v_now = read_ked_state(state_file, structure, states[0].T, to_frame)
    elif initial_state == "static":
        # at rest under gravity and the external loads: the inertial loads of the motion are
        # not yet there (a drive that starts with an acceleration step then rings, as it would)
        z_now, v_now = z_rest[0].copy(), np.zeros(n)
    else:
        z_now, v_now = np.zeros(n), np.zeros(n)
    opts = dict(solver_options)
    if choose_modes and mode_cutoff is not None:
        # modes far above the motion's rate answer it quasi-statically (through z_s)
        opts["n_modes"] = modes_below_cutoff(np.array([m[0] for m in modes_all]), mode_cutoff * fastest_rate(rigid))
        if split != "quasi-static":
            opts.setdefault("static_correction", True)
    energy = {"energy_load_work_J": 0.0, "energy_switch_gain_J": 0.0}
    if solver == "modal":  # the divergence watch's allowance: the quasi-static strain energy
        opts.setdefault("energy_scale", max(_strain_energy(known[float(t)]) for t in seg_t))
    growth = 0.0
    if solver == "newmark":
        opts.setdefault("n_frequencies", min(o.n_frequencies, states[0].T.shape[1]))
    last_options: dict[str, Any] = {}
    jump_times: list[float] = []

    def ends_of(j: int) -> tuple[FloatArray, FloatArray] | None:
        """Frequencies at segment j's start and end, where the modal solver lets them drift."""
        a, b = modes[j], modes[j + 1]
        return (a[0], b[0]) if drifting and a is not None and b is not None else None

    for p0, p1, kind in pieces:
        sl = slice(int(first_row[p0]), int(last_row[p1]) + 1)
        out_t = grid[sl]
        times_p = seg_t[p0 : p1 + 1]
        if kind == "jump":
            # the loads step inside this grid interval: at the instant the drives' accelerations
            # jump (located on their signals), from the start structure's to the end one's
            t_jump = _jump_time(case_obj, float(times_p[0]), float(times_p[1]))
            jump_times.append(t_jump)
            seq = SegmentSequence(
                times=np.array([times_p[0], t_jump, times_p[1]]),
                segments=[
                    SegmentMatrices.unchecked(M=states[p0].M, K=states[p0].K, P=states[p0].P, T=states[p0].T, modes=modes[p0],
                                    damping=zetas[p0]),
                    SegmentMatrices.unchecked(M=states[p1].M, K=states[p1].K, P=states[p1].P, T=states[p1].T, modes=modes[p1],
                                    damping=zetas[p1]),
                ],
            )
            response = integrate(seq, seq.times, z_now, v_now, solver=solver, t_eval=out_t, load="constant", rows=rows,
                                 **opts)
            z[sl], zdot[sl], zddot[sl] = response.z, response.zdot, response.zddot
            z_now, v_now = response.end[0].copy(), response.end[1].copy()
            frac = np.array([0.0, 1.0])
            z_static[sl] = z_grav_out[p0] + frac[:, None] * (z_grav_out[p1] - z_grav_out[p0])
            omegas.append(response.omega[1:])
            steps += response.stats.steps
            eig += response.stats.eigensolves
            fac += response.stats.factorizations
            if bar is not None:
                bar.update(1)
            continue
        use_split = kind == "split"
        held = [held_states[j] for j in range(p0, p1)]
        held_t = mid_t[p0:p1]
        if use_split:
            # z = z_s + w with the quasi-static response z_s = K^-1 P (spline): the held
            # matrices then act on the small remainder w only; its load -M z_s'' (- C z_s')
            spline = CubicSpline(times_p, z_qs[p0 : p1 + 1], axis=0)

            # z_s, z_s' and z_s'' at every boundary and hold time of the piece, in one pass each
            b_at, b_rate, b_acc = cubic_samples(spline.x, spline.c, times_p, derivatives=2)
            _, h_rate, h_acc = cubic_samples(spline.x, spline.c, held_t, derivatives=2)

            def residual(st: StructureState, mode: tuple[FloatArray, FloatArray] | None, z_j: FloatArray | None,
                         load_w: FloatArray, rate_at: FloatArray) -> FloatArray:
                # the inertial part -M z_s'' given (`_inertial_loads`), the damping's added here
                if mode is not None and z_j is not None:  # the modal damping acts on the whole velocity
                    omega_j, phi_j = mode
                    mphi = st.M @ phi_j
                    load_w = load_w - mphi @ (2.0 * z_j * omega_j * (mphi.T @ rate_at))
                elif damping.modal_ratio > 0:  # the newmark solver: the modal ratio on every mode
                    omega_j, phi_j = mode if mode is not None else natural_modes([st])[0]
                    mphi = st.M @ phi_j
                    load_w = load_w - mphi @ (2.0 * damping.modal_ratio * omega_j * (mphi.T @ rate_at))
                return load_w

            b_states = states[p0 : p1 + 1]
            b_inertial, h_inertial = _inertial_loads(b_states, b_acc), _inertial_loads(held, h_acc)
            b_loads = [residual(st, modes[j], zetas[j], b_inertial[i], b_rate[i])
                       for i, (j, st) in enumerate(zip(range(p0, p1 + 1), b_states))]
            h_loads = [residual(st, held_modes[j], held_zeta[j], h_inertial[i], h_rate[i])
                       for i, (j, st) in enumerate(zip(range(p0, p1), held))]
            w0, wv0 = z_now - b_at[0], v_now - b_rate[0]
        else:
            b_loads = [states[j].P for j in range(p0, p1 + 1)]
            h_loads = [st.P for st in held]
            w0, wv0 = z_now, v_now
        b_mats = [
            SegmentMatrices.unchecked(M=states[j].M, K=states[j].K, P=b_loads[i], T=states[j].T, modes=modes[j], damping=zetas[j],
                            label=states[j].label)
            for i, j in enumerate(range(p0, p1 + 1))
        ]
        h_mats = [
            SegmentMatrices.unchecked(M=st.M, K=st.K, P=h_loads[i], T=st.T, modes=held_modes[j], damping=held_zeta[j], label=st.label,
                            omega_ends=ends_of(j))
            for i, (j, st) in enumerate(zip(range(p0, p1), held))
        ]
        callback = None
        if bar is not None:
            def callback(done: int, total: int) -> None:
                bar.update(1)
        response = integrate(
            _States(times_p, b_mats, h_mats), times_p, w0, wv0, solver=solver, t_eval=out_t, load=load, hold="midpoint",
            progress=callback, rows=rows, **opts
        )
        # z = z_s + w: z_s written straight into the outputs (the sample before the piece may
        # be its first: every row of the piece is overwritten), w added in place
        outputs = (z[sl], zdot[sl], zddot[sl]) if rows is None else (z[sl],)
        z_now, v_now = response.end[0].copy(), response.end[1].copy()
        if use_split:
            c_out = spline.c if rows is None else spline.c[:, :, rows]
            cubic_samples(spline.x, c_out, out_t, derivatives=len(outputs) - 1, out=outputs)
            # the next piece starts from the whole z = z_s + w at this piece's last sample
            at_end, rate_end = cubic_samples(spline.x, spline.c, out_t[-1:], derivatives=1)
            z_now += at_end[0]
            v_now += rate_end[0]
        else:
            for part in outputs:
                part[...] = 0.0
        for part, w_part in zip(outputs, (response.z, response.zdot, response.zddot)):
            part += w_part
        if p1 - p0 >= 2:
            sag = CubicSpline(times_p, z_grav_out[p0 : p1 + 1], axis=0)
            cubic_samples(sag.x, sag.c, out_t, out=(z_static[sl],))
        else:
            frac = (out_t - times_p[0]) / (times_p[-1] - times_p[0])
            z_static[sl] = z_grav_out[p0] + frac[:, None] * (z_grav_out[p1] - z_grav_out[p0])
        omegas.append(response.omega)
        steps += response.stats.steps
        eig += response.stats.eigensolves
        fac += response.stats.factorizations
        last_options = dict(response.options)
        for key in energy:
            energy[key] += float(response.options.get(key, 0.0))
        growth = max(growth, float(response.options.get("energy_growth_ratio", 0.0)))
    if bar is not None:
        bar.close()
    omega = np.vstack(omegas)
    if rows is None:
        elastic = ElasticFields({"z": z, "zdot": zdot, "zddot": zddot, "z_static": z_static})
        hosts: dict[str, FloatArray] = {}
    else:
        def again() -> dict[str, FloatArray]:  # the same run with every DOF and the rates
            return dict(_run(mechanism, case_obj, o, rigid=rigid, n_segments=n_seg, n_modes=n_modes, reactions=False,
                             cache=cache, progress=False, full=True).elastic)

        elastic, hosts = ElasticFields(make=again), {"z": z, "z_static": z_static}
    stats = SolverStats(
        steps=steps,
        factorizations=fac + len(seg_t),
        eigensolves=eig,
        wall_time_s=_time.perf_counter() - start,
        success=True,
        message=(
            f"KED {solver}: {len(seg_t) - 1} segments in {len(pieces)} piece(s), {structure.n_dof} DOF "
            f"({states[0].T.shape[1]} free), "
            f"structure {build_time:.3f} s"
        ),
    )
    run = KedRun(
        structure=structure,
        rigid=rigid,
        segment_times=seg_t,
        time=grid,
        elastic=elastic,
        hosts=hosts,
        host_rows=rows,
        end=(z_now, v_now),
        omega=omega,
        options={
            "flexible": list(structure.flexible_members + structure.flexible_cylinders),
            "solver": solver,
            "initial_state": initial_state if state_file is None else "state_file",
            "state_file": None if state_file is None else str(state_file),
            "n_segments": len(seg_t) - 1,
            "split": split,
            "load": load,
            "hold": hold,
            "frequencies": o.frequencies if drifting else "held",
            "acceleration_jumps_s": jump_times,
            "frame": frame,
            "geometric_stiffness": geometric,
            "centrifugal_softening": bool(centrifugal and geometric and frame == "co-rotated"),
            "segments_capped_by_grid": capped,
            "n_modes_kept": int(omega.shape[1]),
            "n_frequencies": o.n_frequencies,
            "damping": {"modal_ratio": damping.modal_ratio, "rayleigh_alpha_per_s": damping.rayleigh_alpha,
                        "rayleigh_beta_s": damping.rayleigh_beta,
                        "cylinder_N_s_per_m": {c.name: damping.cylinder_damping(c.name) for c in structure.cyl_flex}},
            "cylinder_damping_coupling": coupling,
            **energy,
            "energy_growth_ratio": growth,
            "energy_switch_ratio": energy["energy_switch_gain_J"] / energy["energy_load_work_J"] if energy["energy_load_work_J"] > 0 else 0.0,
            **{k: v for k, v in last_options.items() if k not in ("hold", "load") and not k.startswith("energy_")},
        },
        stats=stats,
        held=held_states,
        boundary=states,
        frames=frames[(case_obj.name, flex_key)],
    )
    return with_reactions(run) if reactions else run


def point_displacements(structure: InstantaneousStructure, q: FloatArray, z: FloatArray, point: str) -> FloatArray:
    """Elastic displacement (n_t, 2) m of a named point (its first carrier), from ``z``."""
    a = structure.point_att[point]
    if a < 0:
        return np.zeros((len(q), 2))
    return _attachment_displacements(structure, q, z, a)


def _attachment_displacements(structure: InstantaneousStructure, q: FloatArray, z: FloatArray, a: int) -> FloatArray:
    host = structure.att.host[a]
    if host[0] < 0:
        return np.zeros((len(q), 2))
    return _host_displacements(structure, q, z[:, host], a)


def _host_displacements(structure: InstantaneousStructure, q: FloatArray, z_host: FloatArray, a: int) -> FloatArray:
    """Attachment ``a``'s displacement (n_t, 2) m from its host's global ``(u, v, theta)`` (n_t, 3)."""
    body = int(structure.att.body[a])
    off = structure.att.offset[a]
    theta = q[:, 3 * body + 2]
    c, s = np.cos(theta), np.sin(theta)
    rx = c * off[0] - s * off[1]
    ry = s * off[0] + c * off[1]
    u = z_host[:, 0] - ry * z_host[:, 2]
    v = z_host[:, 1] + rx * z_host[:, 2]
    return np.stack([u, v], axis=1)


def output_attachments(structure: InstantaneousStructure) -> list[int]:
    """The attachments whose displacements a run reports: the named points' (their first
    carrier's) and the flexible cylinders' ends."""
    points = [int(structure.point_att[p]) for p in structure.mechanism.points]
    return points + [int(a) for a in structure.cyl_flex_base] + [int(a) for a in structure.cyl_flex_rod]


def _frames_of(run: KedRun) -> AttachmentFrames:
    if run.frames is not None:
        return run.frames
    if "frames" not in run._attached:
        run._attached["frames"] = attachment_frames(run.structure, run.rigid.q, output_attachments(run.structure))
    frames: AttachmentFrames = run._attached["frames"]
    return frames


def attachment_deviations(run: KedRun, field: str = "z") -> tuple[AttachmentFrames, FloatArray]:
    """The frames of ``run`` and the elastic displacements (n_rows, n_t, 2) m of their attachments
    (`output_attachments`) from ``field`` (``"z"``, ``"z_static"``...), kept on the run: only
    their host DOF triples are turned to global axes (the self-check needs nothing else of a run)."""
    frames = _frames_of(run)
    key = f"field:{field}"
    if key not in run._attached:
        corotated = run.options["frame"] == "co-rotated"
        if field in run._global:
            run._attached[key] = frames.displacements(run._global[field], False)
        elif field in run.hosts and run.host_rows is not None:
            columns = np.searchsorted(run.host_rows, frames.dofs)
            run._attached[key] = frames.displacements(run.hosts[field], corotated, columns=columns)
        else:
            run._attached[key] = frames.displacements(run.elastic[field], corotated)
    out: FloatArray = run._attached[key]
    return frames, out


def _row_of(frames: AttachmentFrames, stack: FloatArray, a: int) -> FloatArray:
    """Attachment ``a``'s displacements (n_t, 2) m in ``stack`` (zero where it has no host)."""
    row = frames.row.get(int(a))
    return stack[row] if row is not None else np.zeros((frames.n_t, 2))


def cylinder_elastic(run: KedRun) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Per flexible cylinder: (elongation m, spring force N, tension positive), each (n_t,)."""
    st, rigid = run.structure, run.rigid
    frames, moved = attachment_deviations(run)
    out = {}
    for i, cyl in enumerate(st.cyl_flex):
        base = rigid.point_position(cyl.base, cyl.base_body)
        rod = rigid.point_position(cyl.rod_end, cyl.rod_body)
        axis = rod - base
        length = np.linalg.norm(axis, axis=1)
        e = axis / length[:, None]
        ub = _row_of(frames, moved, int(st.cyl_flex_base[i]))
        ur = _row_of(frames, moved, int(st.cyl_flex_rod[i]))
        elong = np.sum(e * (ur - ub), axis=1)
        k = np.asarray(cyl.stiffness(length), dtype=float)
        out[cyl.name] = (elong, k * elong)
    return out


def to_result(run: KedRun, *, field_every: int = 1, fields: bool = True) -> SimulationResult:
    """Flatten a `KedRun` into a `SimulationResult` (method ``"ked"``; signals in the module
    docstring; the mesh fields, `flexdyn.ked.fields`, on every ``field_every``-th instant).
    ``fields=False`` leaves out what needs the section forces: the ``stress_vm_max`` signals and
    the mesh fields (a study that reports paths only)."""
    st, rigid = run.structure, run.rigid
    mech = st.mechanism
    signals: dict[str, FloatArray] = {}
    units: dict[str, str] = {}
    paths: dict[str, tuple[FloatArray, FloatArray]] = {}
    deviations, sags = point_deviations(run), point_deviations(run, "z_static")
    for point in mech.points:
        r = rigid.point_position(point)
        d, ds = deviations[point], sags[point]
        paths[point] = (r, d)
        signals[f"point:{point}"] = r + d
        signals[f"rigid_point:{point}"] = r
        signals[f"deviation:{point}"] = d
        signals[f"static_deviation:{point}"] = ds
        signals[f"dynamic_deviation:{point}"] = d - ds
        for kind in ("point", "rigid_point", "deviation", "static_deviation", "dynamic_deviation"):
            units[f"{kind}:{point}"] = "m"
    elastic = cylinder_elastic(run)
    for c in mech.cylinders:
        L = rigid.cylinder_length(c.name)
        if c.name in elastic:
            elong, F = elastic[c.name]
            L = L + elong
        else:  # a rigid cylinder: its constraint force, rigid plus elastic inertia
            F = run.reactions.get(f"cylinder_force:{c.name}", rigid.cylinder_force(c.name))
        signals[f"cylinder_length:{c.name}"] = L
        signals[f"cylinder_force:{c.name}"] = F
        signals[f"cylinder_pressure:{c.name}"] = np.where(F < 0, -F / c.piston_area, F / c.annulus_area)
        units.update({f"cylinder_length:{c.name}": "m", f"cylinder_force:{c.name}": "N", f"cylinder_pressure:{c.name}": "Pa"})
    forces = element_section_forces(st, rigid.q, run.z) if fields else np.zeros((len(run.time), 0, 6))  # (n_t, n_el, 6)
    el_vm = np.full(forces.shape[:2], np.nan)
    if fields and len(st.el_nodes):
        for member in st.flexible_members:
            sel = np.array([m == member for m in st.el_member])
            section = st.el_section[int(np.flatnonzero(sel)[0])]
            f = forces[:, sel, :].reshape(len(run.time), -1, 2, 3)
            vm = section_stresses(section, f).max_von_mises  # (n_t, n_el_m, 2)
            el_vm[:, sel] = vm.max(axis=2)
            signals[f"stress_vm_max:{member}"] = vm.reshape(len(run.time), -1).max(axis=1)
            units[f"stress_vm_max:{member}"] = "Pa"
    # joint forces and drive torques: rigid plus elastic inertia (flexdyn.ked.reactions)
    for name, value in run.reactions.items():
        if not name.startswith("cylinder_force:"):
            signals[name] = value
            units[name] = "N" if name.startswith("joint_force:") else "N m"
    # frequencies: each output sample takes its segment's structure
    seg_t = run.segment_times
    seg_of = np.clip(np.searchsorted(seg_t, run.time, side="right") - 1, 0, len(seg_t) - 2)
    n_freq = min(run.omega.shape[1], int(run.options.get("n_frequencies", 6)))
    for k in range(n_freq):
        signals[f"frequency:{k + 1}"] = run.omega[seg_of, k] / (2 * np.pi)
        units[f"frequency:{k + 1}"] = "Hz"
    meta = {
        "model": mech.name,
        "case": rigid.case.name,
        "end_effector": rigid.case.end_effector,
        "method": "ked",
        "n_dof": st.n_dof,
        "flexible_members": list(st.flexible_members),
        "flexible_cylinders": list(st.flexible_cylinders),
        "rigid_cylinders": list(st.rigid_cylinders),
        **run.options,
    }
    cyl_forces = {c.name: signals[f"cylinder_force:{c.name}"] for c in mech.cylinders}
    mesh = ked_fields(run, paths, forces, el_vm, cyl_forces, every=field_every) if fields else None
    return SimulationResult(method="ked", time=run.time, signals=signals, units=units, meta=meta, stats=run.stats, fields=mesh,
                            end_state=ked_part_states(st, _last_in_global_axes(run, "z"), _last_in_global_axes(run, "zdot")))


def _last_in_global_axes(run: KedRun, name: str) -> FloatArray:
    """``run``'s ``"z"`` or ``"zdot"`` at its last output instant, in global axes (the last row
    only: `KedRun.end` where the run has it)."""
    if name in run._global:
        return run._global[name][-1]
    if run.end is not None:
        last = run.end[0] if name == "z" else run.end[1]
    else:
        last = run.elastic[name][-1]
    if run.options["frame"] != "co-rotated":
        return last
    return to_global(run.structure, run.rigid.q[-1:], last[None])[0]


def point_deviations(run: KedRun, field: str = "z") -> dict[str, FloatArray]:
    """Elastic deviation (n_t, 2) m of every named point of the mechanism (``field = "z_static"``:
    its static sag), from `attachment_deviations`."""
    frames, moved = attachment_deviations(run, field)
    st = run.structure
    return {p: _row_of(frames, moved, int(st.point_att[p])) for p in st.mechanism.points}


def _level(run: KedRun) -> Level:
    """A self-check level of ``run``: its segments, deviations and dynamic deviations."""
    total, static = point_deviations(run), point_deviations(run, "z_static")
    return int(run.options["n_segments"]), total, {p: total[p] - static[p] for p in total}


#: the prepared instants the self-check may keep, in matrix entries (~1 GB): each instant holds
#: `INSTANT_MATRICES` (n_dof x n_dof) matrices (M, K, T, the modes) and a run of n segments
#: has 2 n instants; this caps the default refinement
MAX_INSTANT_VALUES = 120_000_000
INSTANT_MATRICES = 4


def run_ked_checked(
    mechanism: Mechanism,
    case: str | LoadCase | None = None,
    options: KedOptions | None = None,
    *,
    rigid: RigidMotion | None = None,
    cache: dict[str, Any] | None = None,
    progress: bool = False,
) -> KedRun:
    """`run_ked` with its self-check (`flexdyn.ked.selfcheck`): the run is compared with one of
    half the segments (same modes, same rigid motion) and the change of the named points'
    deviations estimates its error. With the default segments (``n_segments=None``) the segments
    are doubled until the estimate is within ``tolerance``; each doubling's half-segment twin is
    the run before it, whose instants it reuses (`segment_times`). ``check="error"`` raises
    `SolverError` if the estimate stays above the tolerance (naming the point, its member, the
    time and the remedy); ``"warn"`` returns the run marked unsuccessful (and warns); ``"off"``
    skips the check; ``"auto"`` (default) is ``"error"`` for the default segments and ``"warn"``
    for segments the caller chose (a sweep over a fixed segment count keeps its rows, each
    marked) or when the memory budget of the prepared instants (`MAX_INSTANT_VALUES`) caps the
    refinement. Joint forces (``reactions``) are computed
    for the returned run only. ``cache``: a dict kept by the caller across runs on the same
    rigid motion (structures and prepared instants are shared; several flexibility choices or
    initial states of one case then build each instant once)."""
    o = options if options is not None else KedOptions()
    n_segments, tolerance, check = o.n_segments, o.tolerance, o.check
    check_given = check
    if check == "auto":
        check = "error" if n_segments is None else "warn"
    case_obj = case if isinstance(case, LoadCase) else mechanism.case(case)
    if rigid is None:
        rigid = solve_rigid_motion(mechanism, case_obj.name, progress=progress)
    if len(rigid.time) < 2:
        raise ModelError(f"KED: case '{case_obj.name}' has {len(rigid.time)} time samples; need at least 2")
    n_dof_guess = 3 * len(mechanism.bodies)  # a lower bound until the structure is built
    # the runs share the structure and the prepared instants: the boundaries and middles of n
    # segments are the boundaries of 2 n (`segment_times`)
    shared: dict[str, Any] = {} if cache is None else cache
    n_dof = n_dof_guess

    def budget() -> int:  # segments whose prepared instants fit the memory budget
        return max(1, MAX_INSTANT_VALUES // (INSTANT_MATRICES * max(n_dof, 1) ** 2 * 2))

    n_modes = o.n_modes

    def run_at(n: int) -> KedRun:
        nonlocal n_dof
        out = _run(mechanism, case_obj, o, rigid=rigid, n_segments=n, n_modes=n_modes, reactions=False,
                   cache=shared, progress=progress, full=False)
        n_dof = out.structure.n_dof
        return out

    n_first = n_segments if n_segments is not None else segments_for_motion(rigid, o.max_rotation)
    run = run_at(min(int(n_first), budget()) if n_segments is None else int(n_first))
    capped = n_segments is None and int(n_first) > budget()
    run.options["segments_capped_by_grid"] = capped
    if check != "off":
        if o.solver == "modal" and n_modes is None:
            # the same modes in every run: the change is the segments' alone
            n_modes = int(run.options["n_modes_kept"])
        carriers = {p: (c[0] if (c := mechanism.carriers(p)) else "ground") for p in mechanism.points}
        n = int(run.options["n_segments"])
        # three levels N, N/2, N/4 give the observed order (flexdyn.ked.selfcheck); the coarser
        # levels' instants are the finer ones' (`segment_times`)
        levels = [_level(run)]
        half, quarter = max(1, int(n_first) // 2), int(n_first) // 4
        for m in (half, quarter) if 1 <= quarter < half else (half,):
            levels.append(_level(run_at(m)))
        while True:
            estimate = estimate_run_error(levels, run.time, carriers, tolerance=tolerance)
            if estimate.ok or n_segments is not None:
                break
            if 2 * int(n_first) > budget():
                capped = True
                break
            n_first *= 2
            run = run_at(int(n_first))
            levels = [_level(run)] + levels[:2]
        run.options.update(estimate.as_meta())
        run.options["check"] = check
        run.options["segments_capped_by_grid"] = capped
        if not estimate.ok:
            message = estimate.failure_message(capped)
            if capped and check_given == "auto":  # the sample budget, not KED, is what limits it
                check = "warn"
            if check == "error":
                raise SolverError(message, time=estimate.time_s)
            run.stats.success = False
            run.stats.message = f"{run.stats.message}; {message}"
            warnings.warn(message, RuntimeWarning, stacklevel=3)
        else:
            run.stats.message = f"{run.stats.message}; estimated error {100 * estimate.value:.2g} % of the peak {estimate.quantity}"
    return with_reactions(run) if o.reactions else run


def simulate_ked(
    mechanism: Mechanism,
    case: str | LoadCase | None = None,
    options: KedOptions | None = None,
    *,
    rigid: RigidMotion | None = None,
    cache: dict[str, Any] | None = None,
    progress: bool = False,
) -> SimulationResult:
    """Kineto-elastodynamic (KED) response of a planar mechanism in a load case.

    Parameters
    ----------
    mechanism, case
        The model and the load case (name, object, or ``None`` for the only one).
    options
        `flexdyn.ked.options.KedOptions` (flexible parts, solver, start, segments, damping,
        self-check, outputs...; default `KedOptions()`), validated when made.
    rigid
        A precomputed `RigidMotion` of the same mechanism and case (reused across flexibility
        choices); its time grid is the output grid.
    cache
        A dict kept across runs on the same ``rigid`` motion: they share the structures and the
        prepared instants (`run_ked_checked`).
    progress
        Show a tqdm progress bar.

    Returns
    -------
    SimulationResult
        Method ``"ked"``; signals in the module docstring; ``meta["error_estimate"]`` and the
        energy ledger of the divergence watch (`flexdyn.ked.energy`).
    """
    o = options if options is not None else KedOptions()
    run = run_ked_checked(mechanism, case, o, rigid=rigid, cache=cache, progress=progress)
    return to_result(run, fields=o.fields)


def frequencies_along_motion(
    mechanism: Mechanism,
    case: str | LoadCase | None = None,
    *,
    flexible: str | Sequence[str] = "all",
    n_samples: int = 50,
    n_modes: int = 6,
    rigid: RigidMotion | None = None,
    frame: Frame = "co-rotated",
    geometric: bool = True,
    centrifugal: bool = True,
) -> tuple[FloatArray, dict[str, FloatArray], FloatArray]:
    """Natural frequencies of the instantaneous structure along a load case's motion.

    Returns
    -------
    times
        (n,) s, ``n_samples`` instants spread over the rigid grid.
    lengths
        Cylinder name -> pin-to-pin length at those instants, (n,) m (to plot against stroke).
    frequencies
        (n, n_modes) Hz, ascending per instant.

    For ``flexdyn modes MODEL --case NAME --along-motion``.
    """
    case_obj = case if isinstance(case, LoadCase) else mechanism.case(case)
    if rigid is None:
        rigid = solve_rigid_motion(mechanism, case_obj.name)
    structure = build_structure(mechanism, case_obj, flexible)
    n_t = len(rigid.time)
    idx = np.unique(np.round(np.linspace(0, n_t - 1, max(2, min(n_samples, n_t)))).astype(np.int64))
    with single_blas_thread(structure.n_dof <= 1000):
        states = prepared_states(structure, rigid, idx, frame=frame, geometric=geometric, centrifugal=centrifugal)
        _, _, _, modes = static_responses_and_modes(states)
    r = modes[0][0].shape[0]
    if not 1 <= n_modes <= r:
        raise ModelError(f"KED: n_modes = {n_modes} must lie in [1, {r}] (the structure's free DOFs)")
    freqs = np.array([m[0][:n_modes] for m in modes]) / (2 * np.pi)
    lengths = {c.name: rigid.cylinder_length(c.name)[idx] for c in mechanism.cylinders}
    return rigid.time[idx], lengths, freqs

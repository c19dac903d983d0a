"""The planar engine's time steps, compiled: many generalized-alpha steps in one numba call.

`flexdyn.nonlinear.integrator` takes each step in Python: on the benchmark mechanisms
(16 elements, ~60 unknowns) a Newton iteration there costs ~70 us, almost all of it the
overhead of ~40 small numpy calls, while its arithmetic is a few microseconds. This module runs
the same step (`integrator._step`: predictor, modified Newton with the same acceptance,
contraction and refresh rules, the same scaled constraint rows) inside one compiled loop over a
batch of steps, with the residual (`kernels2d`), the iteration matrix assembled straight into
band storage and factorised by `banded` (unknowns in reverse Cuthill-McKee order). The signals
(prescribed angles, constraint targets, torques, load scales) are evaluated for the whole batch
in Python beforehand; they depend on time only.

`integrator.integrate` calls `CompiledSteps2D.run` for batches of steps; a step the compiled
loop cannot finish (Newton fails, a singular matrix) is handed back and taken by the Python step
with its halvings. Every planar feature is compiled: beams with stiffness-proportional damping,
rigid bodies, point masses, every constraint, torques, loads, mass-proportional damping and the
compliant cylinders (their k(l_p), l_p and damping per step evaluated with the signals). The tests check that
both paths give the same trajectories to round-off (docs/decisions.md, "compiled planar steps").
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from flexdyn.nonlinear import banded, kernels2d
from flexdyn.nonlinear.system2d import spring_stiffness
from flexdyn.nonlinear.integrator import CONTRACTION_LIMIT, GeneralizedAlpha, NewtonSettings, _State
from flexdyn.results import SolverStats

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_jit = numba.njit(cache=True, nogil=True)

@_jit
def _band_add(AB: FloatArray, perm: IntArray, kv: int, bw: int, i: int, j: int, v: float) -> bool:  # pragma: no cover
    pi = perm[i]
    pj = perm[j]
    if abs(pi - pj) > bw:
        return False
    AB[kv + pi - pj, pj] += v
    return True


@_jit
def _evaluate(q: FloatArray, v: FloatArray, vdot: FloatArray, lam: FloatArray, j: int, model: Any, springs: Any,
              r: FloatArray, g: FloatArray, G: FloatArray, Kvals: FloatArray, Cvals: FloatArray, gs: FloatArray,
              Gs: FloatArray, Ns: FloatArray, work_g: FloatArray, work_G: FloatArray, tangent: bool
              ) -> tuple[int, int]:  # pragma: no cover - compiled
    """Residual on the free DOFs into ``r``, constraints into ``g``/``G``; with ``tangent`` the
    element stiffness and damping tangents into ``Kvals``/``Cvals``. The compliant cylinders
    (`System2D.spring_forces`): lengths ``gs``, their gradients ``Gs`` and forces ``Ns``.
    Returns the numbers of Hessian triplets of the constraints and of the cylinders (in the
    buffers of ``model`` and ``springs``)."""
    (free, fmap, conn, L0, EA, GA, EI, m_ptr, m_idx, m_val, alpha, f_grav, tq_b, tq_a, tq_vals, ld_node, ld_off,
     ld_force, ld_mom, ld_scale, ckind, cnodes, coffs, cvecs, crefs, crows, ctarget, hr, hc, hv) = model
    (beta, skind, snodes, soffs, svecs, srefs, srows, szero, sk, slp, slpd, sc, shr, shc, shv) = springs
    n = q.shape[0]
    F = np.zeros(n)
    if conn.shape[0]:
        kernels2d.beam_forces(q, conn, L0, EA, GA, EI, F, v, beta)
        if tangent:
            kernels2d.beam_tangent(q, conn, L0, EA, GA, EI, fmap, np.zeros((1, 1)), Kvals, False, Cvals, beta)
    nsh = 0
    if skind.shape[0]:
        # N = k(l_p) (l - l_p) + c (l' - l_p') along the gradient of the length l
        Gs[:, :] = 0.0
        kernels2d.constraints(q, Ns, skind, snodes, soffs, svecs, srefs, srows, szero, gs, Gs, shr, shc, shv, False)
        for i in range(skind.shape[0]):
            N = sk[j, i] * (gs[i] - slp[j, i])
            if sc[j, i] > 0.0:
                rate = 0.0
                for d in range(n):
                    rate += Gs[i, d] * v[d]
                N += sc[j, i] * (rate - slpd[j, i])
            Ns[i] = N
            for d in range(n):
                F[d] += N * Gs[i, d]
        if tangent:  # N d2l/dq2: the distance constraint's Hessian with the forces as multipliers
            work_G[:, :] = 0.0
            nsh = kernels2d.constraints(q, Ns, skind, snodes, soffs, svecs, srefs, srows, szero, work_g, work_G, shr,
                                        shc, shv, True)
    for i in range(n):  # + M vdot (+ alpha M v) - gravity
        s = 0.0
        for p in range(m_ptr[i], m_ptr[i + 1]):
            s += m_val[p] * (vdot[m_idx[p]] + alpha * v[m_idx[p]])
        F[i] += s - f_grav[i]
    for k in range(tq_b.shape[0]):
        F[tq_b[k]] -= tq_vals[j, k]
        if tq_a[k] >= 0:
            F[tq_a[k]] += tq_vals[j, k]
    for k in range(ld_node.shape[0]):
        i = 3 * ld_node[k]
        s = ld_scale[j, k]
        c = math.cos(q[i + 2])
        sn = math.sin(q[i + 2])
        rx = c * ld_off[k, 0] - sn * ld_off[k, 1]
        ry = sn * ld_off[k, 0] + c * ld_off[k, 1]
        F[i] -= s * ld_force[k, 0]
        F[i + 1] -= s * ld_force[k, 1]
        F[i + 2] -= s * (ld_mom[k] + rx * ld_force[k, 1] - ry * ld_force[k, 0])
    nh = 0
    if g.shape[0]:
        G[:, :] = 0.0
        nh = kernels2d.constraints(q, lam, ckind, cnodes, coffs, cvecs, crefs, crows, ctarget[j], g, G, hr, hc, hv, tangent)
        for k in range(g.shape[0]):
            lk = lam[k]
            if lk != 0.0:
                for i in range(n):
                    F[i] += G[k, i] * lk
    for i in range(free.shape[0]):
        r[i] = F[free[i]]
    return nh, nsh


@_jit
def _assemble(AB: FloatArray, perm: IntArray, bw: int, model: Any, springs: Any, Kvals: FloatArray, Cvals: FloatArray,
              G: FloatArray, Gs: FloatArray, j: int, nh: int, nsh: int, bp: float, gp: float, nu: int
              ) -> bool:  # pragma: no cover - compiled
    """[[M (1 + gp alpha) + bp (K + H) + gp C, G^T], [G, 0]] on the unknowns into band storage."""
    (free, fmap, conn, L0, EA, GA, EI, m_ptr, m_idx, m_val, alpha, f_grav, tq_b, tq_a, tq_vals, ld_node, ld_off,
     ld_force, ld_mom, ld_scale, ckind, cnodes, coffs, cvecs, crefs, crows, ctarget, hr, hc, hv) = model
    (beta, skind, snodes, soffs, svecs, srefs, srows, szero, sk, slp, slpd, sc, shr, shc, shv) = springs
    AB[:, :] = 0.0
    kv = 2 * bw
    ok = True
    cm = 1.0 + gp * alpha
    for i in range(free.shape[0]):
        di = free[i]
        for p in range(m_ptr[di], m_ptr[di + 1]):
            fj = fmap[m_idx[p]]
            if fj < nu:
                ok &= _band_add(AB, perm, kv, bw, i, fj, cm * m_val[p])
    for e in range(conn.shape[0]):
        for a in range(6):
            fa = fmap[3 * conn[e, a // 3] + a % 3]
            if fa >= nu:
                continue
            for b in range(6):
                fb = fmap[3 * conn[e, b // 3] + b % 3]
                if fb < nu:
                    ok &= _band_add(AB, perm, kv, bw, fa, fb, bp * Kvals[e, a, b] + gp * Cvals[e, a, b])
    for k in range(nh):
        fa = fmap[hr[k]]
        fb = fmap[hc[k]]
        if fa < nu and fb < nu:
            ok &= _band_add(AB, perm, kv, bw, fa, fb, bp * hv[k])
    dofs = np.empty(6, dtype=np.int64)
    for i in range(skind.shape[0]):  # (bp k + gp c) grad grad^T of each cylinder
        nd = 0
        for d in range(Gs.shape[1]):
            if Gs[i, d] != 0.0 and fmap[d] < nu and nd < 6:
                dofs[nd] = d
                nd += 1
        w = bp * sk[j, i] + gp * sc[j, i]
        for a in range(nd):
            for b in range(nd):
                ok &= _band_add(AB, perm, kv, bw, fmap[dofs[a]], fmap[dofs[b]], w * Gs[i, dofs[a]] * Gs[i, dofs[b]])
    for k in range(nsh):
        fa = fmap[shr[k]]
        fb = fmap[shc[k]]
        if fa < nu and fb < nu:
            ok &= _band_add(AB, perm, kv, bw, fa, fb, bp * shv[k])
    for k in range(G.shape[0]):
        for d in range(G.shape[1]):
            val = G[k, d]
            fd = fmap[d]
            if val != 0.0 and fd < nu:
                ok &= _band_add(AB, perm, kv, bw, nu + k, fd, val)
                ok &= _band_add(AB, perm, kv, bw, fd, nu + k, val)
    return ok


@_jit
def _configure(q: FloatArray, a_base: FloatArray, dq_base: FloatArray, v_base: FloatArray, vdot1: FloatArray, c: float,
               hhb: float, hg: float, fixed: IntArray, q_fixed: FloatArray, pres: IntArray, pres_now: FloatArray,
               a1: FloatArray, q1: FloatArray, v1: FloatArray) -> None:  # pragma: no cover - compiled
    """The step's configuration and velocity from the accelerations ``vdot1`` (the scheme's
    update), supports and prescribed angles imposed (`System2D.impose`)."""
    for i in range(q.shape[0]):
        a1[i] = a_base[i] + c * vdot1[i]
        q1[i] = q[i] + dq_base[i] + hhb * a1[i]
        v1[i] = v_base[i] + hg * a1[i]
    for k in range(fixed.shape[0]):
        q1[fixed[k]] = q_fixed[k]
        v1[fixed[k]] = 0.0
        vdot1[fixed[k]] = 0.0
    for k in range(pres.shape[0]):
        q1[pres[k]] = pres_now[k, 0]
        v1[pres[k]] = pres_now[k, 1]
        vdot1[pres[k]] = pres_now[k, 2]


@_jit
def run_steps(times: FloatArray, scheme: FloatArray, ints: IntArray, state: FloatArray, q: FloatArray, v: FloatArray,
              vdot: FloatArray, a: FloatArray, lam: FloatArray, vdot_prev: FloatArray, lam_prev: FloatArray,
              AB: FloatArray, ipiv: IntArray, perm: IntArray, scale_u: FloatArray, fixed: IntArray, q_fixed: FloatArray,
              pres: IntArray, pres_vals: FloatArray, model: Any, springs: Any, rec: IntArray, Q: FloatArray, V: FloatArray,
              VD: FloatArray, LAM: FloatArray, counters: IntArray) -> int:  # pragma: no cover - compiled
    """Take the steps to ``times`` (s) from the state (``state`` = [t, h_prev, have_prev,
    have_lu, lu_h, lu_age]; q, v, vdot, a, lam, vdot_prev, lam_prev updated in place);
    ``scheme`` = [alpha_m, alpha_f, gamma, beta, tol, modified_tol_factor], ``ints`` =
    [max_iterations, reuse_steps, min_iterations, bandwidth]. Steps with ``rec[j] >= 0`` are
    stored at that row of Q, V, VD, LAM. ``counters`` += [iterations, factorisations, steps].
    Returns the number of steps taken: fewer than ``len(times)`` when a step failed (the state
    is then the one before it)."""
    am, af, gam, bet, tol, mtf = scheme[0], scheme[1], scheme[2], scheme[3], scheme[4], scheme[5]
    max_it, reuse, min_it, bw = ints[0], ints[1], ints[2], ints[3]
    free = model[0]
    nu = free.shape[0]
    m = lam.shape[0]
    N = nu + m
    n = q.shape[0]
    r = np.zeros(nu)
    g = np.zeros(m)
    G = np.zeros((m, n))
    Kvals = np.zeros((max(model[2].shape[0], 1), 6, 6))
    Cvals = np.zeros_like(Kvals)
    ns = springs[1].shape[0]
    gs = np.zeros(ns)
    Gs = np.zeros((ns, n))
    Ns = np.zeros(ns)
    work_g = np.zeros(ns)
    work_G = np.zeros((ns, n))
    rhs = np.zeros(N)
    b = np.zeros(N)
    vdot1 = np.zeros(n)
    lam1 = np.zeros(m)
    q1 = np.zeros(n)
    v1 = np.zeros(n)
    a1 = np.zeros(n)
    a_base = np.zeros(n)
    v_base = np.zeros(n)
    dq_base = np.zeros(n)
    c = (1.0 - af) / (1.0 - am)
    for j in range(times.shape[0]):
        t1 = times[j]
        h = t1 - state[0]
        gp = h * gam * c
        bp = h * h * bet * c
        if state[2] > 0.0 and state[1] > 0.0:
            ratio = h / state[1]
            for i in range(n):
                vdot1[i] = vdot[i] + ratio * (vdot[i] - vdot_prev[i])
            for i in range(m):
                lam1[i] = lam[i] + ratio * (lam[i] - lam_prev[i])
        else:
            vdot1[:] = vdot
            lam1[:] = lam
        for i in range(n):
            a_base[i] = (af * vdot[i] - am * a[i]) / (1.0 - am)
            v_base[i] = v[i] + h * (1.0 - gam) * a[i]
            dq_base[i] = h * v[i] + h * h * (0.5 - bet) * a[i]
        hhb = h * h * bet
        hg = h * gam
        if state[3] > 0.0 and (abs(state[4] - h) > 1e-12 * h or state[5] >= reuse):
            state[3] = 0.0
        have_lu = state[3] > 0.0
        prev_err = math.inf
        full_newton = reuse == 0
        done = False
        for it in range(max_it):
            _configure(q, a_base, dq_base, v_base, vdot1, c, hhb, hg, fixed, q_fixed, pres, pres_vals[j], a1, q1, v1)
            need_tangent = not have_lu
            nh, nsh = _evaluate(q1, v1, vdot1, lam1, j, model, springs, r, g, G, Kvals, Cvals, gs, Gs, Ns, work_g,
                                work_G, need_tangent)
            counters[0] += 1
            res = 0.0
            for i in range(nu):
                rhs[i] = -r[i]
                res += r[i] * r[i]
            gg = 0.0
            for k in range(m):
                rhs[nu + k] = -g[k] / bp
                gg += g[k] * g[k]
            if not math.isfinite(res + gg):
                return j
            if need_tangent:
                if not _assemble(AB, perm, bw, model, springs, Kvals, Cvals, G, Gs, j, nh, nsh, bp, gp, nu):
                    raise RuntimeError("stepper2d: an iteration-matrix entry lies outside the band")
                if banded.band_factor(AB, N, bw, bw, ipiv) != 0:
                    state[3] = 0.0
                    return j
                counters[1] += 1
                state[3] = 1.0
                state[4] = h
                state[5] = 0.0
                have_lu = True
            for i in range(N):
                b[perm[i]] = rhs[i]
            banded.band_solve(AB, N, bw, bw, ipiv, b)
            err = 0.0
            for i in range(nu):
                e = abs(b[perm[i]]) * bp / scale_u[i]
                if e > err or not math.isfinite(e):
                    err = e
            if not math.isfinite(err):
                return j
            accept = err <= (tol if need_tangent else mtf * tol) and it + 1 >= min_it
            poor = (not accept) and (not need_tangent) and it >= 1 and err > CONTRACTION_LIMIT * prev_err
            if poor:  # discard the increment; full Newton from the same point
                full_newton = True
                have_lu = False
                state[3] = 0.0
                continue
            for i in range(nu):
                vdot1[free[i]] += b[perm[i]]
            for k in range(m):
                lam1[k] += b[perm[nu + k]]
            if accept:
                _configure(q, a_base, dq_base, v_base, vdot1, c, hhb, hg, fixed, q_fixed, pres, pres_vals[j], a1, q1, v1)
                for i in range(n):
                    a[i] = a_base[i] + c * vdot1[i]
                vdot_prev[:] = vdot
                lam_prev[:] = lam
                q[:] = q1
                v[:] = v1
                vdot[:] = vdot1
                lam[:] = lam1
                state[0] = t1
                state[1] = h
                state[2] = 1.0
                state[5] += 1.0
                if it >= 4:
                    state[3] = 0.0
                counters[2] += 1
                if rec[j] >= 0:
                    Q[rec[j]] = q
                    V[rec[j]] = v
                    VD[rec[j]] = vdot
                    LAM[rec[j]] = lam
                done = True
                break
            if full_newton:
                have_lu = False
                state[3] = 0.0
            prev_err = err
        if not done:
            return j
    return times.shape[0]


class CompiledSteps2D:
    """Batches of compiled planar steps for `integrator.integrate` (a `System2D`)."""

    def __init__(self, system: Any) -> None:
        s = system
        self.system = s
        nf = len(s.free)
        self.nu, self.m, self.n = nf, s.n_con, s.n_tan
        Mc = sp.csr_matrix(s.mass)
        Mc.eliminate_zeros()
        self.hbuf = tuple(np.array(b, copy=True) for b in s._h_buffers)
        self.static_model = (
            s.free.astype(np.int64), s.free_map, s.conn, s.L0, s.EA, s.GA, s.EI,
            Mc.indptr.astype(np.int64), Mc.indices.astype(np.int64), Mc.data.astype(float), float(s.model.rayleigh_alpha),
            s.f_gravity, np.asarray([t[0] for t in s.torques], dtype=np.int64),
            np.asarray([t[1] for t in s.torques], dtype=np.int64),
        )
        loads = s._loads
        self.load_model = (
            np.asarray([ld[0] for ld in loads], dtype=np.int64),
            np.asarray([ld[1] for ld in loads], dtype=float).reshape(-1, 2),
            np.asarray([ld[2][:2] for ld in loads], dtype=float).reshape(-1, 2),
            np.asarray([ld[3] for ld in loads], dtype=float),
        )
        self.con_model = (s.con_kind, s.con_nodes, s.con_offs, s.con_vecs, s.con_refs, s.con_rows)
        ns = len(s.springs)
        self.spring_table = (*s.spring_table, np.zeros(ns))  # + the zero targets
        cap = max(38 * ns, 1)
        self.spring_buffers = (np.zeros(cap, dtype=np.int64), np.zeros(cap, dtype=np.int64), np.zeros(cap))
        self.perm, self.bw = self._ordering()
        N = nf + self.m
        self.AB = np.zeros((3 * self.bw + 1, N))
        self.ipiv = np.zeros(N, dtype=np.int64)
        self.lu_state = np.zeros(3)  # have_lu, h, age: kept between batches like the Python cache
        self.scale_u = s.dof_scale[s.free].astype(float)
        self.fixed = s.fixed_dofs.astype(np.int64)
        self.q_fixed = np.asarray(s._q_fixed, dtype=float)
        self.pres = s.pres_dofs.astype(np.int64)

    def _ordering(self) -> tuple[IntArray, int]:
        """Band ordering of the unknowns [free DOFs, constraint rows] from the pattern of the
        iteration matrix: mass, element blocks, and each constraint row with (and the Hessian
        among) the DOFs of the nodes it touches."""
        s, nu = self.system, self.nu
        fmap = s.free_map  # eliminated DOFs map to nu: dropped below
        rows: list[IntArray] = []
        cols: list[IntArray] = []
        Mc = sp.coo_matrix(s.mass)
        rows.append(fmap[Mc.row])
        cols.append(fmap[Mc.col])
        if len(s.conn):
            fe = fmap[s.edofs]
            rows.append(np.repeat(fe, 6, axis=1).ravel())
            cols.append(np.tile(fe, (1, 6)).ravel())
        con_r: list[IntArray] = []
        con_c: list[IntArray] = []
        for nb_, na_ in self.spring_table[1]:  # a cylinder couples the DOFs of its two nodes
            dofs = np.concatenate([fmap[3 * nd + np.arange(3)] for nd in (nb_, na_) if nd >= 0])
            dofs = dofs[dofs < nu]
            rows.append(np.repeat(dofs, len(dofs)))
            cols.append(np.tile(dofs, len(dofs)))
        for k in range(len(s.con_kind)):
            dofs = np.concatenate([fmap[3 * nd + np.arange(3)] for nd in s.con_nodes[k] if nd >= 0])
            dofs = dofs[dofs < nu]
            rows.append(np.repeat(dofs, len(dofs)))
            cols.append(np.tile(dofs, len(dofs)))
            for rr in range(2 if s.con_kind[k] == kernels2d.PIN else 1):
                con_r.append(np.full(len(dofs), nu + int(s.con_rows[k]) + rr))
                con_c.append(dofs)
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        keep = (r < nu) & (c < nu)
        r, c = r[keep], c[keep]
        if con_r:
            cr, cc = np.concatenate(con_r), np.concatenate(con_c)
            r, c = np.concatenate((r, cr, cc)), np.concatenate((c, cc, cr))
        N = nu + self.m
        return banded.band_ordering(r, c, N)

    def _spring_laws(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Per step and cylinder: stiffness k(l_p), l_p, l_p' and damping coefficient, as
        `System2D.spring_forces` takes them (they depend on time only)."""
        s = self.system
        shape = (len(times), len(s.springs))
        k, lp, lpd, c = (np.zeros(shape) for _ in range(4))
        beta = s.model.rayleigh_beta
        for i, (cy, *_, L0) in enumerate(s.springs):
            if cy.length is not None:
                jet = cy.length.evaluate(times)
                lp[:, i], lpd[:, i] = jet[0], jet[1]
            else:
                lp[:, i] = L0
            k[:, i] = spring_stiffness(cy, lp[:, i])
            c[:, i] = cy.damping + beta * k[:, i]
        return k, lp, lpd, c

    def run(self, ga: GeneralizedAlpha, st: _State, times: FloatArray, record: NDArray[np.bool_],
            newton: NewtonSettings, stats: SolverStats) -> tuple[int, _State, list[tuple[float, Any, FloatArray, FloatArray, FloatArray]]]:
        """Steps to ``times`` from ``st``; returns the steps taken, the state and the recorded
        (t, q, v, vdot, lam) of the steps flagged in ``record``."""
        s = self.system
        nb = len(times)
        pres_vals = np.zeros((nb, len(s.prescribed), 3))
        for k, (_, th0, sig, _) in enumerate(s.prescribed):
            f, df, ddf = sig.evaluate(times)
            pres_vals[:, k, 0] = th0 + f
            pres_vals[:, k, 1] = df
            pres_vals[:, k, 2] = ddf
        tq_vals = np.zeros((nb, len(s.torques)))
        for k, (_, _, sig, _) in enumerate(s.torques):
            tq_vals[:, k] = sig.evaluate(times)[0]
        ld_scale = np.ones((nb, len(s._loads)))
        for k, ld in enumerate(s._loads):
            if ld[4] is not None:
                ld_scale[:, k] = ld[4].evaluate(times)[0]
        ctarget = np.zeros((nb, len(s.con_kind)))
        for k, sig in s.con_signals:
            ctarget[:, k] = sig.evaluate(times)[0]
        model = (*self.static_model, tq_vals, *self.load_model, ld_scale, *self.con_model, ctarget, *self.hbuf)
        springs = (float(s.model.rayleigh_beta), *self.spring_table, *self._spring_laws(times), *self.spring_buffers)
        rec = np.full(nb, -1, dtype=np.int64)
        rec[record] = np.arange(int(np.count_nonzero(record)))
        n_rec = int(np.count_nonzero(record))
        Q, V, VD = (np.zeros((n_rec, self.n)) for _ in range(3))
        LAM = np.zeros((n_rec, self.m))
        have_prev = st.vdot_prev is not None and st.lam_prev is not None
        state = np.array([st.t, st.h_prev, 1.0 if have_prev else 0.0, *self.lu_state])
        q, v, vdot, a, lam = (np.array(x, dtype=float, copy=True) for x in (st.q, st.v, st.vdot, st.a, st.lam))
        vdot_prev = np.array(st.vdot_prev if have_prev else vdot, dtype=float, copy=True)
        lam_prev = np.array(st.lam_prev if have_prev else lam, dtype=float, copy=True)
        scheme = np.array([ga.alpha_m, ga.alpha_f, ga.gamma, ga.beta, newton.tol, newton.modified_tol_factor])
        ints = np.array([newton.max_iterations, newton.reuse_steps, newton.min_iterations, self.bw], dtype=np.int64)
        counters = np.zeros(3, dtype=np.int64)
        done = int(run_steps(np.asarray(times, dtype=float), scheme, ints, state, q, v, vdot, a, lam, vdot_prev, lam_prev,
                             self.AB, self.ipiv, self.perm, self.scale_u, self.fixed, self.q_fixed, self.pres, pres_vals,
                             model, springs, rec, Q, V, VD, LAM, counters))
        stats.newton_iterations += int(counters[0])
        stats.factorizations += int(counters[1])
        stats.steps += int(counters[2])
        self.lu_state[:] = state[3:]
        if done < nb:
            self.lu_state[0] = 0.0  # the Python step takes over with its own matrix
        n_ok = int(np.count_nonzero(record[:done]))
        recs = [(float(times[np.flatnonzero(record)[i]]), Q[i].copy(), V[i].copy(), VD[i].copy(), LAM[i].copy())
                for i in range(n_ok)]
        new = _State(t=float(state[0]), q=q, v=v, vdot=vdot, a=a, lam=lam, h_prev=float(state[1]),
                     vdot_prev=vdot_prev if state[2] > 0 else None, lam_prev=lam_prev if state[2] > 0 else None)
        return done, new, recs

"""KED's per-instant preparation, rewritten for speed, against the formulas it replaced.

The forging study's numbers move by up to 4.5e-6 (relative) when only the round-off of the
eigen-solutions changes (a triangular inverse by LAPACK's trtri instead of an LU inverse: the
self-check's error estimates difference nearly equal runs). So these rewrites must be the same
arithmetic, and the tests compare them bit for bit (``assert_array_equal``), not to a tolerance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexdyn.ked.corotation import triple_bodies
from flexdyn.ked.geometric import centrifugal_softening_along
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import prepared_states, run_ked
from flexdyn.ked.structure import build_structure
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.rigid import solve_rigid_motion

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FIELDS = ("M", "K", "T", "P", "P_gravity", "P_external", "cylinder_stiffness", "C")


@pytest.fixture(scope="module")
def forging():
    mech = load_mechanism(EXAMPLES / "forging_dds.toml")
    return mech, solve_rigid_motion(mech, "lifting")


def _same(a, b) -> None:
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        if x is None or y is None:
            assert x is None and y is None, f
        else:
            np.testing.assert_array_equal(x, y, err_msg=f)
    assert a.label == b.label


@pytest.mark.parametrize("frame", ["co-rotated", "global"])
def test_seed_structure_made_like_the_geometric_one_is_it_bit_for_bit(forging, frame) -> None:
    """Without the geometric stiffness only K differs: the seed's structure made ``like`` the
    geometric one (K assembled alone, M, T and loads taken over) is the one assembled from
    scratch, every entry equal, dashpots included."""
    mech, rigid = forging
    s = build_structure(mech, mech.case("lifting"), "all")
    rows = np.arange(0, len(rigid.time), 9)
    dash = np.full(len(s.cyl_flex), 2.0e4)
    geo = prepared_states(s, rigid, rows, frame=frame, geometric=True, cylinder_damping=dash)
    seed = prepared_states(s, rigid, rows, frame=frame, geometric=False, cylinder_damping=dash)
    like = prepared_states(s, rigid, rows, frame=frame, geometric=False, cylinder_damping=dash, like=geo)
    assert len(like) == len(seed) == len(rows)
    for a, b in zip(seed, like):
        _same(a, b)
    # the comparison can fail: the geometric stiffness does change K (and only K)
    assert all(not np.array_equal(g.K, a.K) and np.array_equal(g.M, a.M) for g, a in zip(geo, seed))


def test_a_run_without_geometric_stiffness_is_the_same_after_a_run_with_it(forging) -> None:
    """`_run`'s cache: a seed-structure run that takes its instants from a geometric run before
    it (same case, same cache) gives the run of a fresh cache, bit for bit."""
    mech, rigid = forging
    o_geo = KedOptions(n_segments=8, check="off", reactions=False, fields=False)
    o_seed = KedOptions(n_segments=8, check="off", reactions=False, fields=False, geometric=False)
    shared: dict = {}
    run_ked(mech, "lifting", o_geo, rigid=rigid, cache=shared)
    after = run_ked(mech, "lifting", o_seed, rigid=rigid, cache=shared)
    alone = run_ked(mech, "lifting", o_seed, rigid=rigid, cache={})
    for name in ("z", "zdot", "z_static"):
        np.testing.assert_array_equal(after.elastic[name], alone.elastic[name])
    np.testing.assert_array_equal(after.omega, alone.omega)


def test_centrifugal_softening_stacked_is_the_per_state_loop(forging) -> None:
    """The stacked centrifugal softening equals the per-state loop it replaced, entry by entry
    (the same products, broadcast over the instants)."""
    mech, rigid = forging
    s = build_structure(mech, mech.case("lifting"), "all")
    rows = np.arange(0, len(rigid.time), 11)
    states = s.states(rigid.q[rows], rigid.qd[rows], rigid.qdd[rows], rigid.time[rows])
    w = np.repeat(rigid.qd[rows][:, 3 * triple_bodies(s) + 2], 3, axis=1)
    old = np.empty((len(states), s.n_dof, s.n_dof))
    for i, st in enumerate(states):  # the loop it replaced
        Mt = st.M.copy()
        Mt[s.rigid_dof + 2, s.rigid_dof + 2] -= s.rigid_inertia
        old[i] = -(w[i][:, None] * Mt * w[i][None, :])
    assert np.max(np.abs(old)) > 0
    np.testing.assert_array_equal(centrifugal_softening_along(s, states, rigid.qd[rows]), old)
    np.testing.assert_array_equal(centrifugal_softening_along(s, np.stack([st.M for st in states]), rigid.qd[rows]), old)


def test_compiled_turn_of_the_constraint_bases_is_the_elementwise_form(forging) -> None:
    """`rotate_stack` turns each basis T's rows by the compiled kernel: equal, entry by entry, to
    the elementwise numpy form it replaced (the same products and sums)."""
    from flexdyn.ked.corotation import _to_body_axes, triple_angles

    mech, rigid = forging
    s = build_structure(mech, mech.case("lifting"), "all")
    rows = np.arange(0, len(rigid.time), 13)
    T = s.stacked_states(rigid.q[rows], rigid.qd[rows], rigid.qdd[rows], rigid.time[rows]).T
    ang = triple_angles(s, rigid.q[rows])
    c, sn = np.cos(ang), np.sin(ang)
    Tb = T.reshape(T.shape[0], -1, 3, T.shape[2])
    old = Tb.copy()  # the numpy form it replaced
    old[:, :, 0] = c[:, :, None] * Tb[:, :, 0] + sn[:, :, None] * Tb[:, :, 1]
    old[:, :, 1] = -sn[:, :, None] * Tb[:, :, 0] + c[:, :, None] * Tb[:, :, 1]
    turned = _to_body_axes(T, c, sn)
    np.testing.assert_array_equal(turned, old.reshape(T.shape))
    assert not np.array_equal(turned, T)

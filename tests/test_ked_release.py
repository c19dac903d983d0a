"""`release_instants`: a study forgets the prepared instants of a structure it is done with; a
later run of that structure prepares them again, with the same values (bit for bit: the same
arithmetic on the same inputs), and the other structures' instants stay."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import release_instants, run_ked
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.rigid import solve_rigid_motion

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_released_instants_are_made_again_the_same() -> None:
    mech = load_mechanism(EXAMPLES / "forging_dds.toml")
    rigid = solve_rigid_motion(mech, "lifting")
    o = {"n_segments": 8, "check": "off", "reactions": False, "fields": False}
    shared: dict = {}
    first = run_ked(mech, "lifting", KedOptions(flexible="links", **o), rigid=rigid, cache=shared)
    run_ked(mech, "lifting", KedOptions(flexible="all", **o), rigid=rigid, cache=shared)
    kept = {key: len(v) for key, v in shared["instants"].items()}
    assert len(kept) == 2 and all(n == 17 for n in kept.values())  # 9 boundaries, 8 middles each
    assert release_instants(shared, "links", geometric=True) == 17
    assert release_instants(shared, "links", geometric=False) == 0  # none of those were made
    assert [key[0] for key in shared["instants"]] == ["all"]
    again = run_ked(mech, "lifting", KedOptions(flexible="links", **o), rigid=rigid, cache=shared)
    for name in ("z", "zdot", "zddot", "z_static"):
        np.testing.assert_array_equal(again.elastic[name], first.elastic[name])

"""`flexdyn.ked.point_frames` against the per-point path it replaces: equal bit for bit.

The batched frames feed the self-check and every KED result's deviations; they are a speed-up
only, so nothing but exact equality with `point_displacements` on the globally turned field
(`to_global`) is accepted, for the named points and the flexible cylinders' ends, co-rotated and
global.
"""

import dataclasses

import numpy as np

from flexdyn.ked.corotation import to_global
from flexdyn.ked.point_frames import attachment_frames
from flexdyn.ked.simulate import _attachment_displacements, output_attachments, point_displacements
from flexdyn.ked.structure import build_structure
from flexdyn.rigid.simulate import solve_rigid_motion
from flexdyn.studies.forging import default_model, lifting_case


def test_frames_equal_the_per_point_displacements_bit_for_bit() -> None:
    mech = default_model()
    case = lifting_case(mech, 20.0, 20)
    mech = dataclasses.replace(mech, cases={**mech.cases, case.name: case})
    rigid = solve_rigid_motion(mech, case.name)
    structure = build_structure(mech, case, "all")
    atts = output_attachments(structure)
    frames = attachment_frames(structure, rigid.q, atts)
    z = np.random.default_rng(5).standard_normal((len(rigid.time), structure.n_dof)) * 1e-3
    turned, plain = frames.displacements(z, True), frames.displacements(z, False)
    z_global = to_global(structure, rigid.q, z)
    hosted = 0
    for a in (a for a in atts if a >= 0):  # -1: a named point on no carrier (point_displacements' zeros)
        want_turned = _attachment_displacements(structure, rigid.q, z_global, a)
        want_plain = _attachment_displacements(structure, rigid.q, z, a)
        if a not in frames.row:
            assert not np.any(want_turned) and not np.any(want_plain)
            continue
        hosted += 1
        assert np.array_equal(turned[frames.row[a]], want_turned)
        assert np.array_equal(plain[frames.row[a]], want_plain)
    assert hosted >= len(mech.points) - 1  # all but the ground point move
    for p in mech.points:
        a = int(structure.point_att[p])
        want = point_displacements(structure, rigid.q, z_global, p)
        got = turned[frames.row[a]] if a in frames.row else np.zeros_like(want)
        assert np.array_equal(got, want), p

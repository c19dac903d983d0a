"""Mesh fields of flexible runs (FieldHistory), their ParaView export and their animation.

The VTU files are read back with meshio: points = beam nodes + the named points no beam node
carries, line cells = beam elements + cylinders + rigid-body edges, each counted from the model
file independently of the mesh builder; the last instant's displacements equal the result's
point signals; section forces reproduce a statically determinate overhang's closed form.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest
from PIL import Image

from flexdyn.cli.main import main
from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.model.drawing import body_edges
from flexdyn.model.mechanism import BeamMember
from flexdyn.model.mechanism_loader import load_mechanism
from flexdyn.post.animate import animate
from flexdyn.post.vtk import write_vtk_series
from flexdyn.results import FieldHistory, decimation, every_for

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _expected_counts(mech, flexible_members):
    """(beam nodes, extra points, elements, cylinders, rigid edges) counted from the model."""
    fe = elements = 0
    for b in mech.bodies:
        if isinstance(b, BeamMember) and b.name in flexible_members:
            ends = {p for seg in b.segments for p in seg}
            fe += len(ends) + len(b.segments) * (b.n_elements - 1)
            elements += len(b.segments) * b.n_elements
    extra = 0
    for p in mech.points:
        carriers = mech.carriers(p)
        first = mech.body(carriers[0]) if carriers else None
        on_beam = isinstance(first, BeamMember) and first.name in flexible_members and any(p in s for s in first.segments)
        extra += 0 if on_beam else 1
    rigid_edges = sum(len(body_edges(b)) for b in mech.bodies if b.name not in flexible_members)
    return fe, extra, elements, len(mech.cylinders), rigid_edges


@pytest.mark.parametrize(("model", "case", "flexible"), [
    ("forging_dds.toml", "lifting", "all"),
    ("fourbar.toml", None, "all"),
    ("hydraulic_boom.toml", "lifting", "all"),
    ("forging_dds.toml", "lifting", "cylinders"),
])
def test_vtu_read_back_matches_model_and_result(tmp_path: Path, model: str, case: str | None, flexible: str) -> None:
    mech = load_mechanism(EXAMPLES / model)
    result = simulate_ked(mech, case, KedOptions(flexible=flexible))
    fields = result.fields
    assert fields is not None
    members = set(result.meta["flexible_members"])
    fe, extra, elements, cylinders, rigid_edges = _expected_counts(mech, members)
    fields = fields.decimated(every_for(len(fields.time), 25))
    pvd = write_vtk_series(fields, tmp_path)
    files = [d.attrib["file"] for d in ET.parse(pvd).getroot().iter("DataSet")]
    times = [float(d.attrib["timestep"]) for d in ET.parse(pvd).getroot().iter("DataSet")]
    assert len(files) == len(fields.time) >= 20
    np.testing.assert_allclose(times, fields.time, rtol=1e-8)
    last = meshio.read(tmp_path / files[-1])
    assert len(last.points) == fe + extra and fields.n_fe_nodes == fe
    assert sum(len(c.data) for c in last.cells if c.type == "line") == elements + cylinders + rigid_edges
    assert [c.type for c in last.cells] == ["line"]
    kind = last.cell_data["kind"][0]
    assert (np.sum(kind == 0), np.sum(kind == 1), np.sum(kind == 2)) == (elements, cylinders, rigid_edges)
    # the last instant: points at the rigid pose, plus the elastic displacement = the result
    u = last.point_data["elastic_displacement"][:, :2]
    pos = last.points[:, :2] + u
    for p in mech.points:
        i = fields.node_names.index(p)
        np.testing.assert_allclose(pos[i], result[f"point:{p}"][-1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(u[i], result[f"deviation:{p}"][-1], rtol=0, atol=1e-15)
        np.testing.assert_allclose(last.points[i, :2], result[f"rigid_point:{p}"][-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(last.point_data["rigid_displacement"][:, :2] + u, last.point_data["displacement"][:, :2])
    # per-member maximum von Mises over the cells = the result's stress signal, at every instant
    for member in members:
        sel = [k for k, (kd, o) in enumerate(zip(fields.cell_kind, fields.cell_owner)) if kd == "beam" and o == member]
        np.testing.assert_allclose(fields.von_mises[:, sel].max(axis=1), result[f"stress_vm_max:{member}"][fields.index], rtol=1e-12)
    for c in mech.cylinders:
        k = [j for j, (kd, o) in enumerate(zip(fields.cell_kind, fields.cell_owner)) if kd == "cylinder" and o == c.name][0]
        np.testing.assert_allclose(last.cell_data["N"][0][k], result[f"cylinder_force:{c.name}"][-1], rtol=1e-12)


def test_section_forces_of_the_overhang_match_the_closed_form() -> None:
    """Boom at rest (cylinder locked): the overhang C-T is a cantilever from C carrying its own
    weight and the 500 kg payload at T, statically determinate. Per element the field gives the
    mean of the two end values recovered as K u: with Hermite elements the nodal displacements
    are exact, so K u equals the exact end forces plus the consistent load vector, which leaves
    the mean shear exact and shifts the mean moment by q h^2 / 12 (q = rho A g). Tolerance 1e-6
    of the root moment: round-off of the static solve (condition ~1e8), nothing else."""
    mech = load_mechanism(EXAMPLES / "hydraulic_boom.toml")
    result = simulate_ked(mech, "holding")
    fields = result.fields
    assert fields is not None
    arm = mech.body("arm")
    q = arm.material.rho * arm.section.A * 9.81
    m_tip = 500.0
    x_c, x_t = 1.5, 4.0  # C and T on the x axis (assembly pose, locked)
    beam = [k for k, kd in enumerate(fields.cell_kind) if kd == "beam"]
    checked = 0
    for k in beam:
        a, b = fields.cells[k]
        x1, x2 = sorted((fields.nodes[a, 0], fields.nodes[b, 0]))
        if x1 < x_c - 1e-9:
            continue
        d1, d2 = x_t - x1, x_t - x2
        h = x2 - x1
        moment = lambda d: 9.81 * m_tip * d + q * d * d / 2  # noqa: E731
        m_exact = 0.5 * (moment(d1) + moment(d2)) - q * h * h / 12
        v_exact = 9.81 * m_tip + q * 0.5 * (d1 + d2)
        N, V, M = fields.section_force[-1, k]
        tol = 1e-6 * moment(x_t - x_c)
        assert abs(abs(M) - m_exact) < tol, (k, M, m_exact)
        assert abs(abs(V) - v_exact) < tol, (k, V, v_exact)
        assert abs(N) < tol
        checked += 1
    assert checked == arm.n_elements


def test_gif_has_one_frame_per_stored_instant(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(["run", str(EXAMPLES / "hydraulic_boom.toml"), "--case", "lifting", "--method", "ked", "--out", str(out),
                 "--animate", "--vtk", "--frames", "41", "--no-plots", "--quiet"])
    assert code == 0
    gif = Image.open(out / "animation.gif")
    n_t = 401  # 4 s at 10 ms
    stored = len(decimation(n_t, every_for(n_t, 41)))
    assert gif.n_frames == stored >= 20
    frames = []
    for i in (0, gif.n_frames - 1):
        gif.seek(i)
        frames.append(np.asarray(gif.convert("L"), dtype=float))
    assert np.abs(frames[0] - frames[1]).mean() > 0.5  # the boom has moved between first and last frame
    assert len(list((out / "vtk").glob("mesh_*.vtu"))) == stored


def test_animate_states_the_magnification(tmp_path: Path) -> None:
    mech = load_mechanism(EXAMPLES / "fourbar.toml")
    fields = simulate_ked(mech, None).fields
    assert fields is not None
    info = animate(fields.decimated(every_for(len(fields.time), 20)), tmp_path / "a.gif", magnification=50)
    assert info["magnification"] == 50 and info["frames"] == 20
    with pytest.raises(ValueError, match="magnification"):
        animate(fields, tmp_path / "b.gif", magnification=-1)


def test_rigid_method_and_missing_meshio_are_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", str(EXAMPLES / "fourbar.toml"), "--out", str(tmp_path / "r"), "--vtk", "--quiet"])
    assert code == 2 and "flexible run" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    monkeypatch.setitem(sys.modules, "meshio", None)
    code = main(["run", str(EXAMPLES / "fourbar.toml"), "--method", "ked", "--out", str(tmp_path / "r"), "--vtk", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "meshio" in err and "flexdyn[vtk]" in err
    assert not (tmp_path / "r").exists()
    code = main(["run", str(EXAMPLES / "fourbar.toml"), "--method", "ked", "--out", str(tmp_path / "r"), "--animate", "--frames", "5"])
    assert code == 2 and "--frames" in capsys.readouterr().err


def test_field_history_checks_shapes_and_decimation() -> None:
    assert decimation(10, 4).tolist() == [0, 4, 8, 9]
    assert decimation(9, 4).tolist() == [0, 4, 8]
    assert every_for(401, 101) == 4 and len(decimation(401, 4)) == 101
    z = np.zeros
    good = dict(index=np.arange(2), time=np.array([0.0, 1.0]), nodes=z((2, 2)), n_fe_nodes=2, node_names=("a", "b"),
                cells=np.array([[0, 1]]), cell_kind=("beam",), cell_owner=("m",), rigid=z((2, 2, 2)), elastic=z((2, 2, 2)),
                rotation=z((2, 2, 1)), section_force=z((2, 1, 3)), von_mises=z((2, 1)))
    FieldHistory(**good)
    with pytest.raises(ValueError, match="elastic"):
        FieldHistory(**{**good, "elastic": z((2, 3, 2))})
    with pytest.raises(ValueError, match="kinds"):
        FieldHistory(**{**good, "cell_kind": ("spring",)})
    with pytest.raises(ValueError, match="outside"):
        FieldHistory(**{**good, "cells": np.array([[0, 2]])})


def test_mode_shapes_along_motion_match_the_instantaneous_modes(tmp_path: Path) -> None:
    """The mode-shape meshes drawn by ``modes --along-motion --shapes`` carry, at every named
    point, the displacement of `flexdyn.ked.modes.instantaneous_modes` at the same instant (an
    independent path through the rigid motion up to t); sign of a mode shape is arbitrary."""
    from flexdyn.ked.fields import mode_fields_along_motion
    from flexdyn.ked.modes import instantaneous_modes

    mech = load_mechanism(EXAMPLES / "hydraulic_boom.toml")
    case = mech.case("lifting")
    snaps = mode_fields_along_motion(mech, case, np.array([0.0, 2.0]), n_modes=3)
    for t, freqs, fields in snaps:
        ref = instantaneous_modes(mech, case, t, n_modes=3)
        np.testing.assert_allclose(freqs, ref.frequencies_hz, rtol=1e-9)
        for p in mech.points:
            i = fields.node_names.index(p)
            for k in range(3):
                a, b = fields.elastic[k, i], ref.points[p][k]
                assert min(np.abs(a - b).max(), np.abs(a + b).max()) <= 1e-9 * max(np.abs(b).max(), 1e-12), (t, p, k)
    out = tmp_path / "modes"
    assert main(["modes", str(EXAMPLES / "hydraulic_boom.toml"), "--case", "lifting", "--along-motion", "--shapes",
                 "--samples", "5", "--out", str(out)]) == 0
    assert Image.open(out / "mode_shapes_along_motion.png").size[0] > 800

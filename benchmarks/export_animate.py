"""What --vtk and --animate add to a forging lift (issue 13: at most 2 s).

The forging lift (examples/forging_dds.toml, case 'lifting', tau = 20 s, KED, all flexible,
401 output samples) is run once; then, each as the median of ``--repeats`` runs:

* ``fields``   building the mesh fields (`flexdyn.ked.fields.ked_fields`, all 401 instants),
               which every KED result now does, against the whole KED run;
* ``vtk``      writing the ParaView series of ``--frames`` stored instants (default 61, the CLI's
               default: PVD + one VTU each, meshio);
* ``animate``  rendering and writing the GIF, one frame per stored instant;
* ``cli``      ``flexdyn run ... --method ked`` end to end (with its default plots), with and
               without ``--vtk --animate`` (the difference is what the user waits for; it
               includes importing meshio).

    .venv/bin/python benchmarks/export_animate.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "examples" / "forging_dds.toml"


def _median(f: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--frames", type=int, default=61)
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT / "src"))
    from flexdyn.ked.fields import ked_fields
    from flexdyn.ked.section_forces import element_section_forces
    from flexdyn.ked.simulate import point_displacements, run_ked, to_result
    from flexdyn.model.mechanism_loader import load_mechanism
    from flexdyn.post.animate import animate
    from flexdyn.post.vtk import write_vtk_series
    from flexdyn.results import every_for

    mech = load_mechanism(MODEL)
    t_run = _median(lambda: to_result(run_ked(mech, "lifting")), args.repeats)
    run = run_ked(mech, "lifting")
    result = to_result(run)
    st, rigid = run.structure, run.rigid
    paths = {p: (rigid.point_position(p), point_displacements(st, rigid.q, run.z, p)) for p in mech.points}
    forces = element_section_forces(st, rigid.q, run.z)
    vm = result.fields.von_mises[:, : forces.shape[1]] if result.fields is not None else None
    cyl = {c.name: result[f"cylinder_force:{c.name}"] for c in mech.cylinders}
    t_fields = _median(lambda: ked_fields(run, paths, forces, vm, cyl), args.repeats)
    assert result.fields is not None
    fields = result.fields.decimated(every_for(len(result.fields.time), args.frames))
    with tempfile.TemporaryDirectory() as tmp:
        t_vtk = _median(lambda: write_vtk_series(fields, Path(tmp) / "vtk"), args.repeats)
        t_gif = _median(lambda: animate(fields, Path(tmp) / "a.gif"), args.repeats)
        size = (Path(tmp) / "a.gif").stat().st_size
        # with the default plots, so that both runs import matplotlib: the difference is the export
        cmd = [sys.executable, "-m", "flexdyn.cli.main", "run", str(MODEL), "--case", "lifting", "--method", "ked", "--quiet"]
        env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}
        plain = _median(lambda: subprocess.run([*cmd, "--out", f"{tmp}/a"], check=True, env=env, capture_output=True), args.repeats)
        full = _median(lambda: subprocess.run([*cmd, "--out", f"{tmp}/b", "--vtk", "--animate", "--frames", str(args.frames)],
                                              check=True, env=env,
                                              capture_output=True), args.repeats)
    print(f"forging lift tau = 20 s, KED all flexible: {len(result.time)} samples, {fields.nodes.shape[0]} nodes, "
          f"{len(fields.cells)} cells; medians of {args.repeats}")
    print(f"  KED run (rigid motion + KED + result with fields): {t_run:7.3f} s")
    print(f"  building the mesh fields (401 instants):            {t_fields:7.3f} s  ({100 * t_fields / t_run:.1f} % of the run)")
    print(f"  ParaView series, {len(fields.time)} VTU + PVD:               {t_vtk:7.3f} s")
    print(f"  GIF, {len(fields.time)} frames ({size / 1e6:.2f} MB):                 {t_gif:7.3f} s")
    print(f"  export + animation added (fields + vtk + gif):      {t_fields + t_vtk + t_gif:7.3f} s  (budget 2 s)")
    print(f"  flexdyn run: plain {plain:.2f} s, with --vtk --animate {full:.2f} s: adds {full - plain:.2f} s "
          "(both with the default plots; includes importing meshio)")


if __name__ == "__main__":
    main()

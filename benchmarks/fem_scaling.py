"""How the cost of FE assembly and modal analysis grows with the number of elements.

1. Scaling: a frame tower (planar: two columns and a beam per storey; spatial: four columns and
   four beams per storey, steel tubes, 3 m storeys, clamped feet) of about 10, 100, 1,000 and
   10,000 elements. For each size: wall time of building K and M (element kernels + sparse
   assembly) and of the first 6 modes (`modal_analysis`, method "auto"), each the median of
   several repeats, and the fitted growth exponent (log-log slope of time vs elements over the
   100-10,000 range).
2. Accuracy: one cantilever member refined from 10 to 2,000 elements (beyond the model's
   limit of 1,000 per member, which is why the limit exists); relative error of its first frequency against beta_1 L = 1.8751040687. It shows
   where round-off takes over from the discretisation error.
3. Dense vs sparse eigensolver on the same models (the cut-over `DENSE_LIMIT`).

Run: .venv/bin/python benchmarks/fem_scaling.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np

from flexdyn.fem.assembly import assemble_structure
from flexdyn.fem.modal import modal_analysis
from flexdyn.model.material import Material
from flexdyn.model.sections import CircleSection
from flexdyn.model.structure import MAX_ELEMENTS_PER_MEMBER, Member, Structure, Support

STEEL = Material(name="steel", E=200e9, nu=0.3, rho=7850.0)
TUBE = CircleSection(name="tube", outer_radius=0.0167, inner_radius=0.0133)
L = 0.661


def cantilever(dim: int, n_el: int, *, check_limit: bool = True) -> Structure:
    """Clamped-free tube; above the per-member limit it is split into equal collinear members."""
    n_members = 1 if check_limit else -(-n_el // MAX_ELEMENTS_PER_MEMBER)
    per_member = n_el // n_members
    points = {f"p{i}": (L * i / n_members,) + (0.0,) * (dim - 1) for i in range(n_members + 1)}
    dofs = ("ux", "uy", "rz") if dim == 2 else ("ux", "uy", "uz", "rx", "ry", "rz")
    members = tuple(Member(name=f"m{i}", start=f"p{i}", end=f"p{i + 1}", section=TUBE, material=STEEL,
                           elements=per_member) for i in range(n_members))
    return Structure(name="bench", dim=dim, points=points, members=members,
                     supports=(Support(name="root", point="p0", dofs=dofs),), gravity=(0.0,) * dim)


def tower(dim: int, storeys: int, per_member: int) -> Structure:
    """Frame tower: 2 columns + 1 beam per storey (2D) or 4 columns + 4 beams (3D)."""
    h, w = 3.0, 4.0
    corners = [(0.0,), (w,)] if dim == 2 else [(0.0, 0.0), (w, 0.0), (w, w), (0.0, w)]
    points: dict[str, tuple[float, ...]] = {}
    members = []
    for level in range(storeys + 1):
        for c, xy in enumerate(corners):
            points[f"p{level}_{c}"] = (*xy, level * h)
    for level in range(storeys):
        for c in range(len(corners)):
            members.append(Member(name=f"col{level}_{c}", start=f"p{level}_{c}", end=f"p{level + 1}_{c}",
                                  section=TUBE, material=STEEL, elements=per_member,
                                  orientation=None if dim == 2 else (1.0, 0.0, 0.0)))
        beams = [(0, 1)] if dim == 2 else [(0, 1), (1, 2), (2, 3), (3, 0)]
        for a, b in beams:
            members.append(Member(name=f"beam{level}_{a}{b}", start=f"p{level + 1}_{a}", end=f"p{level + 1}_{b}",
                                  section=TUBE, material=STEEL, elements=per_member))
    fix = ("ux", "uy", "rz") if dim == 2 else ("ux", "uy", "uz", "rx", "ry", "rz")
    supports = tuple(Support(name=f"foot{c}", point=f"p0_{c}", dofs=fix) for c in range(len(corners)))
    return Structure(name=f"tower {dim}D", dim=dim, points=points, members=tuple(members), supports=supports,
                     gravity=(0.0,) * dim)


TOWERS = {2: ((1, 3), (3, 11), (33, 10), (333, 10)), 3: ((1, 1), (3, 4), (12, 10), (125, 10))}
"""(storeys, elements per member) giving about 10, 100, 1000 and 10000 elements."""


def median_time(func: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def slope(x: Sequence[float], y: Sequence[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, up to about 1000 elements")
    args = parser.parse_args()
    count = 3 if args.quick else 4

    for dim in (2, 3):
        print(f"\n{dim}D frame tower: assembly and first 6 modes (median of repeats)")
        print(f"{'elements':>9} {'DOFs':>7} {'assembly [ms]':>14} {'modes [ms]':>11} {'solver':>7} "
              f"{'elements/s (assembly)':>22} {'f1 [Hz]':>9}")
        sizes: list[float] = []
        t_asm: list[float] = []
        t_modal: list[float] = []
        for storeys, per_member in TOWERS[dim][:count]:
            s = tower(dim, storeys, per_member)
            n = s.mesh.n_elements
            repeats = 3 if args.quick else (9 if n <= 1000 else 5)
            ta = median_time(lambda: assemble_structure(s), repeats)
            system = assemble_structure(s)
            res = modal_analysis(system.K, system.M, 6, constraints=system.constraints)
            tm = median_time(lambda: modal_analysis(system.K, system.M, 6, constraints=system.constraints), repeats)
            sizes.append(n)
            t_asm.append(ta)
            t_modal.append(tm)
            print(f"{n:>9} {system.constraints.n_free:>7} {1e3 * ta:>14.3f} {1e3 * tm:>11.3f} {res.method:>7} "
                  f"{n / ta:>22.3g} {res.frequencies_hz[0]:>9.4g}")
        fit = slice(1, None)
        print(f"growth exponent (time ~ n^p, {sizes[1]}-{sizes[-1]} elements): assembly p = "
              f"{slope(sizes[fit], t_asm[fit]):.2f}, modes p = {slope(sizes[fit], t_modal[fit]):.2f}")

    f1_exact = 1.8751040687**2 * math.sqrt(STEEL.E * TUBE.Iz / (STEEL.rho * TUBE.A * L**4)) / (2 * math.pi)
    print("\none cantilever member refined: first-frequency error (2D, consistent mass)")
    print(f"{'elements':>9} {'solver':>7} {'f1 rel. error':>14} {'(beta h)^4/1440':>16}")
    for n in (10, 30, 100, 300, 700, 1000, 1400, 2000)[: (5 if args.quick else 8)]:
        system = assemble_structure(cantilever(2, n, check_limit=False))
        res = modal_analysis(system.K, system.M, 1, constraints=system.constraints)
        print(f"{n:>9} {res.method:>7} {res.frequencies_hz[0] / f1_exact - 1:>14.2e} "
              f"{(1.8751040687 / n) ** 4 / 1440:>16.2e}")

    print("\ndense vs sparse eigensolver, first 6 modes of a cantilever, median times [ms]")
    print(f"{'dim':>4} {'elements':>9} {'DOFs':>6} {'dense':>9} {'sparse':>9}")
    for dim, sizes_cut in ((2, (10, 20, 35, 50, 100, 200)), (3, (5, 10, 17, 25, 50, 100))):
        for n in sizes_cut:
            system = assemble_structure(cantilever(dim, n))
            reps = 3 if args.quick else 7
            td = median_time(lambda: modal_analysis(system.K, system.M, 6, constraints=system.constraints,
                                                    method="dense"), reps)
            ts = median_time(lambda: modal_analysis(system.K, system.M, 6, constraints=system.constraints,
                                                    method="sparse"), reps)
            print(f"{dim:>4} {n:>9} {system.constraints.n_free:>6} {1e3 * td:>9.2f} {1e3 * ts:>9.2f}")


if __name__ == "__main__":
    main()

"""Every KED run estimates its own discretisation error (issue 11, issue 15).

The run is repeated with half and a quarter of the segments (same modes, same rigid motion) and
the named points' elastic deviations are compared. With ``c_1 = max |d_N - d_{N/2}|`` and
``c_2 = max |d_{N/2} - d_{N/4}|`` (relative to the peak deviation of the run), the observed order
is ``p = log2(c_2 / c_1)``, and the error of the fine run is estimated as ``c_1 / (2^p - 1)``,
with ``p`` bounded to ``[1, ORDER]``: never more than the method's order (the midpoint-held
recursion is second order, ``ORDER = 2``), never less than first order. The estimate thus lies
between ``c_1 / 3`` (the data show order 2 or more) and ``c_1`` (they show order 1 or less, or do
not converge yet).

Why the observed order (docs/decisions.md, "An honest self-check"): the asymptotic order 2 is
reached late where the segment switches alias (undamped ringing over many periods, a four-bar
whose changes halve per doubling): the fixed ``c_1 / 3`` was up to 9x below the true error
(forging undeformed start at 320 segments: 0.30 % estimated, 2.67 % true). With only two runs
(``N / 4 < 1``) the order is taken as 1.

The estimate is relative to the largest deviation of any named point in the run (the peak), so
a tolerance of 0.01 means "the deviations are right to 1 % of their peak". It names the point
and its carrier (the member or body), and the time where the two finest runs differ most.

The dynamic deviation (the deviation minus the static sag: what the motion adds, the quantity a
positioning study reports) is checked the same way against its own peak (`estimate_run_error`):
on a heavy machine the sag is ~150x the dynamic part (forging: 45.7 mm against 0.31 mm), so 1 %
of the total peak would admit a 150 % error in the dynamic part (measured: a 4.9 % error passed
as 0.02 %). Its peak is floored at `DYNAMIC_FLOOR` of the total's: a mechanism at rest has no
dynamic part to resolve.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["ErrorEstimate", "estimate_error", "estimate_run_error", "observed_order", "ORDER", "MIN_ORDER",
           "DEFAULT_TOLERANCE", "DYNAMIC_FLOOR"]

#: convergence order of the midpoint-held KED recursion in the segment length (the largest
#: order the estimate assumes)
ORDER = 2
#: the smallest order the estimate assumes
MIN_ORDER = 1
#: default tolerance of the error estimate, relative to the peak deviation
DEFAULT_TOLERANCE = 0.01
#: the dynamic deviation's peak is taken as at least this fraction of the total deviation's: a
#: dynamic part below 0.1 % of the sag is not resolved to 1 % of itself (it is then a few
#: 1e-5 of the deviation, below what any positioning figure shows)
DYNAMIC_FLOOR = 1e-3


@dataclass(frozen=True, slots=True)
class ErrorEstimate:
    """The estimated error of a KED run (relative to its peak deviation) and where it is."""

    value: float
    tolerance: float
    change: float
    point: str
    carrier: str
    time_s: float
    segments: int
    coarse_segments: int
    order: float = MIN_ORDER
    observed_order: float = float("nan")
    coarser_segments: int = 0
    quantity: str = "deviation"
    #: the dynamic deviation's estimate (relative to its floored peak), whichever was the worse
    dynamic_value: float = float("nan")

    @property
    def ok(self) -> bool:
        return bool(self.value <= self.tolerance)

    def as_meta(self) -> dict[str, Any]:
        return {f"error_estimate_{k}" if k != "value" else "error_estimate": v for k, v in asdict(self).items()}

    def failure_message(self, capped: bool) -> str:
        more = (
            "the refinement reached KED's memory budget (flexdyn.ked.simulate.MAX_INSTANT_VALUES): some damping"
            if capped
            else f"more segments (--segments {2 * self.segments} or more)"
        )
        return (
            f"KED is not resolved: its estimated error {100 * self.value:.3g} % of the peak {self.quantity} exceeds the "
            f"tolerance {100 * self.tolerance:.3g} % (the {self.quantity} of point '{self.point}' on '{self.carrier}' changes by "
            f"{100 * self.change:.3g} % at t = {self.time_s:.6g} s between {self.coarse_segments} and {self.segments} "
            f"segments). Remedy: {more}, or a looser --ked-tolerance"
        )


def _largest_change(fine: dict[str, FloatArray], coarse: dict[str, FloatArray], time: FloatArray
                    ) -> tuple[float, str, float]:
    """Largest ``|d_fine - d_coarse|`` over the points and times (m), its point and time."""
    worst, where, at = 0.0, "", 0.0
    for p, d in fine.items():
        diff = _lengths(d - coarse[p])
        k = int(np.argmax(diff))
        if diff[k] > worst or not where:
            worst, where, at = float(diff[k]), p, float(time[k])
    return worst, where, at


def _lengths(v: FloatArray) -> FloatArray:
    """Row lengths of ``v`` (n, k), the same sums as ``numpy.linalg.norm(v, axis=1)`` without its
    general dispatch and temporaries (the self-check takes ~100 a run, of up to 12000 rows)."""
    if v.shape[1] == 2:
        x, y = v[:, 0], v[:, 1]
        return np.asarray(np.sqrt(x * x + y * y))
    return np.asarray(np.sqrt(np.einsum("ij,ij->i", v, v)))


def observed_order(change_fine: float, change_coarse: float | None) -> tuple[float, float]:
    """``(order used, observed order)`` from the changes of the two finest doublings: the
    observed ``log2(change_coarse / change_fine)`` bounded to ``[MIN_ORDER, ORDER]`` (``MIN_ORDER``
    without a third run; ``ORDER`` when the finest change is exactly zero)."""
    if change_coarse is None:
        return float(MIN_ORDER), float("nan")
    if change_fine <= 0.0:
        return float(ORDER), float("inf")
    if change_coarse <= 0.0:
        return float(MIN_ORDER), float("-inf")
    p = math.log2(change_coarse / change_fine)
    return float(min(max(p, MIN_ORDER), ORDER)), float(p)


def estimate_error(
    fine: dict[str, FloatArray],
    coarse: dict[str, FloatArray],
    time: FloatArray,
    carriers: dict[str, str],
    *,
    tolerance: float,
    segments: int,
    coarse_segments: int,
    coarser: dict[str, FloatArray] | None = None,
    coarser_segments: int = 0,
    peak: float | None = None,
    quantity: str = "deviation",
) -> ErrorEstimate:
    """Compare the deviations (point -> (n_t, 2) m) of a run, of its half-segment twin and (if
    given) of its quarter-segment twin ``coarser``, relative to ``peak`` (m; default the fine
    run's largest); see the module docstring."""
    if peak is None:
        peak = _peak(fine)
    worst, where, at = _largest_change(fine, coarse, time)
    change = worst / peak if peak > 0 else 0.0
    change_coarse = None
    if coarser is not None:
        worst_coarse = _largest_change(coarse, coarser, time)[0]
        change_coarse = worst_coarse / peak if peak > 0 else 0.0
    order, p_obs = observed_order(change, change_coarse)
    return ErrorEstimate(
        value=change / (2.0**order - 1.0),
        tolerance=float(tolerance),
        change=change,
        point=where,
        carrier=carriers.get(where, "ground"),
        time_s=at,
        segments=int(segments),
        coarse_segments=int(coarse_segments),
        order=order,
        observed_order=p_obs,
        coarser_segments=int(coarser_segments) if coarser is not None else 0,
        quantity=quantity,
    )


def _peak(deviations: dict[str, FloatArray]) -> float:
    return max((float(np.max(_lengths(d))) for d in deviations.values()), default=0.0)


#: one self-check level: segments, total deviations and dynamic deviations (point -> (n_t, 2) m)
Level = tuple[int, dict[str, FloatArray], dict[str, FloatArray]]


def estimate_run_error(levels: list[Level], time: FloatArray, carriers: dict[str, str], *,
                       tolerance: float) -> ErrorEstimate:
    """The worse of the two estimates of a run (its levels finest first: N, N/2 and, if there,
    N/4): the deviations against their peak, the dynamic deviations against theirs (floored at
    `DYNAMIC_FLOOR` of the total peak)."""
    (n, total, dynamic), (n_coarse, total_coarse, dynamic_coarse) = levels[0], levels[1]
    third = levels[2] if len(levels) > 2 else None
    common = dict(tolerance=tolerance, segments=n, coarse_segments=n_coarse,
                  coarser_segments=0 if third is None else third[0])
    total_peak = _peak(total)
    by_total = estimate_error(total, total_coarse, time, carriers, coarser=None if third is None else third[1],
                              peak=total_peak, **common)  # type: ignore[arg-type]
    by_dynamic = estimate_error(dynamic, dynamic_coarse, time, carriers, coarser=None if third is None else third[2],
                                peak=max(_peak(dynamic), DYNAMIC_FLOOR * total_peak), quantity="dynamic deviation",
                                **common)  # type: ignore[arg-type]
    worse = by_dynamic if by_dynamic.value > by_total.value else by_total
    return dataclasses.replace(worse, dynamic_value=by_dynamic.value)

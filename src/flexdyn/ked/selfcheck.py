"""Every KED run estimates its own discretisation error (issue 11).

The run is repeated with half the segments (same modes, same rigid motion) and the named
points' elastic deviations of the two runs are compared. For a method of order ``p`` in the
segment length, the error of the fine run is asymptotically ``|d_N - d_{N/2}| / (2^p - 1)``;
the midpoint-held recursion is second order (``p = 2``, docs/validation.md: error ratios 4.8
and 5.4 on halving), so the estimate is the change over 3. Before the asymptotic range the
change is larger than that, and so is the estimate: it errs on the safe side.

The estimate is relative to the largest deviation of any named point in the run (the peak), so
a tolerance of 0.01 means "the deviations are right to 1 % of their peak". It names the point
and its carrier (the member or body), and the time where the two runs differ most.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["ErrorEstimate", "estimate_error", "ORDER", "DEFAULT_TOLERANCE"]

#: convergence order of the midpoint-held KED recursion in the segment length
ORDER = 2
#: default tolerance of the error estimate, relative to the peak deviation
DEFAULT_TOLERANCE = 0.01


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
    order: int = ORDER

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
            f"KED is not resolved: its estimated error {100 * self.value:.3g} % of the peak deviation exceeds the "
            f"tolerance {100 * self.tolerance:.3g} % (the deviation of point '{self.point}' on '{self.carrier}' changes by "
            f"{100 * self.change:.3g} % at t = {self.time_s:.6g} s between {self.coarse_segments} and {self.segments} "
            f"segments). Remedy: {more}, or a looser --ked-tolerance"
        )


def estimate_error(
    fine: dict[str, FloatArray],
    coarse: dict[str, FloatArray],
    time: FloatArray,
    carriers: dict[str, str],
    *,
    tolerance: float,
    segments: int,
    coarse_segments: int,
) -> ErrorEstimate:
    """Compare the deviations (point -> (n_t, 2) m) of a run and of its half-segment twin."""
    peak = max((float(np.max(np.linalg.norm(d, axis=1))) for d in fine.values()), default=0.0)
    worst, where, at = 0.0, "", 0.0
    for p, d in fine.items():
        diff = np.linalg.norm(d - coarse[p], axis=1)
        k = int(np.argmax(diff))
        if diff[k] > worst or not where:
            worst, where, at = float(diff[k]), p, float(time[k])
    change = worst / peak if peak > 0 else 0.0
    return ErrorEstimate(
        value=change / (2**ORDER - 1),
        tolerance=float(tolerance),
        change=change,
        point=where,
        carrier=carriers.get(where, "ground"),
        time_s=at,
        segments=int(segments),
        coarse_segments=int(coarse_segments),
    )

"""The ``ked`` method on a planar mechanism: `run(mechanism, case, options)` (what
``flexdyn.simulate(model, method="ked", **options)`` and ``flexdyn run --method ked`` call)."""

from __future__ import annotations

from flexdyn.ked.options import KedOptions
from flexdyn.ked.simulate import simulate_ked
from flexdyn.model.mechanism import LoadCase, Mechanism
from flexdyn.results import SimulationResult

METHOD = "ked"


def run(mechanism: Mechanism, case: LoadCase, options: KedOptions | None = None, *, progress: bool = False
        ) -> SimulationResult:
    """Run KED on ``case`` of ``mechanism`` with ``options`` (default `KedOptions()`)."""
    opts = options if options is not None else KedOptions()
    return simulate_ked(mechanism, case, opts, progress=progress)

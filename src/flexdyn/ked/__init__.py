"""flexdyn.ked: the kineto-elastodynamic (KED), partially flexible model (seed 000).

Time integration of ``M(t_k) z'' + C z' + K(t_k) z = P(t_k)`` held constant over segments:
`integrate` with ``solver="modal"`` (piecewise-exact modal Duhamel steps) or ``"newmark"``.
Mechanisms: `flexdyn.ked.simulate.simulate_ked` (method ``"ked"``) on the instantaneous
structure of `flexdyn.ked.structure`; `flexdyn.ked.simulate.frequencies_along_motion`.
"""

from flexdyn.ked.base import KedResponse, KedSolver
from flexdyn.ked.integrate import SOLVERS, initial_state, integrate
from flexdyn.ked.modal import ModalDuhamel, duhamel_coefficients, ramp_coefficients
from flexdyn.ked.newmark import Newmark
from flexdyn.ked.system import ConstantSystem, FunctionSystem, KedSystem, SegmentMatrices, SegmentSequence

# simulate_ked and friends import the mechanism and rigid packages; import them from
# flexdyn.ked.simulate (kept out of this namespace so the integrators load without them)

__all__ = [
    "integrate",
    "initial_state",
    "SOLVERS",
    "KedResponse",
    "KedSolver",
    "ModalDuhamel",
    "Newmark",
    "duhamel_coefficients",
    "ramp_coefficients",
    "KedSystem",
    "SegmentMatrices",
    "ConstantSystem",
    "FunctionSystem",
    "SegmentSequence",
]

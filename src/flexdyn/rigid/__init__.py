"""flexdyn.rigid: rigid-body inverse dynamics of planar mechanisms.

`simulate_rigid(mechanism, case_name)` returns a `flexdyn.results.SimulationResult`;
`solve_rigid_motion` returns the `RigidMotion` (q, qdot, qddot, lambda per time) that the
flexible methods take as input.
"""

from flexdyn.rigid.simulate import RigidMotion, simulate_rigid, solve_rigid_motion, to_result

__all__ = ["RigidMotion", "simulate_rigid", "solve_rigid_motion", "to_result"]

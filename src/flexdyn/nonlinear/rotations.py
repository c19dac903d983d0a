"""SO(3) helpers for `flexdyn.nonlinear.system3d`: the same functions as
`flexdyn.nonlinear.spatial.rotations` (one implementation, vectorised over leading axes).

Rotations are updated by composition ``R <- R exp(hat(psi))`` with body-frame increments ``psi``
(rad); they are never added.
"""

from __future__ import annotations

from flexdyn.nonlinear.spatial.rotations import exp_so3, hat, log_so3, right_jacobian
from flexdyn.nonlinear.spatial.rotations import right_jacobian_inv as right_jacobian_inverse

__all__ = ["hat", "exp_so3", "log_so3", "right_jacobian", "right_jacobian_inverse"]

"""Humanoid walking with whole-body control: iCub in DART under a Pinocchio/proxsuite QP.

The package is the pipeline, one module per stage:
footsteps -> splines / trajectories -> fsm -> tasks / contacts -> qp -> sim -> walker.
"""

from walking.params import WalkParams

__all__ = ["WalkParams"]

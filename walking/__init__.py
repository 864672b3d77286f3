"""Humanoid walking with whole-body control: iCub in DART under a Pinocchio/proxsuite QP.

The package is the method, headless, one module per stage of a tick: the gait plan
(footsteps -> fsm -> gait_plan, with com_planners and swing for the trajectories) ->
references -> tasks / contacts -> qp -> sim, closed by walker; outcome judges the walk,
recorder logs it, report writes it. It imports nothing above it (view, cli, sweep, app);
`python -m walking` and `python -m walking.sweep` are entry points that start those
front ends.
"""

from walking._proxsuite import choose_build

choose_build()  # before anything imports proxsuite (walking._proxsuite)

from walking.params import WalkParams  # noqa: E402

__all__ = ["WalkParams"]

"""A Cartesian task of your own: hold the right hand 8 cm above where it starts while the
robot walks the classroom gait.

    python examples/cartesian_task.py [--raise 0.08] [--distance 0.15]

The task's rows are the hand's vertical row of its frame Jacobian (`kin.jacobian`:
6 x nv, LOCAL_WORLD_ALIGNED, linear rows first) and the acceleration that drives its
height to the target, critically damped, less the drift (`kin.drift`: the hand's
acceleration at dv = 0). The frame comes by its URDF name (`robot.model.getFrameId`).
Prints the hand's height against the target; exits 0 when the walk walked with the hand
there over its second half, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.presets import PRESETS  # noqa: E402
from walking.tasks import Task, TaskRows, critically_damped_kd  # noqa: E402
from walking.walker import Walker  # noqa: E402

FRAME = "r_hand"
REACHED_M = 0.005  # the hand counts as there within this of its target height


class HandHeight(Task):
    """The hand's height (world z) at a target: a_z = Kp (z* - z) - Kd v_z, one row."""

    def __init__(self, robot, frame: str, height_m: float, kp: float = 100.0,
                 weight: float = 10.0) -> None:
        self.name = f"{frame} height"
        self.frame_id = robot.model.getFrameId(frame)
        self.height_m, self.kp, self.weight = height_m, kp, weight

    def rows(self, kin) -> TaskRows:
        z = kin.position(self.frame_id)[2]
        vz = kin.velocity(self.frame_id)[2]  # linear velocity first, world axes
        a_des = self.kp * (self.height_m - z) - critically_damped_kd(self.kp) * vz
        J = kin.jacobian(self.frame_id)[2:3]  # the row of the linear z velocity
        return TaskRows(J, np.array([a_des - kin.drift(self.frame_id)[2]]), self.weight)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--raise", dest="raise_m", type=float, default=0.08,
                        help="how far above its start the hand is held [m]")
    parser.add_argument("--distance", type=float, default=0.15, help="walk length [m]")
    args = parser.parse_args()
    params = PRESETS["classroom"].replace(distance=args.distance)
    probe = Walker(params, log=False)  # only to read where the hand starts
    start = float(probe.kin.position(probe.robot.model.getFrameId(FRAME))[2])
    task = HandHeight(probe.robot, FRAME, start + args.raise_m)
    walker = Walker(params, extra_tasks=[task])
    heights = []
    while not walker.finished:
        walker.tick()
        heights.append(float(walker.kin.position(task.frame_id)[2]))
    late = np.array(heights[len(heights) // 2:])
    error = np.abs(late - task.height_m).max()
    print(f"{FRAME}: starts at {start:.3f} m, target {task.height_m:.3f} m, over the second "
          f"half of the walk {late.min():.3f} .. {late.max():.3f} m (worst {error * 1000:.1f} "
          f"mm off)")
    print(f"walk: {walker.outcome} ({walker.outcome_reason}), steps "
          f"{walker.stats.steps_completed}")
    return 0 if walker.outcome == "walked" and error <= REACHED_M else 1


if __name__ == "__main__":
    sys.exit(main())

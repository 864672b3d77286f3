"""A task of your own: raise the left arm while the robot walks the classroom gait.

    python examples/custom_task.py [--target -0.8] [--distance 0.25]

The task is a few lines: a `walking.tasks.Task` whose `rows(kin)` returns the Jacobian row
of l_shoulder_pitch, the acceleration that drives it to the target (critically damped),
and a weight. The walker adds it to its QP beside its own tasks. Prints the arm's angle
against the target and whether the walk stayed up; exits 0 when it walked with the arm
there, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.errors import WalkingError  # noqa: E402
from walking.model import NQ_BASE, NV_BASE, joint_index  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.tasks import Task, TaskRows  # noqa: E402
from walking.walker import Walker  # noqa: E402

JOINT = "l_shoulder_pitch"  # negative raises the arm forward; range [-1.658, 0.087] rad
REACHED_RAD = 0.05  # the arm counts as raised within this of the target


class RaiseArm(Task):
    """l_shoulder_pitch toward a target: ddq = kp (target - q) - 2 sqrt(kp) dq."""

    def __init__(self, robot, target_rad: float, kp: float = 50.0, weight: float = 10.0):
        self.name = "raise the left arm"
        self.j = joint_index(robot, JOINT)
        self.target, self.kp, self.weight = target_rad, kp, weight
        self.J = np.zeros((1, robot.nv))
        self.J[0, NV_BASE + self.j] = 1.0  # the joint's column of dv

    def rows(self, kin) -> TaskRows:
        q, dq = kin.q[NQ_BASE + self.j], kin.v[NV_BASE + self.j]
        ddq = self.kp * (self.target - q) - 2.0 * np.sqrt(self.kp) * dq
        return TaskRows(self.J, np.array([ddq]), self.weight)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", type=float, default=-0.8, help="shoulder pitch [rad]")
    parser.add_argument("--distance", type=float, default=0.25, help="walk length [m]")
    args = parser.parse_args()
    params = PRESETS["classroom"].replace(distance=args.distance)
    plain = Walker(params)  # the same walk without the task: the task's cost per tick
    try:
        walker = Walker(params, extra_tasks=[RaiseArm(plain.robot, args.target)])
    except WalkingError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    walker.run()
    wall = time.perf_counter() - start
    plain.run()
    tick_with = float(np.median(walker.stats.tick_us.values()))
    tick_without = float(np.median(plain.stats.tick_us.values()))
    j = joint_index(walker.robot, JOINT)
    angle = walker.log.arrays()["q_joints"][:, j]
    half = len(angle) // 2
    reached = bool(np.all(np.abs(angle[half:] - args.target) < REACHED_RAD))
    print(f"{JOINT}: target {args.target:+.3f} rad, at the end {angle[-1]:+.3f} rad, "
          f"over the second half of the walk {angle[half:].min():+.3f} .. "
          f"{angle[half:].max():+.3f} rad (posture without the task: {plain.q0[NQ_BASE + j]:+.3f})")
    print(f"walk: {walker.outcome} ({walker.outcome_reason}), steps "
          f"{walker.stats.steps_completed}, wall {wall:.1f} s")
    print(f"tick median with the task {tick_with:.0f} us, without {tick_without:.0f} us")
    return 0 if walker.outcome == "walked" and reached else 1


if __name__ == "__main__":
    sys.exit(main())

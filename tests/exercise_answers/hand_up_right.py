"""A reference answer to hand-up: the left hand's height held 0.10 m above its start by
a PD on its vertical row (the drift taken off, as in the README's Cartesian task)."""
import numpy as np

from walking.tasks import Task, TaskRows, critically_damped_kd

RAISE_M = 0.10
KP = 100.0  # [1/s^2]
WEIGHT = 10.0


class LeftHandUp(Task):
    name = "left hand up"

    def __init__(self, robot):
        self.frame_id = robot.model.getFrameId("l_hand")
        self.target_m = None  # set at the first tick: the hand's start height + RAISE_M

    def rows(self, kin):
        z, vz = kin.position(self.frame_id)[2], kin.velocity(self.frame_id)[2]
        if self.target_m is None:
            self.target_m = z + RAISE_M
        a_des = KP * (self.target_m - z) - critically_damped_kd(KP) * vz
        J = kin.jacobian(self.frame_id)[2:3]
        return TaskRows(J, np.array([a_des - kin.drift(self.frame_id)[2]]), WEIGHT)


def make_task(robot):
    return LeftHandUp(robot)

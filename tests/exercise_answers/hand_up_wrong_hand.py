"""A plausible wrong answer to hand-up: the README's right-hand task, raised 0.10 m (the
wrong hand: l_hand stays where it starts)."""
import numpy as np

from walking.tasks import Task, TaskRows, critically_damped_kd


class HandUp(Task):
    name = "hand up"

    def __init__(self, robot):
        self.frame_id = robot.model.getFrameId("r_hand")
        self.target_m = None

    def rows(self, kin):
        z, vz = kin.position(self.frame_id)[2], kin.velocity(self.frame_id)[2]
        if self.target_m is None:
            self.target_m = z + 0.10
        a_des = 100.0 * (self.target_m - z) - critically_damped_kd(100.0) * vz
        J = kin.jacobian(self.frame_id)[2:3]
        return TaskRows(J, np.array([a_des - kin.drift(self.frame_id)[2]]), 10.0)


def make_task(robot):
    return HandUp(robot)

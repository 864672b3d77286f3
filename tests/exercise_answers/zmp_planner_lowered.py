"""A plausible wrong answer to zmp-planner: the method's cubic, 2 cm lower (a lower CoM
needs a smaller ZMP offset for the same acceleration, c_z / g, but not nearly enough)."""
import dataclasses

import numpy as np

from walking.com_planners import CoMPlanner, HermitePlanner
from walking.references import Reference, Trajectory


class Shifted(Trajectory):
    def __init__(self, plan, offset_m):
        self.plan, self.offset_m = plan, offset_m

    @property
    def duration_s(self):
        return self.plan.duration_s

    def evaluate(self, t):
        p, v, a = self.plan.evaluate(t)
        return Reference(p + self.offset_m, v, a)


class Lowered(CoMPlanner):
    name = "lowered"

    def __init__(self, lower_m=0.02):
        self.offset = np.array([0.0, 0.0, -lower_m])
        self.method, self.last = HermitePlanner(), None

    def phase_plan(self, ctx):
        unshifted = dataclasses.replace(ctx, com_world_m=ctx.com_world_m - self.offset,
                                        previous=self.last)
        self.last = self.method.phase_plan(unshifted)
        return Shifted(self.last, self.offset)


def make_planner():
    return Lowered()

"""Exercise 8: a task of your own (hand-up)."""

from __future__ import annotations

import numpy as np

from walking.exercises import runs
from walking.exercises.answers import answer_function, made
from walking.exercises.core import ANSWER_FILE, CheckResult, Exercise, Progress, at_most, shown
from walking.model import load_robot_model
from walking.presets import PRESETS

HAND_FRAME = "l_hand"
RAISE_M = 0.10  # above where the hand starts
TOLERANCE_M = 0.010  # within this of it
LAST_S = 2.0  # over the walk's last 2 s
PARAMS = PRESETS["classroom"].replace(distance=0.2)
SIGNATURE = "make_task(robot)"

STATEMENT = f"""
Write a task that holds the left hand (frame `{HAND_FRAME}`) {RAISE_M:g} m above where it
starts while the classroom gait walks {PARAMS.distance:g} m.

Hand in a Python file defining `{SIGNATURE}`, which returns a `walking.tasks.Task` (`robot`
is walking.model.load_robot_model()'s: `robot.model.getFrameId("{HAND_FRAME}")` gives the
frame). The check walks the classroom gait {PARAMS.distance:g} m with your task added to the
QP: PASS when the walk ends walked and DART's {HAND_FRAME} stays within
{TOLERANCE_M * 1000:g} mm of its start height + {RAISE_M:g} m over the walk's last
{LAST_S:g} s.

Helps: README, "A task of your own" (what a task reads of kin, the Cartesian example);
examples/cartesian_task.py; the QP tab lists your task's residual.
"""

TEMPLATE = '''"""hand_in.py for hand-up: make_task(robot) returns the task the walk adds."""
import numpy as np

from walking.tasks import Task, TaskRows


class LeftHand(Task):
    name = "left hand up"

    def __init__(self, robot):
        self.frame_id = robot.model.getFrameId("l_hand")

    def rows(self, kin):
        # TODO: ask for the hand's acceleration that holds it 0.10 m above its start
        # (kin.position, kin.velocity, kin.jacobian, kin.drift of self.frame_id).
        J = np.zeros((1, kin.robot.nv))
        return TaskRows(J, np.zeros(1), 0.0)


def make_task(robot):
    return LeftHand(robot)
'''


def check(path: str, progress: Progress) -> CheckResult:
    from walking.tasks import Task

    result = CheckResult("hand-up")
    make_task = answer_function(path, "make_task", SIGNATURE)
    task = made(path, make_task, SIGNATURE, Task, load_robot_model())
    walker = runs.walk(PARAMS, progress, extra_tasks=(task,))
    t = walker.log.arrays()["t"]
    last = np.flatnonzero(t >= t[-1] - LAST_S)
    start_m = float(runs.frame_heights_m(walker, HAND_FRAME, np.array([0]))[0])
    heights = runs.frame_heights_m(walker, HAND_FRAME, last)
    off = np.abs(heights - (start_m + RAISE_M))
    return result.add(
        runs.outcome(walker),
        shown(f"{HAND_FRAME} at the start", start_m, "m"),
        shown(f"{HAND_FRAME} over the last {LAST_S:g} s, lowest .. highest",
              f"{heights.min():.4f} .. {heights.max():.4f}", "m"),
        at_most(f"{HAND_FRAME}'s distance from start + {RAISE_M:g} m over the last "
                f"{LAST_S:g} s, worst", float(off.max()) * 1000, TOLERANCE_M * 1000, "mm"))


EXERCISE = Exercise(
    id="hand-up", number=8, title="A task of your own: the left hand up",
    concept="a task of your own", statement=STATEMENT, answer=ANSWER_FILE, check=check,
    template=TEMPLATE)

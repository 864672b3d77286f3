"""Exercise 1: the support polygon and the CoM offset."""

from __future__ import annotations

from walking.exercises import runs
from walking.exercises.core import (
    ANSWER_GAIT,
    CheckResult,
    Exercise,
    Progress,
    at_least,
    at_most,
)
from walking.params import WalkParams

DISTANCE_M = 0.1  # the walk the check runs
MIN_MARGIN_M = 0.015  # the CoM's ground point this far inside the stance foot, at least
MAX_SWAY_M = 0.085  # the CoM's lateral travel (its y from one side to the other), at most

STATEMENT = f"""
In single support the method holds the CoM above the stance foot's centre, moved `offset`
toward the walking line; the feet are `spread` from that line. Watch the black disc (the
CoM on the ground) and the green polygon (the feet DART reports in contact) in the app.

Make the robot balance statically on each foot and sway little: walk {DISTANCE_M:g} m with
the CoM's ground point at least {MIN_MARGIN_M * 1000:g} mm inside the stance foot during
every single support, and the CoM's sideways travel (its y, from one side to the other)
at most {MAX_SWAY_M * 1000:g} mm. The walk must end walked.

Helps: Gait tab (spread, offset); the Explain tab's support polygon and CoM notes; the
sole is 157 x 61 mm (walking.model.foot_corners_in_centre_frame).
"""


def check(params: WalkParams, progress: Progress) -> CheckResult:
    result = CheckResult("com-offset")
    walker = runs.walk(params.replace(distance=DISTANCE_M), progress)
    arrays = walker.log.arrays()
    margin = runs.com_margin_in_stance_foot_m(arrays)
    sway = float(arrays["com"][:, 1].max() - arrays["com"][:, 1].min())
    return result.add(
        runs.outcome(walker),
        at_least("CoM's ground point inside the stance foot, worst", margin * 1000,
                 MIN_MARGIN_M * 1000, "mm"),
        at_most("CoM's sideways travel", sway * 1000, MAX_SWAY_M * 1000, "mm"))


EXERCISE = Exercise(
    id="com-offset", number=1, title="Balance on each foot: the support polygon",
    concept="the support polygon and the CoM offset", statement=STATEMENT,
    answer=ANSWER_GAIT, check=check, start_preset="classroom")

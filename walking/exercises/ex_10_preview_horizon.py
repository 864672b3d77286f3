"""Exercise 10: how far ahead a pendulum planner must look (preview control). It stood
in the capture point's place (7) until step adjustment landed; it comes after the
course's nine now."""

from __future__ import annotations

from walking.exercises import runs
from walking.exercises.core import (
    ANSWER_GAIT,
    CheckResult,
    Exercise,
    Progress,
    at_most,
    equals,
)
from walking.params import WalkParams

DISTANCE_M = 0.52  # the walk the check runs: four of fast's steps
MAX_HORIZON_S = 0.8  # the planner may look this far ahead, at most
MAX_ZMP_OUTSIDE_M = 0.002  # the plan's ZMP this far outside the support polygon, at most

STATEMENT = f"""
The zmp-preview planner makes the CoM of the linear inverted pendulum follow a ZMP
reference on the feet, seeing that reference `preview_horizon` ahead (1.6 s in the
preset fast). A pendulum has to start moving before its ZMP does: the CoM leans toward
the next foot before the weight goes there. How far ahead is enough?

With the zmp-preview planner and a preview horizon of at most {MAX_HORIZON_S:g} s, make the
plan keep its ZMP within {MAX_ZMP_OUTSIDE_M * 1000:g} mm of the support polygon (the
feasibility check over the first {runs.CHECK_PLAN_STEPS} steps) and walk {DISTANCE_M:g} m to the
end (walked). Start from the fast gait and sweep the horizon down: where does the plan
start to need a ZMP off the feet, and where (in the walk) does it need it first?

Helps: Gait tab, the CoM planner folder (preview horizon, where the ZMP sits on the sole,
feedback); the light blue ghost line and the dark orange ZMP reference in the scene; the
Plan tab's ZMP line.
"""


def check(params: WalkParams, progress: Progress) -> CheckResult:
    params = params.replace(distance=DISTANCE_M)
    result = CheckResult("preview-horizon").add(
        equals("CoM planner", params.com_planner, "zmp-preview"),
        at_most("preview horizon", params.preview_horizon, MAX_HORIZON_S, "s"))
    if runs.stop_if_failing(result, "the feasibility check and the walk"):
        return result
    report = runs.feasibility(params, progress)
    result.add(at_most("the plan's ZMP outside the support polygon",
                       report.max_zmp_outside_m * 1000, MAX_ZMP_OUTSIDE_M * 1000, "mm"))
    if runs.stop_if_failing(result, "the walk"):
        return result
    return result.add(runs.outcome(runs.walk(params, progress)))


EXERCISE = Exercise(
    id="preview-horizon", number=10, title="Looking ahead: the preview horizon",
    concept="preview control of the ZMP",
    statement=STATEMENT, answer=ANSWER_GAIT, check=check, start_preset="fast")

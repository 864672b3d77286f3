"""Exercise 7: the capture point, and where the next foot must land to catch it."""

from __future__ import annotations

from walking.exercises import runs
from walking.exercises.core import (
    ANSWER_GAIT,
    CheckResult,
    Exercise,
    Progress,
    equals,
    shown,
)
from walking.fsm import mid_second_single_support_s
from walking.params import WalkParams
from walking.push_spec import PushSpec

PUSH_NS = 6.0  # the push's impulse [N s]
PUSH_DIRECTION_DEG = 90.0  # toward +y: the side of the foot that swings then
DISTANCE_M = 1.0  # the walk the check runs
T_SSP_S = 0.35  # fast's timing and step length, kept
STEP_LENGTH_M = 0.13


STATEMENT = f"""
A push of {PUSH_NS:g} N s toward +y in the middle of `fast`'s second single support (the
right foot carries, the left swings toward +y) makes the robot fall when the footsteps
cannot move (step adjustment off). The push changes the CoM's velocity at once, and with
it the capture point xi = c + c_dot / omega (omega = sqrt(g / CoM height)): the point
where the robot would have to put its centre of pressure to come to rest. It runs away
from the centre of pressure, xi_dot = omega (xi - p): once it has left the support
polygon, only a foot landing beyond it catches the robot.

With step adjustment off, and `fast`'s timing and step length kept (T_SSP {T_SSP_S:g} s,
step length {STEP_LENGTH_M:g} m), change the gait so that the planned footsteps catch that
push: the walk of {DISTANCE_M:g} m ends walked. Before you try: how far does the push move
the capture point (the robot weighs 28.3 kg), and where is the swing foot headed?

Helps: the pink disc (the measured capture point, with its trail) and the pink outline in
single support (the 1-step capture region: where a foot landing in the rest of the swing
would still catch the robot); the Plots tab's DCM charts; Walk tab, Push the robot; the
README, "Balance that reacts"; with step adjustment `dcm` (Walk tab, Balance) you can
watch where the controller puts the foot.
"""


def check(params: WalkParams, progress: Progress) -> CheckResult:
    params = params.replace(distance=DISTANCE_M)
    result = CheckResult("capture-point").add(
        equals("step adjustment", params.step_adjustment, "off"),
        equals("T_SSP", params.t_ssp, T_SSP_S),
        equals("step length", params.step_length, STEP_LENGTH_M),
        equals("CoM planner", params.com_planner, "zmp-preview"))
    if runs.stop_if_failing(result, "the pushed walk"):
        return result
    at = mid_second_single_support_s(params.t_dsp, params.t_ssp)  # the left foot swings
    result.add(shown("the push", f"{PUSH_NS:g} N s toward {PUSH_DIRECTION_DEG:g} deg at "
                                 f"t = {at:.4f} s"))
    walker = runs.walk(params, progress, pushes=(PushSpec(at, PUSH_NS, PUSH_DIRECTION_DEG),))
    dcm = walker.log.arrays()["dcm"]
    return result.add(shown("the measured capture point's furthest y", float(dcm[:, 1].max()),
                            "m"),
                      runs.outcome(walker))


EXERCISE = Exercise(
    id="capture-point", number=7, title="A push from the side: the capture point",
    concept="the capture point (DCM) and where to step", statement=STATEMENT,
    answer=ANSWER_GAIT, check=check, start_preset="fast",
    start_changes={"step_adjustment": "off"})

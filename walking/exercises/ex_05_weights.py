"""Exercise 5: task weights, and what the QP gives up first."""

from __future__ import annotations

from dataclasses import fields

from walking.exercises import runs
from walking.exercises.core import (
    ANSWER_GAIT,
    CheckResult,
    Exercise,
    Progress,
    at_most,
    equals,
    shown,
)
from walking.params import WalkParams

DISTANCE_M = 0.3  # the walk the check runs
FREE_GROUPS = ("weights", "gains")  # the answer may change these fields only
MAX_SWING_ERROR_M = 0.002  # the swing foot's RMS error, at most
MAX_SLIP_M = 0.001  # a stance foot's slide in one single support, at most
# seed-feasible's gait at 0.3 s phases with the method's own weights (WalkParams'
# defaults, the seed's).
_METHOD = WalkParams()
START_CHANGES = dict(
    t_dsp=0.3, t_ssp=0.3,
    **{name: getattr(_METHOD, name) for name in (
        "w_com_stand", "w_com_dsp", "w_com_ssp", "w_foot_stand", "w_foot_dsp",
        "w_foot_swing", "w_foot_stance", "w_pelvis", "kp_foot")})

STATEMENT = f"""
seed-feasible's gait at T_DSP = T_SSP = 0.3 s asks for a CoM motion the feet cannot carry
(the Plan tab: its ZMP leaves the feet by tens of centimetres), so the QP cannot meet
every task: the weights decide what it gives up first. With the method's own weights
(CoM 2, 5, 1; feet 3, 5, 3, 1) it gives up on the feet, and the robot falls.

Change only the task weights and gains (Controller tab) so that the QP gives up on the CoM
plan instead: the {DISTANCE_M:g} m walk ends walked, the swing foot follows its plan within
{MAX_SWING_ERROR_M * 1000:g} mm RMS and no stance foot slides more than
{MAX_SLIP_M * 1000:g} mm. The check prints the CoM's error: what was given up.

Helps: Controller tab (weights, gains); the QP tab (each task's weighted residual: who
is losing); Plots (CoM and feet, desired dashed).
"""


def changed_outside_weights(params: WalkParams, start: WalkParams) -> list[str]:
    return [f.name for f in fields(WalkParams) if f.metadata["group"] not in FREE_GROUPS
            and getattr(params, f.name) != getattr(start, f.name)]


def check(params: WalkParams, progress: Progress) -> CheckResult:
    start = EXERCISE.start
    assert start is not None
    changed = changed_outside_weights(params, start)
    result = CheckResult("weights").add(
        equals("fields changed besides the weights and gains", ", ".join(changed) or "none",
               "none"))
    if runs.stop_if_failing(result, "the walk"):
        return result
    walker = runs.walk(params.replace(distance=DISTANCE_M), progress)
    arrays = walker.log.arrays()
    com_error = runs.rms_m(arrays["com"], arrays["com_des"])
    return result.add(
        runs.outcome(walker),
        at_most("the swing foot's RMS error", runs.swing_rms_error_m(arrays) * 1000,
                MAX_SWING_ERROR_M * 1000, "mm"),
        at_most("a stance foot's slide in one single support, worst",
                runs.stance_slip_m(arrays) * 1000, MAX_SLIP_M * 1000, "mm"),
        shown("the CoM's RMS error (what the QP gave up)", com_error * 1000, "mm"))


EXERCISE = Exercise(
    id="weights", number=5, title="An impossible plan: what the QP gives up first",
    concept="task weights", statement=STATEMENT, answer=ANSWER_GAIT, check=check,
    start_preset="seed-feasible", start_changes=START_CHANGES)

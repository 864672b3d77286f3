"""Exercise 4: the two swing rules."""

from __future__ import annotations

import numpy as np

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

DISTANCE_M = 0.15  # the walk the check runs
MAX_T_SSP_S = 0.3  # quick swings: T_SSP at most this
MIN_STEP_M = 0.07  # and long ones: step length at least this
MAX_SWING_ACC_M_S2 = 11.0  # the planned swing's peak acceleration, at most
MIN_APEX_M = 0.015  # DART's swing foot clears the ground by this, at least
SWING_SAMPLES = 201

STATEMENT = f"""
The swing foot follows two cubic Hermite segments through the apex. The method gives
two rules for the velocity at the apex: finite-difference, v_m = (p1 - p0) / T_SSP, and
continuous-acceleration, which makes the two segments' accelerations meet there. They
ask different peak accelerations of the same step: the faster the swing, the more that
matters to the stance ankle that has to react them.

Walk quick, long steps: T_SSP at most {MAX_T_SSP_S:g} s, step length at least
{MIN_STEP_M:g} m, with the planned swing's peak acceleration (one mid-walk swing, the Plan
tab's) at most {MAX_SWING_ACC_M_S2:g} m/s^2. DART's swing foot must still clear the ground
by {MIN_APEX_M * 1000:g} mm in every swing, and the {DISTANCE_M:g} m walk must end walked.

Helps: the Plan tab (both rules side by side: position, velocity, acceleration); Gait tab
(swing rule, swing height, T_SSP, step length); examples/compare_swing_rules.py.
"""


def planned_peak_acceleration_m_s2(params: WalkParams) -> float:
    """The peak |acceleration| of one mid-walk swing under the answer's rule."""
    from walking.swing import make_swing_planner, mid_walk_swing

    _, _, _, acceleration = mid_walk_swing(params, make_swing_planner(params.swing_rule),
                                           SWING_SAMPLES)
    return float(np.linalg.norm(acceleration, axis=1).max())


def check(params: WalkParams, progress: Progress) -> CheckResult:
    params = params.replace(distance=DISTANCE_M)
    result = CheckResult("swing-rules").add(
        at_most("T_SSP", params.t_ssp, MAX_T_SSP_S, "s"),
        at_least("step length", params.step_length, MIN_STEP_M, "m"),
        at_most(f"the planned swing's peak acceleration ({params.swing_rule})",
                planned_peak_acceleration_m_s2(params), MAX_SWING_ACC_M_S2, "m/s^2"))
    if runs.stop_if_failing(result, "the walk"):
        return result
    walker = runs.walk(params, progress)
    arrays = walker.log.arrays()
    return result.add(
        runs.outcome(walker),
        at_least("the swing foot's highest point, lowest swing",
                 runs.swing_apex_m(arrays) * 1000, MIN_APEX_M * 1000, "mm"))


EXERCISE = Exercise(
    id="swing-rules", number=4, title="Quick steps: the two swing rules",
    concept="the swing's mid-point velocity rules", statement=STATEMENT, answer=ANSWER_GAIT,
    check=check, start_preset="classroom")

"""Exercise 6: joint and torque limits (why seed falls)."""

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
    equals,
    shown,
)
from walking.params import WalkParams

DISTANCE_M = 0.3  # the walk the check runs
MAX_PHASE_S = 0.2  # T_DSP and T_SSP at most this (the method's are 0.1 s)
MIN_STEP_M = 0.08  # the method's step length, at least
URDF_DAMPING = 1.0  # the URDF's joint damping [N m s/rad]: the robot's, not the answer's
JOINT_LIMIT_TOLERANCE_RAD = 1e-3  # beyond its range by more than this is a violation

STATEMENT = f"""
seed is the method's results section exactly, and it falls after two steps. Read why
before you walk it: the Plan tab (the torques its plan needs against the URDF's limits),
then walk it and watch the links turn red (torque limit) and orange (end of range), and
the QP tab's joints at a limit. The method's own gait ignores that iCub's joints have
ranges and motors have torque limits.

Keep the method's quick rhythm and long steps (T_DSP and T_SSP at most {MAX_PHASE_S:g} s,
step length at least {MIN_STEP_M:g} m) and iCub's real joints (torque and joint limits on,
the URDF's damping), and make it walk {DISTANCE_M:g} m to the end (walked) with no joint
beyond its range (DART's state).

Helps: the Plan tab; the QP tab (joints at a limit); Controller tab (the simulation
model); README, "Presets, and the truth about the method's own numbers".
"""


def check(params: WalkParams, progress: Progress) -> CheckResult:
    result = CheckResult("limits").add(
        at_most("T_DSP", params.t_dsp, MAX_PHASE_S, "s"),
        at_most("T_SSP", params.t_ssp, MAX_PHASE_S, "s"),
        at_least("step length", params.step_length, MIN_STEP_M, "m"),
        equals("torque limits", params.torque_limits, True),
        equals("joint limits", params.joint_limits, True),
        equals("joint damping [N m s/rad]", params.joint_damping, URDF_DAMPING))
    if runs.stop_if_failing(result, "the walk"):
        return result
    walker = runs.walk(params.replace(distance=DISTANCE_M), progress)
    arrays = walker.log.arrays()
    robot = walker.robot
    q = arrays["q_joints"]
    beyond = np.maximum(robot.lower_position_rad - q, q - robot.upper_position_rad)
    ticks_beyond = int(np.count_nonzero((beyond > JOINT_LIMIT_TOLERANCE_RAD).any(axis=1)))
    ratio = walker.stats.peak_tau_nm / robot.effort_limit_nm
    j = int(np.argmax(ratio))
    return result.add(
        runs.outcome(walker),
        at_most(f"ticks with a joint beyond its range by > "
                f"{JOINT_LIMIT_TOLERANCE_RAD * 1000:g} mrad", ticks_beyond, 0),
        shown(f"peak QP torque over its limit ({robot.joint_names[j]})", float(ratio[j])))


EXERCISE = Exercise(
    id="limits", number=6, title="Why seed falls: joint and torque limits",
    concept="joint and torque limits", statement=STATEMENT, answer=ANSWER_GAIT, check=check,
    start_preset="seed")

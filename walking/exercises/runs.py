"""What the checks run and measure: a walk in DART and what its log (DART's state) says,
the feasibility check of a plan. Every number here comes from a real run, never from
the answer's text.

The walker, the feasibility check and the compiled kernels are imported when a check
runs, not with the exercises: the app's server lists the exercises without loading DART
or numba (they belong to the process that runs the check).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from walking import model as M
from walking.errors import TaskError
from walking.exercises.core import BadAnswer, CheckResult, Measured, Progress, equals
from walking.footsteps import other_side
from walking.params import WalkParams
from walking.push_spec import PushSpec

if TYPE_CHECKING:
    from walking.com_planners import CoMPlanner
    from walking.feasibility import FeasibilityReport
    from walking.tasks import Task
    from walking.walker import Walker

# Steps of the plan the checks' feasibility check covers: the start, steady steps and
# the stop (a longer walk only repeats its steady steps).
CHECK_PLAN_STEPS = 4


def _quiet(_: str) -> None:
    return None


def walk(params: WalkParams, progress: Progress = _quiet, extra_tasks: tuple[Task, ...] = (),
         com_planner: CoMPlanner | None = None, pushes: tuple[PushSpec, ...] = ()) -> Walker:
    """Walk `params` in DART until it ends (walked, fell, a fault), pushed by `pushes`. A
    student's task or planner that raises is a BadAnswer naming the error."""
    from walking.walker import Walker

    progress("building the walker")
    walker = Walker(params, extra_tasks=extra_tasks, com_planner=com_planner)
    walker.schedule_pushes(list(pushes))
    planned = walker.planned_duration_s()

    def say() -> None:
        progress(f"walking in DART: {walker.time_s:.1f} of about {planned:.1f} s of sim time")

    say()
    try:
        walker.run(each_phase=say)
    except TaskError as err:
        raise BadAnswer(f"the task is not a valid task: {err}") from None
    except Exception as err:  # noqa: BLE001 -- a student's code failed inside the walk
        raise BadAnswer(f"the answer's code failed during the walk: "
                        f"{type(err).__name__}: {err}") from None
    return walker


def outcome(walker: Walker) -> Measured:
    """The walk's outcome (judged: it must be "walked")."""
    m = equals("the walk's outcome", walker.outcome, "walked")
    if walker.outcome != "walked":
        return Measured(m.name, f"{walker.outcome} ({walker.outcome_reason})", "", "walked",
                        False)
    return m


def feasibility(params: WalkParams, progress: Progress = _quiet,
                com_planner: CoMPlanner | None = None,
                max_steps: int = CHECK_PLAN_STEPS) -> FeasibilityReport:
    """The feasibility check (walking.feasibility) of `params`' plan over its first
    `max_steps` steps, with the student's planner if given."""
    from walking.feasibility import check_feasibility

    progress(f"the feasibility check of the plan (inverse dynamics, first {max_steps} steps)")
    try:
        return check_feasibility(params, max_steps=max_steps, com_planner=com_planner)
    except Exception as err:  # noqa: BLE001 -- a student's planner failed in the plan
        raise BadAnswer(f"the answer's code failed in the feasibility check: "
                        f"{type(err).__name__}: {err}") from None


def stop_if_failing(result: CheckResult, what: str) -> bool:
    """True (and `what` is recorded as not run) when something judged has failed
    already: a check does not run a walk whose verdict cannot change."""
    if result.failing:
        result.skip(f"{what} (the answer fails already)")
        return True
    return False


# ---------------------------------------------------------------------------- the log
def single_support_ticks(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per stance side, a mask of the ticks in which that foot alone carries the robot."""
    phases = arrays["phase"]
    return {side: phases == f"ssp_{other_side(side)}" for side in M.SIDES}


def foot_half_size_m() -> tuple[float, float]:
    """The support rectangle's half length and half width [m]."""
    corners = M.foot_corners_in_centre_frame()
    return float(np.abs(corners[:, 0]).max()), float(np.abs(corners[:, 1]).max())


def com_margin_in_stance_foot_m(arrays: dict[str, np.ndarray]) -> float:
    """The smallest distance of the CoM's ground point inside the stance foot's support
    rectangle over every single support (DART's CoM and feet; negative: outside)."""
    half_length, half_width = foot_half_size_m()
    worst = math.inf
    for side, mask in single_support_ticks(arrays).items():
        if not mask.any():
            continue
        rel = arrays["com"][mask, :2] - arrays[side][mask, :2]
        yaw = arrays[f"{side}_yaw"][mask]
        c, s = np.cos(yaw), np.sin(yaw)
        x = c * rel[:, 0] + s * rel[:, 1]  # in the foot's axes
        y = -s * rel[:, 0] + c * rel[:, 1]
        margin = np.minimum(half_length - np.abs(x), half_width - np.abs(y))
        worst = min(worst, float(margin.min()))
    return worst


def stance_slip_m(arrays: dict[str, np.ndarray]) -> float:
    """The largest horizontal travel of a stance foot during one single support, from
    where it was when the support began (DART's state)."""
    worst = 0.0
    for side, mask in single_support_ticks(arrays).items():
        feet = arrays[side][:, :2]
        start = np.flatnonzero(mask & ~np.roll(mask, 1))
        end = np.flatnonzero(mask & ~np.roll(mask, -1))
        for a, b in zip(start, end, strict=True):
            worst = max(worst, float(np.linalg.norm(feet[a:b + 1] - feet[a], axis=1).max()))
    return worst


def swing_apex_m(arrays: dict[str, np.ndarray]) -> float:
    """The lowest of the swings' highest points above the ground (DART's feet)."""
    lowest = math.inf
    for side, mask in single_support_ticks(arrays).items():
        swing = other_side(side)
        start = np.flatnonzero(mask & ~np.roll(mask, 1))
        end = np.flatnonzero(mask & ~np.roll(mask, -1))
        for a, b in zip(start, end, strict=True):
            lowest = min(lowest, float(arrays[swing][a:b + 1, 2].max()))
    return lowest


def swing_rms_error_m(arrays: dict[str, np.ndarray]) -> float:
    """RMS distance of the swing foot from its plan over every single support."""
    errors = []
    for side, mask in single_support_ticks(arrays).items():
        swing = other_side(side)
        errors.append(np.sum((arrays[swing][mask] - arrays[f"{swing}_des"][mask]) ** 2,
                             axis=1))
    both = np.concatenate(errors)
    return float(np.sqrt(both.mean())) if len(both) else math.nan


def frame_heights_m(walker: Walker, frame: str, ticks: np.ndarray) -> np.ndarray:
    """The height of `frame` at the logged `ticks`, by forward kinematics of DART's
    logged state (floating base and joints)."""
    arrays = walker.log.arrays()
    robot = walker.robot
    fid = robot.model.getFrameId(frame)
    data = robot.model.createData()
    out = np.empty(len(ticks))
    for k, i in enumerate(ticks):
        q = np.concatenate([arrays["q_base"][i], arrays["q_joints"][i]])
        pin.framesForwardKinematics(robot.model, data, q)
        out[k] = data.oMf[fid].translation[2]
    return out


def rms_m(a: np.ndarray, b: np.ndarray) -> float:
    """RMS of the distance between two (n, 3) position series."""
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1)))) if len(a) else math.nan

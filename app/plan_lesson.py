"""The Plan tab's lesson (`PlanLesson`): the feasibility report of the gait in the
parameter store and one full swing under both mid-point rules, computed in the sim
process, in a thread, once the gait has stayed unchanged for a moment and the walk is
paused (`PlanWorker`)."""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from app.protocol import PLAN_CHECK_MAX_STEPS, PlanLesson
from walking.params import WalkParams

# The lesson is recomputed once the gait in the store has stayed unchanged this long [s]
# (a slider drag sends a value per frame) and the walk is paused (about a second of work:
# commands are applied meanwhile).
PLAN_DEBOUNCE_S = 0.3
PLAN_SWING_SAMPLES = 61  # points of each swing-rule curve on the page


def gait_of(params: WalkParams) -> tuple[Any, ...]:
    """The values of the fields that shape the plan (those applying from the next step)."""
    from walking.params import step_fields

    return tuple(getattr(params, f) for f in step_fields())


def compute_plan_lesson(params: WalkParams) -> PlanLesson:
    """The feasibility report of `params`' plan and a full swing (2 x step_length forward,
    apex swing_height, T_SSP) under both mid-point rules. Runs in the sim process."""
    from walking.feasibility import check_feasibility
    from walking.params import SWING_RULES
    from walking.swing import make_swing_planner, mid_walk_swing

    report = check_feasibility(params, max_steps=PLAN_CHECK_MAX_STEPS)
    broken = {v.requirement: v for v in report.violations}
    swing = report.swing_pelvis_still
    checks = (
        ("centre of pressure (ZMP) inside the support polygon",
         not any(r.startswith("centre of pressure") for r in broken),
         f"worst {report.max_zmp_outside_m * 1000:.0f} mm outside (peak horizontal CoM "
         f"acceleration {report.peak_com_horizontal_acc_m_s2:.1f} m/s^2)"),
        ("friction needed within the pyramid",
         not any(r.startswith("friction") for r in broken),
         f"|F_xy| / F_z up to {report.max_friction_ratio:.2f}, allowed "
         f"{params.cone_mu:.2f}"),
        ("joint torques within the limits (single support)",
         not any(r.startswith("joint torque") for r in broken),
         f"{report.max_torque_joint} {report.max_torque_nm:.0f} N m, "
         f"{report.max_torque_ratio:.2f}x its limit"),
        ("the ground only pushes (the plan, and the swing alone with the pelvis still)",
         not any(r.startswith("unilateral") for r in broken),
         f"vertical force {swing.min_vertical_force_n:.0f} .. "
         f"{swing.max_vertical_force_n:.0f} N; {swing.worst_joint} "
         f"{swing.worst_joint_torque_nm:.0f} of {swing.worst_joint_limit_nm:.0f} N m"
         if swing is not None else
         f"plan {report.min_vertical_force_n:.0f} .. {report.max_vertical_force_n:.0f} N; "
         "the swing alone not checked (out of reach with the pelvis still)"),
    )
    curves = {}
    for rule in SWING_RULES:
        ts, position, velocity, acceleration = mid_walk_swing(
            params, make_swing_planner(rule), PLAN_SWING_SAMPLES)
        curves[rule] = (position, velocity, acceleration)
    return PlanLesson(gait_of(params), report.feasible, checks, ts, curves, params.swing_rule)


class PlanWorker:
    """Keeps the lesson of the store's gait, recomputed in a thread (sim process).

    The sim loop calls `gait_changed` when the store's gait may have changed and `poll`
    once per loop turn; `lesson` is the latest lesson (None until the first one).

    Args:
        warn: posts a notice (a failed check is told, and not retried until the gait
            changes).
    """

    def __init__(self, warn: Any) -> None:
        self._warn = warn
        self.lesson: PlanLesson | None = None
        self._due_s = 0.0  # recompute from this time on (perf_counter)
        self._thread: threading.Thread | None = None
        self._result: PlanLesson | None = None  # set by the thread

    def gait_changed(self) -> None:
        """Recompute once the gait has been steady for PLAN_DEBOUNCE_S."""
        self._due_s = time.perf_counter() + PLAN_DEBOUNCE_S

    def is_current(self, params: WalkParams) -> bool:
        return self.lesson is not None and self.lesson.gait == gait_of(params)

    def poll(self, params: WalkParams, running: bool) -> bool:
        """Adopt a finished computation, or start one for `params` if it is due and the
        walk is paused. True if `lesson` changed."""
        changed = False
        if self._thread is not None:
            if self._thread.is_alive():
                return False
            self._thread = None
            if self._result is not None:
                self.lesson, self._result = self._result, None
                changed = True
        if self.is_current(params) or running or time.perf_counter() < self._due_s:
            return changed

        def work() -> None:
            try:
                self._result = compute_plan_lesson(params)
            except Exception as err:  # noqa: BLE001 -- told, and the walk goes on
                self._warn(f"the plan's check failed: {err!r}")
                self._due_s = math.inf  # not again until the gait changes

        self._thread = threading.Thread(target=work, name="plan", daemon=True)
        self._thread.start()
        return changed

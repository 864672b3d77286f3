"""How a walk ends, judged from DART's state: falls, faults, touchdowns.

- A fall (`FallDetector`): a non-finite state, the pelvis too low or tilted too far, or a
  body other than the feet at the ground (checked every NON_FOOT_CHECK_EVERY_TICKS ticks),
  all from the state read from DART at the tick, so within one tick of the event.
- A fault: the controller stopped the walk (no usable QP solution for too long, or the
  walk not ended long after its plan): the walker declares it. When the QP stops with
  the capture point (the DCM, from DART's CoM) outside the feet on the ground, it is a
  fall instead (`Verdict.declare_qp_failed`): no CoP under the feet can bring the CoM back
  (the 0-step capture region is the support polygon) and no controller is left to step,
  so the robot is falling; the QP of a falling robot often fails before its pelvis tilts
  past FALL_TILT_RAD (which of the two comes first is chaotic on the method's seed).
- A touchdown (`swing_over`): a swing ends when its planned time is up and DART reports
  the swing foot on the ground (its vertical force above TOUCHDOWN_FORCE_N), or when it
  has waited TOUCHDOWN_WAIT_MAX_S for that (a swing that timed out in the air). A foot
  that lands up to TOUCHDOWN_EARLY_S before its planned end is held where it landed until
  then (the phase ends as planned).

`Verdict` holds it: "walked" (standing at the end), "fell", "fault", "stopped"
(a time limit came first) or "" while the walk goes on, with its reason and time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from walking.balance import inside_feet_m
from walking.kinematics import Kinematics

# --- falls ---
FALL_PELVIS_HEIGHT_M = 0.30  # pelvis origin below this (standing: about 0.58 m)
FALL_TILT_RAD = 0.7  # pelvis z axis this far from vertical
NON_FOOT_CONTACT_M = 0.05  # a non-foot body's origin this close to the ground
# Non-foot bodies are checked every this many ticks (10 ms: falls are to be caught within
# 20 ms); height, tilt and finiteness every tick.
NON_FOOT_CHECK_EVERY_TICKS = 10
# A pelvis z-axis component above this is surely within FALL_TILT_RAD (the margin keeps
# the shortcut on the safe side of acos' rounding).
_UPRIGHT_COS = math.cos(FALL_TILT_RAD) + 1e-9
# --- touchdown ---
TOUCHDOWN_FORCE_N = 5.0  # vertical force on the swing foot that counts as touchdown
TOUCHDOWN_WAIT_MAX_S = 0.1  # longest wait for touchdown after the planned swing end
# A foot whose sole centre is this low counts as on the ground when the QP fails [m]
# (standing, it is at 0 to within DART's penetration).
FOOT_ON_GROUND_HEIGHT_M = 0.005
# A phase is over this close to its planned duration [s] (phase time is a sum of ticks).
PHASE_END_TOLERANCE_S = 1e-9
# A touchdown this long before the planned swing end holds the swing foot where it landed
# until the planned end (the phase ends then, as planned). The swing foot tracks its
# reference about 0.1 mm low, so it lands a few milliseconds early (1-8 ms on fast and
# seed-feasible); following its reference on, still above the ground, its task lifted the
# landed foot back up and it landed a second time (every swing of both bounced so).
TOUCHDOWN_EARLY_S = 0.02


def swing_over(phase_time_s: float, duration_s: float, swing_side: str | None,
               force_left_n: float, force_right_n: float) -> tuple[bool, bool, bool]:
    """(the phase is over, the swing foot has touched down, the swing foot has landed
    early and is to be held where it is) at `phase_time_s` of a phase of `duration_s`
    whose swing foot is `swing_side` (None: no swing), given DART's vertical force on each
    foot (module docstring)."""
    early_s = TOUCHDOWN_EARLY_S if swing_side is not None else 0.0
    if phase_time_s < duration_s - early_s - PHASE_END_TOLERANCE_S:
        return False, False, False
    if swing_side is None:
        return True, False, False
    landed = (force_left_n if swing_side == "left" else force_right_n) > TOUCHDOWN_FORCE_N
    if phase_time_s < duration_s - PHASE_END_TOLERANCE_S:
        return False, landed, landed
    return landed or phase_time_s - duration_s >= TOUCHDOWN_WAIT_MAX_S, landed, False


class VerdictField:
    """An attribute of a walker read from its `verdict` (a Verdict) under the same name:
    `fell = VerdictField()` in the walker's class makes `walker.fell` its verdict's."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, walker: Any, owner: type | None = None) -> Any:
        return self if walker is None else getattr(walker.verdict, self.name)

    def __set__(self, walker: Any, value: Any) -> None:
        raise AttributeError(f"{self.name} is the verdict's: read-only")


class FallDetector:
    """Fall detection on the state read from DART this tick (module docstring)."""

    def __init__(self, pelvis_frame_id: int, non_foot_frame_ids: list[int]) -> None:
        self._pelvis = pelvis_frame_id
        self.non_foot_frame_ids = non_foot_frame_ids
        self._ticks_since_body_check = NON_FOOT_CHECK_EVERY_TICKS

    def reset(self) -> None:
        self._ticks_since_body_check = NON_FOOT_CHECK_EVERY_TICKS

    def checkpoint_state(self) -> int:
        return self._ticks_since_body_check

    def restore_state(self, state: int) -> None:
        self._ticks_since_body_check = state

    def check(self, kin: Kinematics, q: np.ndarray, v: np.ndarray) -> str:
        """Why the robot has fallen, or "" (kin updated at q, v this tick)."""
        if not math.isfinite(q.sum() + v.sum()):  # NaN and inf propagate through sums
            return "non-finite simulation state"
        height = kin.position(self._pelvis)[2]
        cos_tilt = kin.rotation(self._pelvis)[2, 2]
        # The tilt angle (an acos) only when the pelvis z axis is not clearly upright.
        tilt = (math.acos(max(-1.0, min(1.0, cos_tilt))) if cos_tilt < _UPRIGHT_COS
                else 0.0)
        reason = ""
        if height < FALL_PELVIS_HEIGHT_M:
            reason = (f"pelvis height {beyond(height, FALL_PELVIS_HEIGHT_M)} m < "
                      f"{FALL_PELVIS_HEIGHT_M} m")
        elif tilt > FALL_TILT_RAD:
            reason = f"pelvis tilt {beyond(tilt, FALL_TILT_RAD)} rad > {FALL_TILT_RAD} rad"
        elif self._ticks_since_body_check >= NON_FOOT_CHECK_EVERY_TICKS:
            self._ticks_since_body_check = 0
            low = min(kin.position(fid)[2] for fid in self.non_foot_frame_ids)
            if low < NON_FOOT_CONTACT_M:
                reason = f"a non-foot body touched the ground (height {low:.3f} m)"
        self._ticks_since_body_check += 1
        return reason


class Verdict:
    """The walk's verdict so far (module docstring); `message` is the last thing said."""

    def __init__(self) -> None:
        self.fell = False
        self.fall_reason = ""
        self.fall_time_s: float | None = None
        self.fault = ""  # set when the controller stopped the walk
        self.fault_time_s: float | None = None
        self.stopped_reason = ""  # set when a time limit ended the walk
        self.stopped_time_s: float | None = None
        self.finish_time_s: float | None = None  # when the walk ended standing
        self.message = ""

    def checkpoint_state(self) -> dict:
        return dict(vars(self))  # strings, floats, None

    def restore_state(self, state: dict) -> None:
        vars(self).update(state)

    def declare_fall(self, reason: str, t_s: float) -> None:
        self.fell = True
        self.fall_reason = reason
        self.fall_time_s = t_s
        self.message = f"fell at t = {t_s:.3f} s: {reason}"

    def declare_fault(self, reason: str, t_s: float) -> None:
        self.fault = reason
        self.fault_time_s = t_s
        self.message = f"stopped at t = {t_s:.3f} s: {reason}"

    def declare_qp_failed(self, ticks: int, t_s: float, dcm_xy_m: np.ndarray,
                          kin: Kinematics, foot_frame_ids: dict[str, int],
                          force_left_n: float, force_right_n: float) -> None:
        """The QP found no solution for `ticks` ticks in a row and the controller stops: a
        fall if the capture point is outside the feet on the ground (DART's vertical force
        on them above TOUCHDOWN_FORCE_N, or their sole's centre below
        FOOT_ON_GROUND_HEIGHT_M: DART drops a loaded foot's contact for a tick at times, and
        at the first tick; their poses from `kin`), else a fault (module docstring)."""
        reason = f"QP failed for {ticks} ticks in a row ({self.message})"
        forces_n = {"left": force_left_n, "right": force_right_n}
        positions = {s: kin.position(frame) for s, frame in foot_frame_ids.items()}
        on_ground = [s for s, f in forces_n.items()
                     if f > TOUCHDOWN_FORCE_N or positions[s][2] < FOOT_ON_GROUND_HEIGHT_M]
        rotations = {s: kin.rotation(foot_frame_ids[s]) for s in on_ground}
        inside_m = inside_feet_m(
            dcm_xy_m, {s: positions[s][:2] for s in on_ground},
            {s: math.atan2(r[1, 0], r[0, 0]) for s, r in rotations.items()})
        if inside_m < 0.0:
            where = ("no foot on the ground" if not on_ground else
                     f"the capture point {-inside_m * 1e3:.0f} mm outside the feet")
            self.declare_fall(f"falling: {where} when the {reason}", t_s)
        else:
            self.declare_fault(f"{reason}; walk stopped (the capture point "
                               f"{inside_m * 1e3:.0f} mm inside the feet)", t_s)

    def declare_stopped(self, reason: str, t_s: float) -> None:
        self.stopped_reason = reason
        self.stopped_time_s = t_s
        self.message = f"stopped at t = {t_s:.3f} s: {reason}"

    def walk_on(self) -> None:
        """A walk that ended standing goes again: no finish, no time limit yet."""
        self.finish_time_s = None
        self.stopped_reason = ""
        self.stopped_time_s = None

    @property
    def over(self) -> bool:
        """Fallen or stopped by a fault: nothing more happens."""
        return self.fell or bool(self.fault)

    def outcome(self, standing_at_end: bool) -> str:
        if self.fell:
            return "fell"
        if self.fault:
            return "fault"
        if standing_at_end:
            return "walked"
        return "stopped" if self.stopped_reason else ""

    def reason(self, outcome: str) -> str:
        """Why the walk ended as `outcome` (one of `outcome()`'s answers)."""
        return {"fell": self.fall_reason, "fault": self.fault,
                "walked": "standing at the end of the walk",
                "stopped": self.stopped_reason, "": ""}[outcome]

    def time_s(self, outcome: str) -> float | None:
        """When the walk ended as `outcome` [s of sim time] (None while it goes on)."""
        return {"fell": self.fall_time_s, "fault": self.fault_time_s,
                "walked": self.finish_time_s, "stopped": self.stopped_time_s,
                "": None}[outcome]


def beyond(value: float, limit: float, min_digits: int = 2, max_digits: int = 6) -> str:
    """`value` with enough decimals (at least `min_digits`) to differ from `limit` as
    printed: a tilt of 0.7004 rad past a 0.7 rad limit reads "0.7004", not "0.70"."""
    for digits in range(min_digits, max_digits + 1):
        if round(value, digits) != round(limit, digits):
            return f"{value:.{digits}f}"
    return f"{value:.{max_digits}f}"

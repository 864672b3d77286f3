"""How a push ended, for the notices and the status: "caught in 1.2 s" or "fell at
t = 1.94 s: pelvis tilt ...".

A push is caught once the CoM is back near its plan and stays there: its horizontal
distance from the plan's CoM within CAUGHT_COM_ERROR_M of what it was when the push
came, for CAUGHT_HOLD_S of sim time; the push took as long as from its start to the
start of that hold. A fall or a controller fault before then ends the push's story
too; a robot still standing but off its plan VERDICT_WINDOW_S after the push is said
to be so. The sim process feeds `PushWatch` from its loop (`app.sim_process`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CAUGHT_COM_ERROR_M = 0.01
CAUGHT_HOLD_S = 0.3
VERDICT_WINDOW_S = 5.0
CHECK_EVERY_TICKS = 10  # the CoM error is looked at every this many 1 ms ticks
TIME_EPS_S = 1e-9  # sim times are sums of 1 ms steps


@dataclass
class PushWatch:
    """One push being watched: `observe` it until it returns a verdict.

    Args:
        t_push_s: the sim time the push started.
        what: how the push is named in the verdict ("push of 5.0 N s forward").
        error_at_push_m: the CoM's horizontal distance from its plan when it came.
    """

    t_push_s: float
    what: str
    error_at_push_m: float
    _hold_start_s: float | None = None
    _left_plan: bool = False  # the error went beyond the band once

    def observe(self, t_s: float, com_error_m: float, fell: bool = False,
                fall_reason: str = "", fault: str = "") -> str | None:
        """The verdict once there is one, else None (call again later)."""
        after = t_s - self.t_push_s
        if fell:
            return (f"{self.what}: fell at t = {t_s:.2f} s ({after:.2f} s after the push): "
                    f"{fall_reason}")
        if fault:
            return f"{self.what}: the controller stopped the walk {after:.2f} s later: {fault}"
        band = self.error_at_push_m + CAUGHT_COM_ERROR_M
        if com_error_m > band:
            self._left_plan = True
            self._hold_start_s = None
        elif self._hold_start_s is None:
            self._hold_start_s = t_s
        held_s = -1.0 if self._hold_start_s is None else t_s - self._hold_start_s
        if self._hold_start_s is not None and held_s >= CAUGHT_HOLD_S - TIME_EPS_S:
            took = self._hold_start_s - self.t_push_s
            if not self._left_plan:
                return (f"{self.what}: caught at once (the CoM stayed within "
                        f"{CAUGHT_COM_ERROR_M * 1000:.0f} mm of its plan)")
            return (f"{self.what}: caught in {took:.1f} s (the CoM back within "
                    f"{CAUGHT_COM_ERROR_M * 1000:.0f} mm of its plan)")
        if after >= VERDICT_WINDOW_S:
            return (f"{self.what}: still standing {after:.1f} s after the push, the CoM "
                    f"{com_error_m * 1000:.0f} mm off its plan")
        return None


def horizontal_error_m(com_m: np.ndarray, com_des_m: np.ndarray) -> float:
    """The CoM's horizontal distance from its plan."""
    d = np.asarray(com_m, float)[:2] - np.asarray(com_des_m, float)[:2]
    return float(np.hypot(d[0], d[1]))

"""References: what a point is asked to follow, and what the walker's tasks follow at
each tick.

A reference trajectory (`Trajectory`) gives a point's desired position, velocity and
acceleration (`Reference`) at any time of a phase; the CoM planners (walking.com_planners)
and the swing planners (walking.swing) return them. The walker samples each once per
phase, at every control tick of it (`Trajectory.samples`), and at each tick picks the
rows of its tasks from those samples (`walking_references`, compiled): so a planner of
a student's needs only `duration_s` and `evaluate(t)`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from walking.footsteps import yaw_rotation
from walking.jit import compiled
from walking.model import SIDES
from walking.splines import CubicHermite

# While waiting for touchdown after the planned swing end, the swing-foot reference keeps
# descending at this speed. Without it the reference stops exactly at z = 0 with zero
# velocity, the foot can hover a fraction of a millimetre above the ground without
# contact, the one-foot phase drags on for the whole wait and the stance ankle saturates
# (measured: the method's geometry fell at every T <= 0.4 s without it).
TOUCHDOWN_DESCENT_M_S = 0.2
# The rows of TickReferences.rows: CoM, left foot, right foot (position, velocity,
# acceleration each).
COM_ROW, FOOT_ROW = 0, {"left": 3, "right": 6}


class Reference(NamedTuple):
    """Desired position, velocity and acceleration of a point (world frame, SI)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class Trajectory:
    """A point's reference over a phase, [0, duration_s], held at its end beyond it.

    Subclass it and define `duration_s` and `evaluate(t)`. `positions` (for drawing) and
    `samples` (what the walker's loop reads at every tick) call `evaluate`; override them
    where the trajectory has a faster way (the method's splines and the preview plan do).
    """

    @property
    def duration_s(self) -> float:
        raise NotImplementedError(f"{type(self).__name__} must define duration_s")

    def evaluate(self, t: float) -> Reference:
        """Position, velocity, acceleration at phase time t (held beyond the end)."""
        raise NotImplementedError(f"{type(self).__name__}.evaluate(t) must return a "
                                  "Reference")

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """Positions at many times (len(ts), 3), for drawing."""
        return np.array([np.asarray(self.evaluate(float(t)).position, float) for t in ts])

    def samples(self, dt_s: float) -> np.ndarray:
        """(n, 3, 3): position, velocity, acceleration at t = k dt_s for k = 0..n-1, the
        last at or past the end (what the control loop indexes)."""
        n = int(round(self.duration_s / dt_s)) + 1
        return np.array([np.array(self.evaluate(k * dt_s), float).reshape(3, 3)
                         for k in range(n)])


def samples_of(trajectory: Trajectory, dt_s: float) -> np.ndarray:
    """`trajectory.samples(dt_s)` as one C-contiguous array, also for a trajectory that
    defines only `duration_s` and `evaluate` (Trajectory's default then)."""
    own = getattr(trajectory, "samples", None)
    values = own(dt_s) if callable(own) else Trajectory.samples(trajectory, dt_s)
    out = np.ascontiguousarray(values, dtype=float)
    if out.ndim != 3 or out.shape[1:] != (3, 3) or len(out) == 0:
        raise ValueError(f"{type(trajectory).__name__}.samples({dt_s}) gave shape "
                         f"{out.shape}, expected (n, 3, 3) with n >= 1")
    return out


class TickReferences:
    """What the walker's tasks follow at each tick, from the phase's plan.

    - `rows` (9, 3): position, velocity and acceleration of the CoM, the left foot and the
      right foot (WalkingTasks' reference rows): the CoM's from its plan's samples, the
      swing foot's from its swing's (then descending at TOUCHDOWN_DESCENT_M_S while it
      waits for touchdown), the other foot at its anchor (where it was as the phase
      began);
    - `rotations` (4, 3, 3) and `angular` (4, 2, 3): the desired orientations of the left
      foot, the right foot, the chest and the pelvis, and their angular velocity and
      acceleration (world axes): each foot at its heading (the swing foot's turning over
      the swing), the chest and the pelvis at the mean of the feet's headings.
    """

    def __init__(self, rotations_at_zero_yaw: np.ndarray, dt_s: float) -> None:
        """`rotations_at_zero_yaw`: the four frames' orientations at heading 0."""
        self._zero_yaw = np.array(rotations_at_zero_yaw, float)
        self._dt = dt_s
        self.rows = np.zeros((9, 3))
        self.rotations = self._zero_yaw.copy()
        self.angular = np.zeros((4, 2, 3))
        self._com_samples = np.zeros((1, 3, 3))
        self._swing_samples = np.zeros((1, 3, 3))
        self._swing_duration_s = 0.0
        self._swing_row = -1
        self._swing_side: str | None = None
        self._swing_held = False
        self._feet_yaw = {s: 0.0 for s in SIDES}
        self._swing_yaw: CubicHermite | None = None

    @property
    def turning(self) -> bool:
        """The swing foot turns in this phase (its orientation changes with time)."""
        return self._swing_yaw is not None

    def start_phase(self, com: Trajectory, swing: Trajectory | None, swing_side: str | None,
                    swing_yaw: CubicHermite | None, feet_world_m: dict[str, np.ndarray],
                    feet_yaw_rad: dict[str, float]) -> None:
        """Sample a phase's plans once (the CoM's, and the swing foot's and its heading in
        a single support) and anchor the feet where they are (`feet_world_m`) at their
        landed headings (`feet_yaw_rad`)."""
        self._com_samples = samples_of(com, self._dt)
        self._swing_side = swing_side
        self._swing_held = False
        self._feet_yaw = dict(feet_yaw_rad)
        self._swing_yaw = swing_yaw
        for s in SIDES:
            row = FOOT_ROW[s]
            self.rows[row] = feet_world_m[s]
            self.rows[row + 1:row + 3] = 0.0
        if swing is not None and swing_side is not None:
            self._swing_samples = samples_of(swing, self._dt)
            self._swing_duration_s = float(swing.duration_s)
            self._swing_row = FOOT_ROW[swing_side]
        else:
            self._swing_row = -1
        self.fill_rotations(0.0)

    def hold_swing(self, position_world_m: np.ndarray, t_s: float) -> None:
        """From phase time `t_s` on, the swing foot's reference is `position_world_m` at
        rest (it has landed before the planned end: walking.outcome.TOUCHDOWN_EARLY_S).
        Once held, it stays held for the rest of the phase."""
        if self._swing_held:
            return
        samples = self._swing_samples.copy()
        k = min(int(t_s / self._dt + 0.5), samples.shape[0] - 1)
        samples[k:, 0] = position_world_m
        samples[k:, 1:] = 0.0
        self._swing_samples = samples
        self._swing_held = True

    def fill(self, t_s: float) -> np.ndarray:
        """The rows at phase time `t_s` (walking_references), refilled in place."""
        walking_references(self._com_samples, self._swing_samples, self._swing_duration_s,
                           self._swing_row, t_s, self._dt, TOUCHDOWN_DESCENT_M_S, self.rows)
        return self.rows

    def fill_rotations(self, t_s: float) -> None:
        """The orientations and angular rows at phase time `t_s`, refilled in place."""
        yaw = dict(self._feet_yaw)
        rate = {s: 0.0 for s in SIDES}
        rate_dot = {s: 0.0 for s in SIDES}
        side = self._swing_side
        if self._swing_yaw is not None and side is not None:
            y, yd, ydd = self._swing_yaw.evaluate(min(t_s, self._swing_yaw.duration_s))
            yaw[side], rate[side], rate_dot[side] = float(y[0]), float(yd[0]), float(ydd[0])
        yaws = (yaw["left"], yaw["right"], (yaw["left"] + yaw["right"]) / 2)
        rates = (rate["left"], rate["right"], (rate["left"] + rate["right"]) / 2)
        rates_dot = (rate_dot["left"], rate_dot["right"],
                     (rate_dot["left"] + rate_dot["right"]) / 2)
        for k in range(4):
            j = min(k, 2)  # chest and pelvis share the mean heading
            self.rotations[k] = yaw_rotation(yaws[j]) @ self._zero_yaw[k]
            self.angular[k, 0, 2] = rates[j]
            self.angular[k, 1, 2] = rates_dot[j]

    def now(self, t_s: float) -> tuple[Reference, dict[str, Reference]]:
        """The CoM's and the feet's references at `t_s`, as Reference tuples (copies)."""
        rows = self.fill(t_s).copy()
        com = Reference(rows[COM_ROW], rows[COM_ROW + 1], rows[COM_ROW + 2])
        feet = {s: Reference(rows[FOOT_ROW[s]], rows[FOOT_ROW[s] + 1], rows[FOOT_ROW[s] + 2])
                for s in SIDES}
        return com, feet


# ---------------------------------------------------------------------------- compiled
@compiled
def walking_references(com_samples: np.ndarray, swing_samples: np.ndarray,
                       swing_duration_s: float, swing_row: int, t: float, dt_s: float,
                       descent_m_s: float, out: np.ndarray) -> None:
    """The walker's references at phase time t into `out` (9, 3), the rows of
    walking.tasks.WalkingTasks: position, velocity, acceleration of the CoM, the left foot
    and the right foot.

    - the CoM: the phase plan's sample nearest t (`com_samples` (n, 3, 3), one every dt_s
      from the phase start: Trajectory.samples), its last one beyond the end;
    - the swing foot (rows swing_row..+3; -1 when no foot swings): its swing's sample
      nearest t (`swing_samples`, the same form) up to the swing's end, then, once overdue
      (t > swing_duration_s), descending at `descent_m_s` from where the swing ended;
    - the other foot's rows are left as they are (the phase's anchor, set at its start).
    """
    k = min(int(t / dt_s + 0.5), com_samples.shape[0] - 1)
    out[0:3] = com_samples[k]
    if swing_row < 0:
        return
    j = min(int(t / dt_s + 0.5), swing_samples.shape[0] - 1)
    rows = out[swing_row:swing_row + 3]
    rows[:] = swing_samples[j]
    overdue = t - swing_duration_s
    if overdue > 0:
        rows[0] = swing_samples[swing_samples.shape[0] - 1, 0]
        rows[0, 2] += overdue * -descent_m_s
        for c in range(3):
            rows[1, c] = 0.0
            rows[2, c] = 0.0
        rows[1, 2] = -descent_m_s

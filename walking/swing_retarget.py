"""The rest of a swing, re-planned when its footstep or its end time moves (DCM step
adjustment, walking.balance).

A quintic p(t) = sum_k c_k t^k on [0, T] is fixed by position, velocity and acceleration
at both ends: with c0 = p0, c1 = v0, c2 = a0 / 2 and r0, r1, r2 what the end conditions
still need (r0 = p1 - (c0 + c1 T + c2 T^2), r1 = v1 - (c1 + 2 c2 T), r2 = a1 - 2 c2),

    c3 = (10 r0 - 4 r1 T + r2 T^2 / 2) / T^3
    c4 = (-15 r0 + 7 r1 T - r2 T^2) / T^4
    c5 = (6 r0 - 3 r1 T + r2 T^2 / 2) / T^5.

`RetargetedSwing` starts from the swing reference's position, velocity and acceleration at
the instant of the change, so the reference stays continuous up to the acceleration:

- x, y: one quintic to the new footstep, at rest (zero velocity and acceleration) at the
  swing's (new) end;
- z: while the apex is ahead, a quintic to the apex height (at rest) and another from there
  to the ground; the apex keeps its share of the time left (a swing made shorter has its
  apex sooner); once the apex is behind, one quintic to the ground.

Re-planning from its own state toward the same footstep and end gives the same curves (a
quintic is fixed by its six end conditions), so the re-plan rate changes nothing. Beyond
its end the foot holds its footstep and keeps descending (the walker's wait for
touchdown, walking.references.TOUCHDOWN_DESCENT_M_S).
"""

from __future__ import annotations

import numpy as np

from walking.jit import compiled

# Closer than this to the apex, z is re-planned straight to the ground [s] (a quintic to
# the apex in less time would ask for large accelerations).
APEX_REPLAN_MIN_S = 0.02


@compiled
def quintic_coefficients(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray,
                         v1: np.ndarray, a1: np.ndarray, duration_s: float,
                         out: np.ndarray) -> None:
    """Coefficients c_0..c_5 (rows of `out`, (6, d)) of the quintic on [0, duration_s]
    with (p0, v0, a0) at its start and (p1, v1, a1) at its end (module docstring)."""
    T = duration_s
    T2 = T * T
    for j in range(out.shape[1]):
        c0, c1, c2 = p0[j], v0[j], a0[j] / 2.0
        r0 = p1[j] - (c0 + c1 * T + c2 * T2)
        r1 = v1[j] - (c1 + 2.0 * c2 * T)
        r2 = a1[j] - 2.0 * c2
        out[0, j] = c0
        out[1, j] = c1
        out[2, j] = c2
        out[3, j] = (10.0 * r0 - 4.0 * r1 * T + 0.5 * r2 * T2) / (T2 * T)
        out[4, j] = (-15.0 * r0 + 7.0 * r1 * T - r2 * T2) / (T2 * T2)
        out[5, j] = (6.0 * r0 - 3.0 * r1 * T + 0.5 * r2 * T2) / (T2 * T2 * T)


@compiled
def quintic_at(c: np.ndarray, s: float, out: np.ndarray, column: int) -> None:
    """Position, velocity, acceleration (rows of `out`) of the quintic with coefficients
    c (6, d) at s, into columns column..column + d of `out` (3, >= column + d)."""
    for j in range(c.shape[1]):
        out[0, column + j] = c[0, j] + s * (c[1, j] + s * (c[2, j] + s * (
            c[3, j] + s * (c[4, j] + s * c[5, j]))))
        out[1, column + j] = c[1, j] + s * (2.0 * c[2, j] + s * (3.0 * c[3, j] + s * (
            4.0 * c[4, j] + s * 5.0 * c[5, j])))
        out[2, column + j] = 2.0 * c[2, j] + s * (6.0 * c[3, j] + s * (
            12.0 * c[4, j] + s * 20.0 * c[5, j]))


class RetargetedSwing:
    """A swing whose footstep or end moved (module docstring)."""

    def __init__(self, apex_time_s: float, apex_height_m: float, end_s: float,
                 target_xy: np.ndarray) -> None:
        """The swing as planned: its apex (phase time, height), its end (phase time) and
        its footstep (x, y)."""
        self.apex_time_s = apex_time_s  # phase time of the apex (moves with the end)
        self.apex_height_m = apex_height_m
        self.end_s = end_s
        self.target = np.array([target_xy[0], target_xy[1], 0.0])
        self._t0 = 0.0
        self._horizontal = np.zeros((6, 2))
        self._rise = np.zeros((6, 1))  # z to the apex (used while t < apex_time_s)
        self._fall = np.zeros((6, 1))  # z from the apex, or from t0 once past it
        self._fall_t0 = 0.0
        self._zero = np.zeros(2)
        self._apex = np.array([apex_height_m])

    def retarget(self, t: float, state: np.ndarray, target_xy: np.ndarray, end_s: float
                 ) -> None:
        """From phase time t and the reference `state` (3, 3: rows p, v, a) there, to
        `target_xy` (z = 0) at phase time `end_s` > t."""
        p, v, a = np.ascontiguousarray(state, dtype=float)
        zero = self._zero
        self.target[:2] = target_xy
        quintic_coefficients(p[:2], v[:2], a[:2], self.target[:2], zero, zero, end_s - t,
                             self._horizontal)
        if t < self.apex_time_s - APEX_REPLAN_MIN_S and self.end_s > t:
            apex = t + (self.apex_time_s - t) * (end_s - t) / (self.end_s - t)
            quintic_coefficients(p[2:], v[2:], a[2:], self._apex, zero, zero, apex - t,
                                 self._rise)
            quintic_coefficients(self._apex, zero, zero, zero, zero, zero, end_s - apex,
                                 self._fall)
            self.apex_time_s = apex
            self._fall_t0 = apex
        else:
            self.apex_time_s = min(self.apex_time_s, t)
            quintic_coefficients(p[2:], v[2:], a[2:], zero, zero, zero, end_s - t,
                                 self._fall)
            self._fall_t0 = t
        self._t0 = t
        self.end_s = end_s

    def evaluate(self, t: float, descent_m_s: float, out: np.ndarray) -> None:
        """Rows p, v, a at phase time t into `out` (3, 3)."""
        if t >= self.end_s:
            out[0] = self.target
            out[1:] = 0.0
            out[0, 2] -= descent_m_s * (t - self.end_s)
            out[1, 2] = -descent_m_s
            return
        quintic_at(self._horizontal, t - self._t0, out, 0)
        if t < self.apex_time_s:
            quintic_at(self._rise, t - self._t0, out, 2)
        else:
            quintic_at(self._fall, t - self._fall_t0, out, 2)

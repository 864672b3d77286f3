"""Reference trajectories: the CoM and the swing foot, built from cubic Hermite splines."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from walking.errors import ParameterError
from walking.footsteps import lateral_sign
from walking.splines import CubicHermite


class Reference(NamedTuple):
    """Desired position, velocity and acceleration of a point (world frame, SI)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def com_target(support_side: str, support_foot_centre_world_m: np.ndarray, offset_m: float,
               com_height_m: float) -> np.ndarray:
    """Where the CoM goes when `support_side` carries the robot: above the support foot's
    centre, moved `offset_m` toward the walking line (y = 0), at `com_height_m`."""
    target = np.array(support_foot_centre_world_m, dtype=float).copy()
    target[1] -= lateral_sign(support_side) * offset_m
    target[2] = com_height_m
    return target


def com_trajectory(com_start_world_m: np.ndarray, com_end_world_m: np.ndarray,
                   duration_s: float) -> CubicHermite:
    """Rest-to-rest CoM motion (zero velocity at both ends), one cubic per axis."""
    zero = np.zeros(3)
    return CubicHermite(np.asarray(com_start_world_m, float), zero,
                        np.asarray(com_end_world_m, float), zero, duration_s)


def midpoint_velocity(p0: np.ndarray, p1: np.ndarray, t_ssp_s: float, rule: str) -> np.ndarray:
    """Velocity at the swing apex (t = T_SSP / 2).

    - "finite-difference": v_m = (p1 - p0) / T_SSP.
    - "continuous-acceleration": with T = T_SSP / 2, the segments
      p0 -> pm (velocities 0, v_m) and pm -> p1 (v_m, 0) have end/start accelerations
      (6 p0 - 6 pm + 4 T v_m) / T^2 and (6 p1 - 6 pm - 4 T v_m) / T^2; equating them gives
      v_m = 6 (p1 - p0) / (8 T), independent of pm.
    """
    if rule == "finite-difference":
        return (p1 - p0) / t_ssp_s
    if rule == "continuous-acceleration":
        half = t_ssp_s / 2.0
        return 6.0 * (p1 - p0) / (8.0 * half)
    raise ParameterError(f"swing rule {rule!r}: expected 'finite-difference' or "
                         "'continuous-acceleration'")


@dataclass(frozen=True)
class SwingTrajectory:
    """Two cubic Hermite segments p0 -> pm -> p1 over T_SSP, apex at height H above the
    ground at the horizontal mid-point, zero velocity at lift-off and touchdown."""

    first: CubicHermite
    second: CubicHermite

    @property
    def duration_s(self) -> float:
        return self.first.duration_s + self.second.duration_s

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """Positions at many times at once (for drawing), (len(ts), 3)."""
        ts = np.asarray(ts, dtype=float)
        half = self.first.duration_s
        return np.where((ts <= half)[:, None], self.first.positions(ts),
                        self.second.positions(ts - half))

    def evaluate(self, t: float) -> Reference:
        half = self.first.duration_s
        if t <= half:
            return Reference(*self.first.evaluate(t))
        return Reference(*self.second.evaluate(t - half))


def swing_trajectory(p0_world_m: np.ndarray, p1_world_m: np.ndarray, swing_height_m: float,
                     t_ssp_s: float, rule: str) -> SwingTrajectory:
    p0 = np.asarray(p0_world_m, dtype=float)
    p1 = np.asarray(p1_world_m, dtype=float)
    pm = np.array([(p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2, swing_height_m])
    vm = midpoint_velocity(p0, p1, t_ssp_s, rule)
    zero = np.zeros(3)
    half = t_ssp_s / 2.0
    return SwingTrajectory(CubicHermite(p0, zero, pm, vm, half),
                           CubicHermite(pm, vm, p1, zero, half))


def mid_walk_swing(step_length_m: float, spread_m: float, swing_height_m: float,
                   t_ssp_s: float, rule: str, samples: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One swing as in mid-walk (the right foot 2 x step_length forward, apex
    swing_height_m, over t_ssp_s) under `rule`, sampled at `samples` times: (t, position,
    velocity, acceleration), the last three (samples, 3). The method's figure of a rule."""
    traj = swing_trajectory(np.array([0.0, -spread_m, 0.0]),
                            np.array([2.0 * step_length_m, -spread_m, 0.0]), swing_height_m,
                            t_ssp_s, rule)
    ts = np.linspace(0.0, t_ssp_s, samples)
    refs = [traj.evaluate(t) for t in ts]
    return (ts, np.array([r.position for r in refs]), np.array([r.velocity for r in refs]),
            np.array([r.acceleration for r in refs]))


def phase_trajectories(phase_kind: str, duration_s: float, support_side: str | None,
                       swing_side: str | None, swing_target_world_m: np.ndarray | None,
                       com_start_world_m: np.ndarray, com_hold_world_m: np.ndarray | None,
                       feet_world_m: dict[str, np.ndarray], params) -> tuple[
                           CubicHermite, SwingTrajectory | None]:
    """The CoM trajectory (and swing trajectory) of one FSM phase.

    - "dsp" before a step: from the CoM now to `com_target` over the support foot.
    - "dsp" at the end of the walk (`support_side` None): to the middle of the feet.
    - "ssp": the CoM holds `com_hold_world_m` (where the DSP put it); the swing foot goes
      from where it is to `swing_target_world_m`.
    - "stand": the CoM holds `com_hold_world_m` (or the CoM now at the very start).

    Args:
        feet_world_m: the feet's current centre positions (world).
        params: a WalkParams.
    """
    p = params
    hold = com_start_world_m if com_hold_world_m is None else com_hold_world_m
    if phase_kind == "dsp":
        if support_side is not None:
            target = com_target(support_side, feet_world_m[support_side], p.offset,
                                p.com_height)
        else:
            mid = (feet_world_m["left"] + feet_world_m["right"]) / 2
            target = np.array([mid[0], mid[1], p.com_height])
        return com_trajectory(com_start_world_m, target, duration_s), None
    if phase_kind == "ssp":
        if swing_side is None or swing_target_world_m is None:
            raise ValueError("a single support needs its swing side and target")
        swing = swing_trajectory(feet_world_m[swing_side], swing_target_world_m,
                                 p.swing_height, duration_s, p.swing_rule)
        return com_trajectory(hold, hold, duration_s), swing
    return com_trajectory(hold, hold, duration_s if np.isfinite(duration_s) else 1.0), None

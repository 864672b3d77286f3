"""Reference trajectories of the swing foot, built from cubic Hermite splines (the CoM's are
walking.com_planners')."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from walking.errors import ParameterError
from walking.splines import CubicHermite


class Reference(NamedTuple):
    """Desired position, velocity and acceleration of a point (world frame, SI)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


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


def swing_yaw_trajectory(yaw_start_rad: float, yaw_end_rad: float, t_ssp_s: float
                         ) -> CubicHermite | None:
    """The swing foot's heading over a swing: rest to rest from the lift-off heading to
    the footstep's (one cubic), None when it does not turn."""
    if yaw_end_rad == yaw_start_rad:
        return None
    zero = np.zeros(1)
    return CubicHermite(np.array([yaw_start_rad]), zero, np.array([yaw_end_rad]), zero,
                        t_ssp_s)

"""Reference trajectories: the CoM and the swing foot, built from cubic Hermite splines."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from walking.errors import ParameterError
from walking.footsteps import lateral_sign
from walking.splines import CubicHermite


@dataclass(frozen=True)
class Reference:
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

"""Swing planners: the swing foot's path from lift-off to its footstep.

A swing planner is asked, as each single support starts, for the swing foot's
trajectory (`SwingPlanner.plan`, given a `SwingContext`: where the foot lifts off, where
it must land, the apex height and the swing's duration). It returns any
walking.references.Trajectory: the walker reads only its position, velocity and
acceleration at every tick, so a student's rule needs nothing else (subclass
`SwingPlanner`, pass it as `Walker(params, swing_planner=...)`; examples/custom_swing.py).

The method's two rules (`MidpointHermite`, `params.swing_rule`) build two cubic Hermite
segments p0 -> pm -> p1, each lasting T_SSP / 2, with zero velocity at lift-off and
touchdown and the apex pm at height H above the ground at the horizontal mid-point; they
differ in the velocity v_m at the apex:

- "finite-difference": v_m = (p1 - p0) / T_SSP;
- "continuous-acceleration": with T = T_SSP / 2, the segments p0 -> pm (velocities 0, v_m)
  and pm -> p1 (v_m, 0) have end and start accelerations (6 p0 - 6 pm + 4 T v_m) / T^2
  and (6 p1 - 6 pm - 4 T v_m) / T^2; equating them gives v_m = 6 (p1 - p0) / (8 T),
  independent of pm.

The horizontal acceleration of the continuous rule peaks at 6 D / T_SSP^2 (D the travel);
the finite difference's at 8 D / T_SSP^2, and it jumps by 8 D / T_SSP^2 at the apex. Both
start with an acceleration (1.5 D / (T_SSP / 2)^2 forward for the continuous rule) that the
stance ankle must react at once.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

from walking.errors import ParameterError
from walking.params import SWING_RULES, WalkParams
from walking.references import Reference, Trajectory
from walking.splines import CubicHermite, hermite_samples


@dataclass(frozen=True)
class SwingContext:
    """What a swing planner knows when a single support starts."""

    params: WalkParams  # swing_height [m] is the apex height above the ground
    lift_off_world_m: np.ndarray  # the swing foot's centre now (3,)
    touchdown_world_m: np.ndarray  # its footstep's centre (3,), z = 0
    duration_s: float  # the swing's planned duration (T_SSP) [s]


class SwingPlanner:
    """The interface: the swing foot's trajectory for each single support."""

    name = "swing"

    def checkpoint_state(self) -> Any:
        """The planner's own state, for a checkpoint (walking.checkpoint): by default a
        deep copy of its attributes (the method's rules have none that change)."""
        return copy.deepcopy(vars(self))

    def restore_state(self, state: Any) -> None:
        """Back to a `checkpoint_state` (the state may be restored again: copy it)."""
        vars(self).clear()
        vars(self).update(copy.deepcopy(state))

    def plan(self, ctx: SwingContext) -> Trajectory:
        raise NotImplementedError(f"{type(self).__name__}.plan(ctx) must return a "
                                  "walking.references.Trajectory")


def midpoint_velocity(p0: np.ndarray, p1: np.ndarray, t_ssp_s: float, rule: str) -> np.ndarray:
    """Velocity at the swing apex (t = T_SSP / 2) under one of the method's rules (the
    module docstring)."""
    if rule == "finite-difference":
        return (p1 - p0) / t_ssp_s
    if rule == "continuous-acceleration":
        half = t_ssp_s / 2.0
        return 6.0 * (p1 - p0) / (8.0 * half)
    raise ParameterError(f"swing rule {rule!r}: expected one of {list(SWING_RULES)}")


class TwoHermites(Trajectory):
    """Two cubic Hermite segments of equal duration, one after the other."""

    def __init__(self, first: CubicHermite, second: CubicHermite) -> None:
        self.first, self.second = first, second

    @property
    def duration_s(self) -> float:
        return self.first.duration_s + self.second.duration_s

    def evaluate(self, t: float) -> Reference:
        half = self.first.duration_s
        if t <= half:
            return Reference(*self.first.evaluate(t))
        return Reference(*self.second.evaluate(t - half))

    def positions(self, ts: np.ndarray) -> np.ndarray:
        ts = np.asarray(ts, dtype=float)
        half = self.first.duration_s
        return np.where((ts <= half)[:, None], self.first.positions(ts),
                        self.second.positions(ts - half))

    def samples(self, dt_s: float) -> np.ndarray:
        n = int(round(self.duration_s / dt_s)) + 1
        ts = dt_s * np.arange(n)
        half = self.first.duration_s
        first = ts <= half
        out = np.empty((n, 3, 3))
        out[first] = hermite_samples(self.first.control, half, ts[first])
        out[~first] = hermite_samples(self.second.control, self.second.duration_s,
                                      ts[~first] - half)
        return out


def midpoint_hermite(p0_world_m: np.ndarray, p1_world_m: np.ndarray,
                     swing_height_m: float, t_ssp_s: float, rule: str) -> TwoHermites:
    """The method's swing from p0 to p1 with its apex at swing_height_m (module
    docstring)."""
    p0 = np.asarray(p0_world_m, dtype=float)
    p1 = np.asarray(p1_world_m, dtype=float)
    pm = np.array([(p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2, swing_height_m])
    vm = midpoint_velocity(p0, p1, t_ssp_s, rule)
    zero = np.zeros(3)
    half = t_ssp_s / 2.0
    return TwoHermites(CubicHermite(p0, zero, pm, vm, half), CubicHermite(pm, vm, p1, zero, half))


class MidpointHermite(SwingPlanner):
    """The method's swing under one of its mid-point velocity rules (module docstring)."""

    def __init__(self, rule: str) -> None:
        if rule not in SWING_RULES:
            raise ParameterError(f"swing rule {rule!r}: expected one of {list(SWING_RULES)}")
        self.rule = rule
        self.name = rule

    def plan(self, ctx: SwingContext) -> Trajectory:
        return midpoint_hermite(ctx.lift_off_world_m, ctx.touchdown_world_m,
                                ctx.params.swing_height, ctx.duration_s, self.rule)


def make_swing_planner(rule: str) -> SwingPlanner:
    """The planner of a WalkParams.swing_rule name."""
    return MidpointHermite(rule)


def mid_walk_swing(params: WalkParams, planner: SwingPlanner, samples: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One swing as in mid-walk (the right foot 2 x step_length forward, apex
    swing_height, over T_SSP) under `planner`, sampled at `samples` times: (t, position,
    velocity, acceleration), the last three (samples, 3). The method's figure of a rule."""
    p = params
    traj = planner.plan(SwingContext(p, np.array([0.0, -p.spread, 0.0]),
                                     np.array([2.0 * p.step_length, -p.spread, 0.0]), p.t_ssp))
    ts = np.linspace(0.0, p.t_ssp, samples)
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

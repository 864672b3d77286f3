"""The gait plan: where the feet go, and when.

A walk follows a path (walking.footsteps: a line or an arc) from where the feet stand to
a goal along it. Its footsteps are planned on the path and its schedule of phases
(walking.fsm) from the footsteps. As the walk goes on, the plan keeps where each foot has
landed (`advance`), and at a double support it can be re-planned from there (`adopt`: new
gait parameters; `walk_again`: the distance again, forward or back), so a walk always ends
with the feet side by side at its goal.

At every phase start the plan says what the phase follows (`phase_plan`): the CoM's
trajectory, from the CoM planner (walking.com_planners), and the swing foot's, from the
swing planner (walking.swing), with its heading. The Walker and the feasibility check walk
through one GaitPlan each: the walker from DART's CoM and feet at each phase start, the
check from the plan's own (perfect tracking), so both see the same footsteps, schedule and
trajectories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from walking.com_planners import CoMPlanner, CoMTrajectory, PlanContext
from walking.errors import WalkingError
from walking.footsteps import (
    FIRST_SWING_SIDE,
    Footstep,
    WalkPath,
    initial_feet,
    plan_footsteps,
    turning_path,
)
from walking.fsm import Phase, PhaseSpec, build_schedule
from walking.model import SIDES
from walking.params import WalkParams
from walking.references import Trajectory
from walking.splines import CubicHermite
from walking.swing import SwingContext, SwingPlanner, swing_yaw_trajectory


@dataclass(frozen=True)
class PhasePlan:
    """What one phase follows, made as it starts."""

    index: int  # in the schedule
    spec: PhaseSpec
    com: CoMTrajectory
    swing: Trajectory | None  # the swing foot's path (single support only)
    swing_yaw: CubicHermite | None  # the swing foot's heading [rad], None: it does not turn


class GaitPlan:
    """The path, the footsteps, the schedule and where the feet have landed (module
    docstring)."""

    def __init__(self, params: WalkParams) -> None:
        feet = initial_feet(params.spread)
        self.feet_landed = {s: feet[s].position_world_m.copy() for s in SIDES}
        self.feet_yaw = {s: 0.0 for s in SIDES}
        self.phase_index = 0
        self.path: WalkPath
        self._start_path(1.0, params)
        self.schedule: list[PhaseSpec] = build_schedule(self.footsteps, params.t_dsp,
                                                        params.t_ssp)

    @property
    def spec(self) -> PhaseSpec:
        return self.schedule[self.phase_index]

    @property
    def at_end(self) -> bool:
        """In the final stand: every step of the plan is done."""
        return self.phase_index == len(self.schedule) - 1

    @property
    def steps_done(self) -> int:
        """Swings before the current phase (the index of the next or current landing)."""
        return sum(1 for s in self.schedule[: self.phase_index] if s.phase.swing_side)

    def planned_duration_s(self) -> float:
        """The schedule's length without its final stand [s]."""
        return sum(s.duration_s for s in self.schedule if math.isfinite(s.duration_s))

    # ------------------------------------------------------------------ phases
    def phase_plan(self, params: WalkParams, com_planner: CoMPlanner,
                   swing_planner: SwingPlanner, com_world_m: np.ndarray,
                   com_velocity_m_s: np.ndarray, feet_world_m: dict[str, np.ndarray],
                   previous: CoMTrajectory | None, previous_elapsed_s: float) -> PhasePlan:
        """The current phase's plan under `params`, from the CoM (position, velocity) and
        the feet's centres as it starts, the last phase's CoM plan and how long that phase
        lasted."""
        spec = self.spec
        ctx = PlanContext(params, tuple(self.schedule), self.phase_index,
                          np.asarray(com_world_m, float).copy(),
                          np.asarray(com_velocity_m_s, float).copy(),
                          {s: np.asarray(feet_world_m[s], float).copy() for s in SIDES},
                          dict(self.feet_yaw), previous, previous_elapsed_s)
        com = com_planner.phase_plan(ctx)
        side = spec.phase.swing_side
        swing = swing_yaw = None
        if side is not None:
            if spec.footstep is None:
                raise WalkingError("a single support needs its footstep")
            swing = swing_planner.plan(SwingContext(
                params, ctx.feet_world_m[side], spec.footstep.position_world_m.copy(),
                spec.duration_s))
            swing_yaw = swing_yaw_trajectory(self.feet_yaw[side], spec.footstep.yaw_rad,
                                             spec.duration_s)
        return PhasePlan(self.phase_index, spec, com, swing, swing_yaw)

    def advance(self) -> Footstep | None:
        """To the next phase; the swing foot of the phase ending (if any) lands on its
        footstep, which is returned."""
        spec = self.spec
        landed = None
        if spec.phase.swing_side and spec.footstep is not None:
            landed = spec.footstep
            self.feet_landed[spec.phase.swing_side] = landed.position_world_m.copy()
            self.feet_yaw[spec.phase.swing_side] = landed.yaw_rad
        self.phase_index += 1
        return landed

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """The plan now (walking.checkpoint): its footsteps, schedule and path are frozen
        values that re-planning replaces, never modifies, so they are shared."""
        return {"feet_landed": {s: p.copy() for s, p in self.feet_landed.items()},
                "feet_yaw": dict(self.feet_yaw), "phase_index": self.phase_index,
                "path": self.path, "direction": self._direction, "goal_s": self._goal_s,
                "footsteps": tuple(self.footsteps), "schedule": tuple(self.schedule)}

    def restore_state(self, state: dict) -> None:
        self.feet_landed = {s: p.copy() for s, p in state["feet_landed"].items()}
        self.feet_yaw = dict(state["feet_yaw"])
        self.phase_index = state["phase_index"]
        self.path, self._direction = state["path"], state["direction"]
        self._goal_s = state["goal_s"]
        self.footsteps = list(state["footsteps"])
        self.schedule = list(state["schedule"])

    # ------------------------------------------------------------------ re-planning
    def adopt(self, params: WalkParams, old: WalkParams) -> None:
        """New gait parameters (`old` those of the plan so far), at a double-support start
        or the final stand: the footsteps still ahead are re-planned from the landed feet
        (on a new path when the turn or the distance changed: from where the feet are,
        bent as a fresh walk of these values would be, over what is left of the
        distance)."""
        if (params.turn_deg, params.distance) != (old.turn_deg, old.distance):
            travelled = abs(self._path_s_now())  # the path starts at s = 0
            self._start_path(self._direction, params,
                             remaining_m=max(0.0, params.distance - travelled))
        next_step = self.spec.footstep
        self._replan(params, next_step.side if next_step is not None else FIRST_SWING_SIDE)

    def walk_again(self, params: WalkParams, direction: float, area_half_m: float) -> str:
        """At the final stand: walk `params.distance` again, forward (+1) or back (-1).
        Returns "" when re-planned, else why not (the walk would leave the square of
        half-side `area_half_m` about the origin, or the plan is not at its end)."""
        if not self.at_end:
            return "the walk is not at its end"
        p = params
        end = self._path_from_landed_feet(p).point((1.0 if direction >= 0 else -1.0)
                                                   * p.distance)
        if np.abs(end[:2]).max() > area_half_m:
            return (f"a walk to ({end[0]:.1f}, {end[1]:.1f}) m would leave the ground "
                    f"(+-{area_half_m:g} m): walk back, or Reset")
        self._start_path(direction, p)
        self._replan(p, FIRST_SWING_SIDE)
        return ""

    def _path_s_now(self) -> float:
        """Where the landed feet are along the path (mean arc length) [m]."""
        return float(np.mean([self.path.coordinates(self.feet_landed[s])[0] for s in SIDES]))

    def _path_from_landed_feet(self, p: WalkParams) -> WalkPath:
        """The path from the landed feet's mid-point and mean heading, bent as a walk of
        `p.distance` turning by `p.turn_deg` is."""
        mid = (self.feet_landed["left"] + self.feet_landed["right"]) / 2
        heading = float(np.mean([self.feet_yaw[s] for s in SIDES]))
        return turning_path(mid, heading, p.distance if p.distance > 0 else 1.0, p.turn_rad)

    def _start_path(self, direction: float, p: WalkParams,
                    remaining_m: float | None = None) -> None:
        """A path from the landed feet (_path_from_landed_feet); the goal `remaining_m`
        (default: the whole distance) along it, forward (direction +1) or back (-1)."""
        distance = p.distance if remaining_m is None else remaining_m
        self.path = self._path_from_landed_feet(p)
        self._direction = 1.0 if direction >= 0 else -1.0
        self._goal_s = self._direction * distance
        self.footsteps = plan_footsteps(self.feet_landed, self._goal_s, p.step_length,
                                        p.spread, FIRST_SWING_SIDE, self.path)

    def move_step(self, footstep: Footstep) -> None:
        """The current swing lands on `footstep` instead of the plan's (DCM step
        adjustment, walking.balance): the schedule and the footsteps take it."""
        spec = self.spec
        if spec.phase.swing_side != footstep.side or spec.footstep is None:
            raise WalkingError(f"moving a {footstep.side} step in {spec.phase.value}")
        old = spec.footstep
        self.schedule[self.phase_index] = replace(spec, footstep=footstep)
        self.footsteps = [footstep if f is old else f for f in self.footsteps]

    def replan_after_moved_step(self, p: WalkParams, first_side: str,
                                lateral_step_max_m: float, dsp_s: float) -> None:
        """At the double support after a step that moved: the footsteps from the landed
        feet to the same goal, `first_side` first (the feet alternate wherever they are),
        the feet's mid-point back to the path by at most `lateral_step_max_m` a step; this
        double support lasts `dsp_s` (at least T_DSP)."""
        self._replan(p, first_side, alternate=True, lateral_step_max_m=lateral_step_max_m)
        now = self.schedule[self.phase_index]
        self.schedule[self.phase_index] = replace(now, duration_s=max(now.duration_s, dsp_s))

    def _replan(self, p: WalkParams, first_side: str, alternate: bool = False,
                lateral_step_max_m: float | None = None) -> None:
        """Replace the schedule from the current phase on with a walk of `p`'s gait from
        the landed feet to the goal (plan_footsteps' `alternate` and `lateral_step_max_m`
        as given). The current phase must be a DSP or the final STAND."""
        if self.spec.phase not in (Phase.DSP, Phase.STAND):
            raise WalkingError(f"re-planning in {self.spec.phase.value}: only a double "
                               "support or a stand can start a new plan")
        steps = plan_footsteps(self.feet_landed, self._goal_s, p.step_length, p.spread,
                               first_side, self.path, alternate, lateral_step_max_m)
        done = self.schedule[: self.phase_index]
        completed = [s.footstep for s in done if s.phase.swing_side and s.footstep]
        self.footsteps = completed + steps
        self.schedule = done + build_schedule(steps, p.t_dsp, p.t_ssp, initial_stand_s=0.0)[1:]

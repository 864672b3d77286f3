"""The closed loop: FSM + trajectories + tasks + QP + DART, one control tick per sim step.

`Walker` is the whole backend behind one small API (reset, tick, run, set_params,
snapshot, push), used headless by `python -m walking` and by the app's sim thread.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from walking import kernels
from walking import model as M
from walking.com_planners import CoMPlanner, CoMTrajectory, PlanContext, make_planner
from walking.contacts import pyramid_mu
from walking.errors import ParameterError, QPError, TaskError, WalkingError
from walking.footsteps import (
    FIRST_SWING_SIDE,
    WalkPath,
    initial_feet,
    plan_footsteps,
    turning_path,
    yaw_rotation,
)
from walking.fsm import Phase, PhaseSpec, build_schedule
from walking.kinematics import Kinematics
from walking.observe import (
    QPView,
    centre_of_pressure,
    planned_zmp,
    slip_ratios,
    task_residuals,
)
from walking.params import PUSH_DURATION_S, TIME_STEP_S, WalkParams, live_fields, step_fields
from walking.qp import QPSolution, WholeBodyQP
from walking.recorder import (
    PHASE_CODE,
    QP_STATUSES,
    STATUS_CODE,
    Recorder,
    Series,
    SeriesTable,
)
from walking.sim import GRAVITY_M_S2, GROUND_SIZE_M, NON_FOOT_BODIES, DartSim, sim_key
from walking.snapshot import Snapshot
from walking.splines import CubicHermite
from walking.tasks import Task, TaskStack, WalkingTasks, checked_rows, stack_with_tasks
from walking.trajectories import (
    Reference,
    SwingTrajectory,
    swing_trajectory,
    swing_yaw_trajectory,
)

# --- fall detection ---
FALL_PELVIS_HEIGHT_M = 0.30  # pelvis origin below this (standing: about 0.58 m)
FALL_TILT_RAD = 0.7  # pelvis z axis this far from vertical
NON_FOOT_CONTACT_M = 0.05  # a NON_FOOT_BODIES origin this close to the ground
# Non-foot bodies are checked every this many ticks (10 ms: falls are to be caught within
# 20 ms); height, tilt and finiteness every tick.
NON_FOOT_CHECK_EVERY_TICKS = 10
GROUND_CONTACT_TOLERANCE_M = 1e-3  # a foot this close to the ground at t = 0 stands on it
# Walks stay this far from the ground's centre (its edge less a margin for the feet) [m].
WALK_AREA_HALF_M = min(GROUND_SIZE_M[:2]) / 2 - 0.5
# --- end of a walk ---
FINAL_SETTLE_S = 0.5  # standing still at the end before a run counts as finished
# --- faults ---
QP_HOLD_MAX_TICKS = 20  # hold the last good torques this many ticks, then stop
RUN_OVERTIME_S = 3.0  # Walker.run: a walk not ended this long after its plan is a fault
# --- touchdown ---
TOUCHDOWN_FORCE_N = 5.0  # vertical force on the swing foot that counts as touchdown
TOUCHDOWN_WAIT_MAX_S = 0.1  # longest wait for touchdown after the planned swing end
# While waiting for touchdown after the planned swing end, the swing-foot reference keeps
# descending at this speed. Without it the reference stops exactly at z = 0 with zero
# velocity, the foot can hover a fraction of a millimetre above the ground without
# contact, the one-foot phase drags on for the whole wait and the stance ankle saturates
# (measured: the method's geometry fell at every T <= 0.4 s without it).
TOUCHDOWN_DESCENT_M_S = 0.2
# A touchdown this long before the planned swing end holds the swing foot where it landed
# until the planned end (the phase ends then, as planned). The swing foot tracks its
# reference about 0.1 mm low, so it lands a few milliseconds early (1-8 ms on fast and
# seed-feasible); following its reference on, still above the ground, its task lifted the
# landed foot back up and it landed a second time (every swing of both bounced so).
TOUCHDOWN_EARLY_S = 0.02
_NO_SPLINE = np.zeros((4, 3))  # stands in for the swing splines when no foot swings
_NO_SPLINE.flags.writeable = False
# A pelvis z-axis component above this is surely within FALL_TILT_RAD (the margin keeps
# the shortcut on the safe side of acos' rounding).
_UPRIGHT_COS = math.cos(FALL_TILT_RAD) + 1e-9
_SOLVED_CODE = STATUS_CODE["SOLVED"]
_HELD_CODE = STATUS_CODE["HELD"]


STAGES = ("state_and_kinematics", "contacts_fsm_tasks", "qp_build_and_solve",
          "torques_and_log", "sim_step")


class WalkStats:
    """Counters and per-tick timings of a walk. With `history_ticks` set, the per-tick
    series keep only the last that many ticks (long runs stay bounded in memory)."""

    def __init__(self, n_joints: int, history_ticks: int | None = None) -> None:
        self.qp_solve_us = Series(history_ticks)  # proxsuite's update and solve
        self.qp_update_us = Series(history_ticks)  # of which update
        self.qp_iterations = Series(history_ticks)
        # Per-stage wall time of each tick [us] ("sim_step" is world.step() alone) and the
        # whole tick, one row per tick.
        self.times_us = SeriesTable((*STAGES, "tick"), history_ticks)
        self.stage_us = {k: self.times_us.series(k) for k in STAGES}
        self.tick_us = self.times_us.series("tick")
        self.qp_failures = 0
        self.qp_cold_restarts = 0
        # Swings that ended with DART reporting touchdown (the swing foot's vertical force
        # above TOUCHDOWN_FORCE_N), and swings that timed out in the air.
        self.steps_completed = 0
        self.missed_touchdowns = 0
        # Peak |tau| of the QP's solutions, before any clipping [N m].
        self.peak_tau_nm = np.zeros(n_joints)


class Walker:
    """iCub walking in DART under the whole-body QP."""

    def __init__(self, params: WalkParams | None = None, log: bool = True,
                 eliminate_torques: bool = True, history_ticks: int | None = None,
                 extra_tasks: list[Task] | tuple[Task, ...] = (),
                 com_planner: CoMPlanner | None = None) -> None:
        """Args:
            params: the walk's parameters (defaults: the method's, i.e. the seed preset).
            log: record every tick (walking.recorder) for metrics, CSV and plots.
            eliminate_torques: solve the reduced QP (same solution, faster; walking.qp).
            history_ticks: keep only this many ticks of timing history (long runs, the
                app); None keeps all.
            extra_tasks: tasks of your own (walking.tasks.Task), added to the QP's
                objective at every tick beside the walker's own.
            com_planner: a CoM planner of your own (walking.com_planners.CoMPlanner); by
                default the one `params.com_planner` names.
        """
        for task in extra_tasks:
            if not callable(getattr(task, "rows", None)):
                raise TaskError(f"extra task {task!r} has no rows(kin) method (subclass "
                                "walking.tasks.Task)")
        self.extra_tasks = tuple(extra_tasks)
        if com_planner is not None and not callable(getattr(com_planner, "phase_plan", None)):
            raise ParameterError(f"com_planner {com_planner!r} has no phase_plan(ctx) method "
                                 "(subclass walking.com_planners.CoMPlanner)")
        self._own_planner = com_planner
        self._history_ticks = history_ticks
        self.robot = M.load_robot_model()
        self.params = params or WalkParams()
        self._log_enabled = log
        self.kin = Kinematics(self.robot)
        self.tasks = WalkingTasks(self.kin)
        self.controllers: dict[tuple[str, ...], WholeBodyQP] = {
            sides: WholeBodyQP(self.robot, sides, eliminate_torques)
            for sides in (("left", "right"), ("left",), ("right",))
        }
        self._sim_key = sim_key(self.params)
        self.sim = DartSim.for_params(self.params)
        self._non_foot_frames = [self.robot.model.getFrameId(n) for n in NON_FOOT_BODIES]
        self._qp_now = self.controllers[("left", "right")]  # set by each phase
        self.reset()

    # ------------------------------------------------------------------ setup
    def reset(self, params: WalkParams | None = None) -> None:
        """Back to the initial standing state (exactly), with `params` if given."""
        if params is not None:
            self.params = params
        p = self.params
        if self._sim_key != sim_key(p):
            self._sim_key = sim_key(p)
            self.sim = DartSim.for_params(p)
        self.q0 = M.standing_configuration(self.robot, p.spread, p.com_height)
        self.sim.set_state(self.q0)
        for qp in self.controllers.values():
            qp.reset_warm_start()
        self.kin.update(*self.sim.state())
        # The orientations at yaw 0, in WalkingTasks' order: left foot, right foot, chest,
        # pelvis. Turning rotates them about the world z axis (_fill_rotation_rows).
        self._rotations_at_zero_yaw = np.array(
            [self.kin.rotation(self.robot.foot_frame_id["left"]),
             self.kin.rotation(self.robot.foot_frame_id["right"]),
             self.kin.rotation(self.robot.chest_frame_id),
             self.kin.rotation(self.robot.pelvis_frame_id)])
        self._rotations_desired = self._rotations_at_zero_yaw.copy()
        # Angular velocity and acceleration references of the same frames (4, 2, 3).
        self._angular_rows = np.zeros((4, 2, 3))
        feet = initial_feet(p.spread)
        self._feet_landed = {s: feet[s].position_world_m.copy() for s in M.SIDES}
        self._feet_yaw = {s: 0.0 for s in M.SIDES}
        self._start_path(1.0, p)
        self.schedule: list[PhaseSpec] = build_schedule(self.footsteps, p.t_dsp, p.t_ssp)
        self.planner = self._own_planner or make_planner(p.com_planner)
        self.phase_index = 0
        self.phase_time = 0.0
        self.fell = False
        self.fault = ""  # set when the controller stopped the walk (QP unusable)
        self.fall_reason = ""
        self.fall_time_s: float | None = None
        self.fault_time_s: float | None = None
        self.stopped_reason = ""  # set by run() when its time limit ends the walk
        self.finish_time_s: float | None = None  # when the walk ended standing
        self.message = ""
        self.stats = WalkStats(self.robot.na, self._history_ticks)
        self.log = Recorder(self.robot.na)
        self._last_solution: QPSolution | None = None
        self._task_stack: TaskStack | None = None  # the tasks of the last tick's QP
        self._extra_rows = tuple(0 for _ in self.extra_tasks)  # rows of each extra task
        # The last tick's QP status code, solve time [us] and iterations (for snapshots).
        self._qp_tick: tuple[int, float, int] = (STATUS_CODE["NOT_RUN"], float("nan"), 0)
        self._hold_ticks = 0
        self._ticks_since_body_check = NON_FOOT_CHECK_EVERY_TICKS
        self._pending_params: WalkParams | None = None
        self._anchor: dict[str, np.ndarray] = {}
        self._mu_key: tuple[float, str] | None = None  # (mu, cone) of _mu_tilde
        self._mu_tilde = 0.0
        self._com_plan: CoMTrajectory | None = None
        self._com_samples = np.zeros((1, 3, 3))  # the phase's CoM plan every tick
        self._last_phase_s = 0.0  # how long the phase before this one lasted
        self._swing: SwingTrajectory | None = None
        self._swing_yaw: CubicHermite | None = None  # the swing foot's heading [rad]
        # Rows of WalkingTasks' references (CoM, left foot, right foot; p, v, a each).
        self._reference_rows = np.zeros((9, 3))
        self._start_phase()

    @property
    def phase(self) -> Phase:
        return Phase.FALLEN if self.fell else self.schedule[self.phase_index].phase

    @property
    def spec(self) -> PhaseSpec:
        return self.schedule[self.phase_index]

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    @property
    def contact_solver_stats(self) -> dict[str, float] | None:
        """DART's contact solver's counts so far (walking.sim.DartSim.contact_solver_stats)."""
        return self.sim.contact_solver_stats()

    @property
    def standing_at_end(self) -> bool:
        """In the final stand for FINAL_SETTLE_S, not fallen, no fault."""
        return (not self.fell and not self.fault and self.phase_index == len(self.schedule) - 1
                and self.phase_time >= FINAL_SETTLE_S)

    @property
    def finished(self) -> bool:
        """Nothing more will happen: standing at the end of the walk, fallen, stopped by a
        fault or by run()'s time limit."""
        return self.fell or bool(self.fault) or bool(self.stopped_reason) \
            or self.standing_at_end

    @property
    def outcome(self) -> str:
        """How the walk ended, or "" while it goes on: "walked" (standing at
        the end), "fell", "fault" (the controller stopped it) or "stopped" (run()'s time
        limit came first)."""
        if self.fell:
            return "fell"
        if self.fault:
            return "fault"
        if self.standing_at_end:
            return "walked"
        return "stopped" if self.stopped_reason else ""

    @property
    def outcome_reason(self) -> str:
        return {"fell": self.fall_reason, "fault": self.fault,
                "walked": "standing at the end of the walk",
                "stopped": self.stopped_reason, "": ""}[self.outcome]

    @property
    def outcome_time_s(self) -> float | None:
        """When the outcome was decided [s of sim time] (None while the walk goes on)."""
        return {"fell": self.fall_time_s, "fault": self.fault_time_s,
                "walked": self.finish_time_s,
                "stopped": self.time_s if self.stopped_reason else None,
                "": None}[self.outcome]

    # ------------------------------------------------------------------ params
    def set_params(self, params: WalkParams) -> None:
        """Live fields (weights, gains, mu) apply at the next tick; gait fields from the next
        step: the remaining footsteps are re-planned at the next DSP start. RESET_FIELDS
        (the simulated world itself) apply at the next reset."""
        gait_changed = any(getattr(params, f) != getattr(self.params, f) for f in STEP_FIELDS)
        if gait_changed:
            base = self._pending_params or self.params
            self._pending_params = base.replace(**{f: getattr(params, f) for f in STEP_FIELDS})
        live = {f: getattr(params, f) for f in LIVE_FIELDS}
        self.params = self.params.replace(**live)
        if self._pending_params is not None:
            self._pending_params = self._pending_params.replace(**live)

    def _apply_pending_params(self) -> None:
        """At a DSP start: adopt new gait params and re-plan the footsteps still ahead."""
        if self._pending_params is None:
            return
        p = self._pending_params
        self._pending_params = None
        old = self.params
        self.params = p
        if self._own_planner is None and p.com_planner != old.com_planner:
            self.planner = make_planner(p.com_planner)
        if (p.turn_deg, p.distance) != (old.turn_deg, old.distance):
            # A new path from where the feet are, bent as a fresh walk of these values
            # would be, over what is left of the distance.
            travelled = abs(self._path_s_now())  # the path starts at s = 0
            self._start_path(self._direction, p, remaining_m=max(0.0, p.distance - travelled))
        next_step = self.spec.footstep
        self._replan(next_step.side if next_step is not None else FIRST_SWING_SIDE)

    def _path_s_now(self) -> float:
        """Where the landed feet are along the path (mean arc length) [m]."""
        return float(np.mean([self.path.coordinates(self._feet_landed[s])[0]
                              for s in M.SIDES]))

    def _path_from_landed_feet(self, p: WalkParams) -> WalkPath:
        """The path from the landed feet's mid-point and mean heading, bent as a walk of
        `p.distance` turning by `p.turn_deg` is."""
        mid = (self._feet_landed["left"] + self._feet_landed["right"]) / 2
        heading = float(np.mean([self._feet_yaw[s] for s in M.SIDES]))
        return turning_path(mid, heading, p.distance if p.distance > 0 else 1.0, p.turn_rad)

    def _start_path(self, direction: float, p: WalkParams,
                    remaining_m: float | None = None) -> None:
        """A path from the landed feet (_path_from_landed_feet); the goal `remaining_m`
        (default: the whole distance) along it, forward (direction +1) or back (-1)."""
        distance = p.distance if remaining_m is None else remaining_m
        self.path: WalkPath = self._path_from_landed_feet(p)
        self._direction = 1.0 if direction >= 0 else -1.0
        self._goal_s = self._direction * distance
        self.footsteps = plan_footsteps(self._feet_landed, self._goal_s, p.step_length,
                                        p.spread, FIRST_SWING_SIDE, self.path)

    def _replan(self, first_side: str) -> None:
        """Replace the schedule from the current phase on with a walk from the landed feet
        to the goal. The current phase must be a DSP or the final STAND."""
        p = self.params
        steps = plan_footsteps(self._feet_landed, self._goal_s, p.step_length, p.spread,
                               first_side, self.path)
        done = self.schedule[: self.phase_index]
        completed = [s.footstep for s in done if s.phase.swing_side and s.footstep]
        self.footsteps = completed + steps
        self.schedule = done + build_schedule(steps, p.t_dsp, p.t_ssp, initial_stand_s=0.0)[1:]

    def walk_again(self, direction: float = 1.0) -> bool:
        """After a walk ends standing: walk `distance` again, forward (+1) or back (-1).

        Returns False (and does nothing) unless the robot is standing at the end of a walk
        and the walk stays on the ground (WALK_AREA_HALF_M; `message` says why not).
        """
        if self.fell or self.fault or self.phase_index != len(self.schedule) - 1:
            return False
        p = self.params
        end = self._path_from_landed_feet(p).point((1.0 if direction >= 0 else -1.0)
                                                   * p.distance)
        if np.abs(end[:2]).max() > WALK_AREA_HALF_M:
            self.message = (f"a walk to ({end[0]:.1f}, {end[1]:.1f}) m would leave the "
                            f"ground (+-{WALK_AREA_HALF_M:g} m): walk back, or Reset")
            return False
        self.finish_time_s = None
        self.stopped_reason = ""
        self._start_path(direction, p)
        self._replan(FIRST_SWING_SIDE)
        self.phase_time = 0.0
        self._start_phase()
        return True

    # ------------------------------------------------------------------ phases
    def _start_phase(self) -> None:
        spec = self.spec
        kin = self.kin
        qp = self.controllers[spec.phase.support_sides]  # this phase's controller
        if qp is not self._qp_now:
            qp.expect_all_points_loaded()
        self._qp_now = qp
        for s in M.SIDES:
            self._anchor[s] = kin.position(self.robot.foot_frame_id[s]).copy()
        p = self.params
        ctx = PlanContext(p, tuple(self.schedule), self.phase_index, kin.com.copy(),
                          kin.com_velocity.copy(),
                          dict(self._anchor), dict(self._feet_yaw), self._com_plan,
                          self._last_phase_s)
        self._com_plan = self.planner.phase_plan(ctx)
        self._com_samples = np.ascontiguousarray(self._com_plan.samples(TIME_STEP_S))
        side = spec.phase.swing_side
        self._swing = self._swing_yaw = None
        self._landed_hold = _NO_SPLINE  # the held swing reference (_hold_landed_foot)
        if side is not None:
            if spec.footstep is None:
                raise WalkingError("a single support needs its footstep")
            self._swing = swing_trajectory(self._anchor[side], spec.footstep.position_world_m,
                                           p.swing_height, spec.duration_s, p.swing_rule)
            self._swing_yaw = swing_yaw_trajectory(self._feet_yaw[side],
                                                   spec.footstep.yaw_rad, spec.duration_s)
        self._fill_rotation_rows()
        # What tick() needs of this phase, looked up once: the reference rows (the feet's
        # anchors now; kernels.walking_references refills the CoM and swing rows), the
        # splines' control values and the log's phase code.
        refs = self._reference_rows
        for k, s in enumerate(M.SIDES):
            refs[3 + 3 * k] = self._anchor[s]
            refs[4 + 3 * k: 6 + 3 * k] = 0.0
        swing = self._swing
        if swing is not None and side is not None:
            if swing.second.duration_s != swing.first.duration_s:
                raise WalkingError("the swing's two segments must last equally long")
            self._swing_splines = (swing.first.control, swing.second.control,
                                   swing.first.duration_s, 3 + 3 * M.SIDES.index(side))
        else:
            self._swing_splines = (_NO_SPLINE, _NO_SPLINE, 1.0, -1)
        self._phase_code = PHASE_CODE[spec.phase]

    def _hold_landed_foot(self, side: str) -> None:
        """The swing foot's reference, for the rest of the swing: where the foot is now,
        at rest (it has landed before the planned end)."""
        first, _, half_s, row = self._swing_splines
        if first is self._landed_hold:
            return
        p = self.kin.position(self.robot.foot_frame_id[side])
        hold = self._landed_hold = np.vstack([p, np.zeros(3), p, np.zeros(3)])
        self._swing_splines = (hold, hold, half_s, row)

    def _advance_phase(self, touched_down: bool) -> None:
        """To the next phase; `touched_down`: DART reports the swing foot on the ground (a
        step counts only then; otherwise the swing timed out in the air)."""
        spec = self.spec
        if spec.phase.swing_side and spec.footstep is not None:
            self._feet_landed[spec.phase.swing_side] = spec.footstep.position_world_m.copy()
            self._feet_yaw[spec.phase.swing_side] = spec.footstep.yaw_rad
            if touched_down:
                self.stats.steps_completed += 1
            else:
                self.stats.missed_touchdowns += 1
        self.phase_index += 1
        self._last_phase_s = self.phase_time
        self.phase_time = 0.0
        if self.spec.phase is Phase.DSP:
            self._apply_pending_params()
        self._start_phase()

    # ------------------------------------------------------------------ control
    def _references(self) -> tuple[Reference, dict[str, Reference]]:
        """The CoM's and the feet's references now, as Reference tuples (copies of
        `_fill_reference_rows`, the rows the loop uses)."""
        rows = self._fill_reference_rows().copy()
        com_ref = Reference(rows[0], rows[1], rows[2])
        feet = {s: Reference(rows[3 + 3 * k], rows[4 + 3 * k], rows[5 + 3 * k])
                for k, s in enumerate(M.SIDES)}
        return com_ref, feet

    def _fill_reference_rows(self) -> np.ndarray:
        """The references of the tick, as the rows WalkingTasks.update_rows takes (9, 3):
        CoM, left foot, right foot (position, velocity, acceleration each), a view refilled
        at every call. The CoM row is the phase plan's sample at the phase time, the
        swing foot's its spline's (walking.trajectories), and once the swing is overdue
        the foot keeps descending at TOUCHDOWN_DESCENT_M_S until it touches down."""
        first, second, half_s, swing_row = self._swing_splines
        kernels.walking_references(self._com_samples, TIME_STEP_S, first, second, half_s,
                                   swing_row, self.phase_time, TOUCHDOWN_DESCENT_M_S,
                                   self._reference_rows)
        return self._reference_rows

    def _fill_rotation_rows(self) -> None:
        """The desired orientations (and their angular velocity and acceleration about z)
        of the feet, chest and pelvis now: each foot at its heading (the swing foot's
        turning on a rest-to-rest cubic over the swing), the chest and pelvis at the mean
        of the feet's headings."""
        yaw = dict(self._feet_yaw)
        rate = {s: 0.0 for s in M.SIDES}
        rate_dot = {s: 0.0 for s in M.SIDES}
        side = self.spec.phase.swing_side
        if self._swing_yaw is not None and side is not None:
            y, yd, ydd = self._swing_yaw.evaluate(min(self.phase_time,
                                                      self._swing_yaw.duration_s))
            yaw[side], rate[side], rate_dot[side] = float(y[0]), float(yd[0]), float(ydd[0])
        yaws = (yaw["left"], yaw["right"], (yaw["left"] + yaw["right"]) / 2)
        rates = (rate["left"], rate["right"], (rate["left"] + rate["right"]) / 2)
        rates_dot = (rate_dot["left"], rate_dot["right"],
                     (rate_dot["left"] + rate_dot["right"]) / 2)
        for k in range(4):
            j = min(k, 2)  # chest and pelvis share the mean heading
            self._rotations_desired[k] = yaw_rotation(yaws[j]) @ self._rotations_at_zero_yaw[k]
            self._angular_rows[k, 0, 2] = rates[j]
            self._angular_rows[k, 1, 2] = rates_dot[j]

    def _weights(self) -> tuple[float, float, float, float, float, float]:
        """Task weights of this phase: CoM, left foot, right foot, chest, pelvis, posture."""
        p = self.params
        phase = self.spec.phase
        if phase is Phase.STAND:
            w_com, w_left, w_right = p.w_com_stand, p.w_foot_stand, p.w_foot_stand
        elif phase is Phase.DSP:
            w_com, w_left, w_right = p.w_com_dsp, p.w_foot_dsp, p.w_foot_dsp
        else:
            w_com = p.w_com_ssp
            swing_left = phase.swing_side == "left"
            w_left = p.w_foot_swing if swing_left else p.w_foot_stance
            w_right = p.w_foot_stance if swing_left else p.w_foot_swing
        return w_com, w_left, w_right, p.w_chest, p.w_pelvis, p.w_posture

    def task_stack(self, com_ref: Reference, foot_refs: dict[str, Reference]) -> TaskStack:
        """The QP's tasks at the state in `kin` (walking.tasks.WalkingTasks)."""
        return self.tasks.update(com_ref, foot_refs, self._rotations_desired, self.q0,
                                 self._gains(), self._weights(), self._angular_rows)

    def _gains(self) -> tuple[float, float, float, float]:
        """Task stiffnesses: CoM, feet, orientations, posture [1/s^2]."""
        p = self.params
        return p.kp_com, p.kp_foot, p.kp_orientation, p.kp_posture

    def _solve(self, tasks: TaskStack) -> QPSolution | None:
        p = self.params
        qp = self._qp_now
        if self._mu_key != (p.mu, p.cone):
            self._mu_key = (p.mu, p.cone)
            self._mu_tilde = pyramid_mu(p.mu, p.cone)
        mu_tilde = self._mu_tilde
        args = (self.kin, tasks, mu_tilde, p.regularization, p.torque_limits, p.joint_limits,
                p.joint_damping)
        try:
            return qp.solve(*args)
        except QPError:
            self.stats.qp_cold_restarts += 1
            qp.reset_warm_start()
            try:
                return qp.solve(*args)
            except QPError as err:
                self.stats.qp_failures += 1
                self.message = str(err)
                return None

    def tick(self) -> None:
        """One control tick and one 1 ms physics step. After the walk the robot keeps
        standing under control; after a fall or a fault nothing happens.

        Each piece of math runs once, in its one definition: the references
        (`_fill_reference_rows`), the tasks (walking.kernels.walking_task_rows), the QP
        (walking.qp), the log row (walking.kernels.fill_log_row). At 1 kHz, right after the
        physics step has evicted the caches, each Python-level step costs about a
        microsecond, so the loop makes few of them.
        """
        if self.fell or self.fault:
            return
        clock = time.perf_counter
        t0 = clock()
        sim, kin = self.sim, self.kin
        q, v = sim.state()
        kin.update(q, v)
        t1 = clock()
        placements = kin.frame_placements  # left foot, right foot, chest, pelvis
        # DART's contacts in the last physics step (walking.sim.DartSim.contact_reading):
        # first the normal (vertical) force on each foot.
        contacts = sim.contact_reading(placements[0, 0, 3], placements[0, 1, 3],
                                       placements[1, 0, 3], placements[1, 1, 3])
        force_left, force_right = contacts[0], contacts[1]
        if self._check_fall(q, v):
            return
        spec = self.spec
        # Phase transitions (time-based; a swing waits for touchdown up to a bound, and a
        # foot landed up to TOUCHDOWN_EARLY_S early is held where it is until then).
        side = spec.phase.swing_side
        early = TOUCHDOWN_EARLY_S if side is not None else 0.0
        if self.phase_time >= spec.duration_s - early - 1e-9:
            overdue = self.phase_time - spec.duration_s
            landed = side is not None and (force_left if side == "left" else force_right
                                           ) > TOUCHDOWN_FORCE_N
            if overdue < -1e-9:
                if landed and side is not None:
                    self._hold_landed_foot(side)
            elif side is None or landed or overdue >= TOUCHDOWN_WAIT_MAX_S:
                self._advance_phase(landed)
        refs = self._fill_reference_rows()
        if self._swing_yaw is not None:
            self._fill_rotation_rows()
        tasks = self.tasks.update_rows(refs, self._rotations_desired, self.q0, self._gains(),
                                       self._weights(), self._angular_rows)
        if self.extra_tasks:
            extra = [checked_rows(task, kin) for task in self.extra_tasks]
            self._extra_rows = tuple(len(rows.acceleration) for rows in extra)
            tasks = stack_with_tasks(tasks, extra)
        self._task_stack = tasks
        t2 = clock()
        sol = self._solve(tasks)
        t3 = clock()
        stats = self.stats
        if sol is None:
            self._hold_ticks += 1
            if self._last_solution is None or self._hold_ticks > QP_HOLD_MAX_TICKS:
                self._declare_fault(f"QP failed for {self._hold_ticks} ticks in a row "
                                    f"({self.message}); walk stopped")
                return
            tau = self._last_solution.tau_nm
            status, solve_us, iters = _HELD_CODE, float("nan"), 0
        else:
            self._hold_ticks = 0
            self._last_solution = sol
            tau = sol.tau_nm
            status, solve_us, iters = _SOLVED_CODE, sol.solve_time_us, sol.iterations
            stats.qp_solve_us.append(solve_us)
            stats.qp_update_us.append(sol.update_time_us)
            stats.qp_iterations.append(iters)
        self._qp_tick = (status, solve_us, iters)
        tau = kernels.limit_torques(tau, self.robot.effort_limit_nm, self.params.torque_limits,
                                    stats.peak_tau_nm)
        if self._log_enabled:
            # Desired and actual at the same instant; actual = DART's state (q, v read from
            # DART this tick) through forward kinematics; tau as applied.
            self.log.append_row(
                sim.time_s, self._phase_code, refs[0], kin.com, refs[3], placements[0, :3, 3],
                refs[6], placements[1, :3, 3], force_left, force_right, solve_us, status,
                iters, q, v, tau, placements, self._rotations_desired, contacts)
        t4 = clock()
        sim.step(tau)
        t5 = clock()
        self.phase_time += TIME_STEP_S
        if self.finish_time_s is None and self.standing_at_end:
            self.finish_time_s = sim.time_s
        # In STAGES order, then the whole tick.
        stats.times_us.append(((t1 - t0) * 1e6, (t2 - t1) * 1e6, (t3 - t2) * 1e6,
                               (t4 - t3) * 1e6, (t5 - t4) * 1e6, (t5 - t0) * 1e6))

    # ------------------------------------------------------------------ faults
    def _declare_fault(self, reason: str) -> None:
        self.fault = reason
        self.fault_time_s = self.sim.time_s
        self.message = f"stopped at t = {self.sim.time_s:.3f} s: {reason}"

    def _declare_fall(self, reason: str) -> None:
        self.fell = True
        self.fall_reason = reason
        self.fall_time_s = self.sim.time_s
        self.message = f"fell at t = {self.sim.time_s:.3f} s: {reason}"

    def _check_fall(self, q: np.ndarray, v: np.ndarray) -> bool:
        """Fall detection on the state read from DART this tick (so within one tick of
        the event): non-finite state, pelvis too low or tilted, a non-foot body at the
        ground. Declares the fall and returns True."""
        if not math.isfinite(q.sum() + v.sum()):  # NaN and inf propagate through sums
            self._declare_fall("non-finite simulation state")
            return True
        kin = self.kin
        pelvis = self.robot.pelvis_frame_id
        height = kin.position(pelvis)[2]
        cos_tilt = kin.rotation(pelvis)[2, 2]
        # The tilt angle (an acos) only when the pelvis z axis is not clearly upright.
        tilt = (math.acos(max(-1.0, min(1.0, cos_tilt))) if cos_tilt < _UPRIGHT_COS
                else 0.0)
        if height < FALL_PELVIS_HEIGHT_M:
            self._declare_fall(f"pelvis height {height:.3f} m < {FALL_PELVIS_HEIGHT_M} m")
        elif tilt > FALL_TILT_RAD:
            self._declare_fall(f"pelvis tilt {tilt:.2f} rad > {FALL_TILT_RAD} rad")
        elif self._ticks_since_body_check >= NON_FOOT_CHECK_EVERY_TICKS:
            self._ticks_since_body_check = 0
            low = min(kin.position(fid)[2] for fid in self._non_foot_frames)
            if low < NON_FOOT_CONTACT_M:
                self._declare_fall(f"a non-foot body touched the ground (height {low:.3f} m)")
        self._ticks_since_body_check += 1
        return self.fell

    # ------------------------------------------------------------------ running
    def run(self, max_sim_time_s: float | None = None,
            each_phase: Callable[[], None] | None = None) -> None:
        """Tick until the walk has an outcome.

        Without `max_sim_time_s` a walk still going RUN_OVERTIME_S after its plan ends is a
        fault (the controller never got it to the end); with it, the walk is "stopped" at
        that time if nothing else ended it first. `each_phase`, if given, is called after
        every tick that began a new phase (the CLI sends the log on from there).
        """
        if max_sim_time_s is None:
            limit = self.planned_duration_s() + RUN_OVERTIME_S
        else:
            limit = max_sim_time_s
        phase_index = self.phase_index
        while not self.finished and self.sim.time_s < limit - 1e-9:
            self.tick()
            if each_phase is not None and self.phase_index != phase_index:
                phase_index = self.phase_index
                each_phase()
        if self.finished:
            return
        if max_sim_time_s is None:
            self._declare_fault(f"the walk had not ended {RUN_OVERTIME_S:g} s after its plan "
                                f"({limit:.3f} s)")
        else:
            self.stopped_reason = f"time limit of {limit:g} s reached"
            self.message = f"stopped at t = {self.sim.time_s:.3f} s: {self.stopped_reason}"

    def planned_duration_s(self) -> float:
        return sum(s.duration_s for s in self.schedule if math.isfinite(s.duration_s)) \
            + FINAL_SETTLE_S

    def snapshot(self) -> Snapshot:
        return make_snapshot(self)

    def push(self, impulse_world_ns: np.ndarray, duration_s: float = PUSH_DURATION_S) -> None:
        """A push on the pelvis: `impulse_world_ns` [N s] spread over `duration_s` (a shove;
        a 1 ms blow of tens of N s makes the light pelvis link explode numerically)."""
        if not (np.isfinite(impulse_world_ns).all() and TIME_STEP_S <= duration_s <= 1.0):
            raise ParameterError(f"push impulse {impulse_world_ns!r} over {duration_s!r} s: "
                                 "need finite values and a duration in [0.001, 1] s")
        self.sim.push(np.asarray(impulse_world_ns, float) / duration_s, duration_s)


LIVE_FIELDS = live_fields()
STEP_FIELDS = step_fields()


PLAN_SAMPLES = 30  # points of a drawn trajectory


def _sample(traj: CoMTrajectory | SwingTrajectory) -> np.ndarray:
    return traj.positions(np.linspace(0.0, traj.duration_s, PLAN_SAMPLES))


# A joint counts as at its torque limit within this fraction of it, and at its position
# limit within AT_POSITION_LIMIT_RAD of its range's end (for the page's highlights).
AT_LIMIT_FRACTION = 1e-3
AT_POSITION_LIMIT_RAD = 1e-3


def qp_view(w: Walker) -> QPView:
    """The QP's state after the walker's last tick (walking.observe.QPView)."""
    status_code, solve_us, iterations = w._qp_tick
    qp = w._qp_now
    sol = w._last_solution
    planned: dict[str, float] = {}
    blocks = dict(w.tasks.blocks)
    row = w.tasks.jacobian.shape[0]
    stack = w._task_stack
    for task, m in zip(w.extra_tasks, w._extra_rows, strict=True):  # after the walker's own
        blocks[getattr(task, "name", type(task).__name__)] = slice(row, row + m)
        row += m
    residuals = {name: float("nan") for name in blocks}
    if sol is not None and stack is not None:
        forces = sol.forces_n.reshape(len(qp.contact_sides), -1, 3)
        planned = {side: float(forces[i, :, 2].sum())
                   for i, side in enumerate(qp.contact_sides)}
        residuals = task_residuals(stack.jacobian, stack.target, stack.sqrt_weight, sol.dv,
                                   blocks)
    return QPView(QP_STATUSES[status_code], int(iterations), float(solve_us),
                  qp.contact_sides, residuals, qp.active_constraints(), qp.rows_by_kind(),
                  planned)


def make_snapshot(w: Walker) -> Snapshot:
    """An immutable picture of `w` now (all arrays copied; DART values for 'actual')."""
    sim = w.sim
    q, _ = sim.state()
    contacts = sim.foot_contacts()
    # Before the first physics step DART has reported no contact yet (the feet start
    # exactly on the ground): a foot flat on the ground then counts as in contact.
    kin = w.kin
    on_ground = {s: sim.time_s == 0.0 and abs(kin.position(w.robot.foot_frame_id[s])[2])
                 < GROUND_CONTACT_TOLERANCE_M for s in M.SIDES}
    in_contact = tuple(s for s in M.SIDES if contacts[s].in_contact or on_ground[s])
    corners = {}
    for s in M.SIDES:
        T = sim.body_transform(M.SOLE_FRAME[s])
        local = M.foot_corners_in_sole()
        corners[s] = local @ T[:3, :3].T + T[:3, 3]
    points = np.vstack([contacts[s].points_world_m for s in M.SIDES])
    forces = np.vstack([contacts[s].point_forces_world_n for s in M.SIDES])
    done = sum(1 for s in w.schedule[: w.phase_index] if s.phase.swing_side)
    com_ref, foot_refs = w._references()
    ghost_com, ghost_zmp = w.planner.ghost()
    robot = w.robot
    at_torque_limit: tuple[str, ...] = ()
    if w._last_solution is not None:
        tau = np.abs(w._last_solution.tau_nm)
        at_torque_limit = tuple(robot.joint_names[j] for j in np.flatnonzero(
            tau >= robot.effort_limit_nm * (1.0 - AT_LIMIT_FRACTION)))
    q_a = q[M.NQ_BASE:]
    near = np.minimum(q_a - robot.lower_position_rad, robot.upper_position_rad - q_a)
    at_position_limit = tuple(robot.joint_names[j]
                              for j in np.flatnonzero(near < AT_POSITION_LIMIT_RAD))
    return Snapshot(
        t=sim.time_s, phase=w.phase.value, q=q, com=sim.com_world_m(),
        com_des=com_ref.position.copy(), footsteps=tuple(w.footsteps),
        next_footstep_index=done, feet_in_contact=in_contact, foot_corners=corners,
        contact_points=points, contact_forces=forces,
        mu_tilde=pyramid_mu(w.params.mu, w.params.cone),
        com_plan=_sample(w._com_plan) if w._com_plan is not None else np.zeros((0, 3)),
        com_ghost=ghost_com.copy(), zmp_reference=ghost_zmp.copy(),
        swing_plan=_sample(w._swing) if w._swing is not None else np.zeros((0, 3)),
        fell=w.fell, fall_reason=w.fall_reason, fault=w.fault, finished=w.finished,
        message=w.message, outcome=w.outcome, steps_landed=w.stats.steps_completed,
        missed_touchdowns=w.stats.missed_touchdowns,
        cop=centre_of_pressure(points, forces),
        zmp_plan=planned_zmp(com_ref.position, com_ref.acceleration, GRAVITY_M_S2),
        slip_ratio=slip_ratios(forces, w.params.mu),
        foot_des={s: foot_refs[s].position.copy() for s in M.SIDES},
        feet={s: kin.position(robot.foot_frame_id[s]).copy() for s in M.SIDES},
        force_z_n={s: float(contacts[s].force_world_n[2]) for s in M.SIDES},
        qp=qp_view(w), joints_at_torque_limit=at_torque_limit,
        joints_at_position_limit=at_position_limit,
        params=w.params)

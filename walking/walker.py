"""The closed loop: one control tick per 1 ms physics step.

`Walker` is the whole backend behind one small API (reset, tick, run, set_params,
snapshot, record, push), used headless by `python -m walking` and by the app's sim
process. Each tick: DART's state -> the kinematics -> the phase (the gait plan: the
schedule and the footsteps, walking.gait_plan; touchdowns, walking.outcome) -> the
references (walking.references) -> the tasks (walking.tasks) -> the QP of the phase's
contact set (walking.qp) -> the torques -> one physics step (walking.sim). A fall or a
fault ends the walk (walking.outcome); the log (walking.recorder) keeps every tick.
"""

from __future__ import annotations

import copy
import time
import uuid
from collections.abc import Callable

import numpy as np

from walking import model as M
from walking._proxsuite import build as proxsuite_build
from walking.balance import LATERAL_RETURN_M, Balance
from walking.checkpoint import (
    CHECKPOINT_VERSION,
    Checkpoint,
    Checkpointable,
    checked_checkpoint,
    restore_parts,
    take_parts,
)
from walking.com_planners import CoMPlanner, make_planner
from walking.contacts import pyramid_mu
from walking.errors import ParameterError, QPError, TaskError
from walking.footsteps import FIRST_SWING_SIDE, other_side
from walking.fsm import Phase, PhaseSpec
from walking.gait_plan import GaitPlan, PhasePlan
from walking.joints import limit_torques
from walking.kinematics import Kinematics
from walking.outcome import FallDetector, Verdict, VerdictField, swing_over
from walking.params import PUSH_DURATION_S, TIME_STEP_S, WalkParams, live_fields, step_fields
from walking.push_spec import PushSpec
from walking.qp import QPSolution, WholeBodyQP
from walking.recorder import PHASE_CODE, STATUS_CODE, Recorder, WalkStats
from walking.references import Reference, TickReferences
from walking.run_record import RunRecord
from walking.sim import GROUND_SIZE_M, NON_FOOT_BODIES, DartSim, sim_key
from walking.snapshot import Snapshot
from walking.swing import SwingPlanner, make_swing_planner
from walking.tasks import (
    Task,
    TaskStack,
    WalkingTasks,
    checked_rows,
    phase_weights,
    stack_with_tasks,
    task_gains,
)
from walking.walker_snapshot import make_snapshot

# Walks stay this far from the ground's centre (its edge less a margin for the feet) [m].
WALK_AREA_HALF_M = min(GROUND_SIZE_M[:2]) / 2 - 0.5
FINAL_SETTLE_S = 0.5  # standing still at the end before a run counts as finished
QP_HOLD_MAX_TICKS = 20  # hold the last good torques this many ticks, then stop
RUN_OVERTIME_S = 3.0  # Walker.run: a walk not ended this long after its plan is a fault
_SOLVED_CODE = STATUS_CODE["SOLVED"]
_HELD_CODE = STATUS_CODE["HELD"]
LIVE_FIELDS = live_fields()
STEP_FIELDS = step_fields()
_PROXSUITE_BUILD = proxsuite_build()  # the build that computes the walk (walking._proxsuite)


class Walker:
    """iCub walking in DART under the whole-body QP."""

    def __init__(self, params: WalkParams | None = None, log: bool = True,
                 eliminate_torques: bool = True, history_ticks: int | None = None,
                 extra_tasks: list[Task] | tuple[Task, ...] = (),
                 com_planner: CoMPlanner | None = None,
                 swing_planner: SwingPlanner | None = None) -> None:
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
            swing_planner: a swing rule of your own (walking.swing.SwingPlanner); by
                default the method's rule `params.swing_rule` names.
        """
        for task in extra_tasks:
            if not callable(getattr(task, "rows", None)):
                raise TaskError(f"extra task {task!r} has no rows(kin) method (subclass "
                                "walking.tasks.Task)")
        self.extra_tasks = tuple(extra_tasks)
        if com_planner is not None and not callable(getattr(com_planner, "phase_plan", None)):
            raise ParameterError(f"com_planner {com_planner!r} has no phase_plan(ctx) method "
                                 "(subclass walking.com_planners.CoMPlanner)")
        if swing_planner is not None and not callable(getattr(swing_planner, "plan", None)):
            raise ParameterError(f"swing_planner {swing_planner!r} has no plan(ctx) method "
                                 "(subclass walking.swing.SwingPlanner)")
        self._own_planner = com_planner
        self._own_swing_planner = swing_planner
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
        self.falls = FallDetector(self.robot.pelvis_frame_id,
                                   [self.robot.model.getFrameId(n) for n in NON_FOOT_BODIES])
        self.qp_now = self.controllers[("left", "right")]  # the phase's controller
        qp = self.qp_now
        # What a checkpoint restored here must come from: the robot and the QP's form.
        self._model_key = (M.urdf_path().name, self.robot.nq, self.robot.nv,
                           qp.eliminate_torques, qp.drop_unloaded_points, qp.n, qp.n_in)
        self.balance = Balance()  # the DCM and the step adjustment (walking.balance)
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
        # pelvis. Turning rotates them about the world z axis (TickReferences).
        kin, robot = self.kin, self.robot
        self.references = TickReferences(np.array(
            [kin.rotation(robot.foot_frame_id["left"]), kin.rotation(robot.foot_frame_id["right"]),
             kin.rotation(robot.chest_frame_id), kin.rotation(robot.pelvis_frame_id)]),
            TIME_STEP_S)
        self.plan = GaitPlan(p)
        self.planner = self._own_planner or make_planner(p.com_planner)
        self.swing_planner = self._own_swing_planner or make_swing_planner(p.swing_rule)
        self.phase_time = 0.0
        self.verdict = Verdict()
        self.falls.reset()
        self.stats = WalkStats(self.robot.na, self._history_ticks)
        self.log = Recorder(self.robot.na)
        # Checkpoints (walking.checkpoint): which walk this is, and its ticks so far (each
        # a physics step and, when logging, a log row: the log holds the last len(log)).
        self.walk_id = uuid.uuid4().hex
        self.ticks = 0
        self.last_solution: QPSolution | None = None
        self.tasks_now: TaskStack | None = None  # the tasks of the last tick's QP
        self.extra_rows = tuple(0 for _ in self.extra_tasks)  # rows of each extra task
        # The last tick's QP status code, solve time [us] and iterations (for snapshots).
        self.qp_tick: tuple[int, float, int] = (STATUS_CODE["NOT_RUN"], float("nan"), 0)
        self._hold_ticks = 0
        self._pending_params: WalkParams | None = None
        self._mu_key: tuple[float, str] | None = None  # (mu, cone) of _mu_tilde
        self._mu_tilde = 0.0
        self.phase_plan: PhasePlan | None = None
        self._last_phase_s = 0.0  # how long the phase before this one lasted
        self.balance.reset()
        self._pushes: list[PushSpec] = []  # scheduled (schedule_pushes), by time
        self._start_phase()

    # ------------------------------------------------------------------ the plan
    @property
    def schedule(self) -> list[PhaseSpec]:
        return self.plan.schedule

    @property
    def footsteps(self) -> list:
        return self.plan.footsteps

    @property
    def phase_index(self) -> int:
        return self.plan.phase_index

    @property
    def spec(self) -> PhaseSpec:
        return self.plan.spec

    @property
    def phase(self) -> Phase:
        return Phase.FALLEN if self.fell else self.plan.spec.phase

    @property
    def time_s(self) -> float:
        return self.sim.time_s

    # ------------------------------------------------------------------ the verdict
    # The verdict's (walking.outcome.Verdict), read through the walker.
    fell = VerdictField()
    fault = VerdictField()  # why the controller stopped the walk ("" if it did not)
    fall_reason = VerdictField()
    fall_time_s = VerdictField()
    fault_time_s = VerdictField()
    stopped_reason = VerdictField()
    finish_time_s = VerdictField()
    message = VerdictField()

    @property
    def contact_solver_stats(self) -> dict[str, float] | None:
        """DART's contact solver's counts so far (walking.sim.DartSim.contact_solver_stats)."""
        return self.sim.contact_solver_stats()

    @property
    def standing_at_end(self) -> bool:
        """In the final stand for FINAL_SETTLE_S, not fallen, no fault."""
        return not self.verdict.over and self.plan.at_end and self.phase_time >= FINAL_SETTLE_S

    @property
    def finished(self) -> bool:
        """Nothing more will happen: standing at the end of the walk, fallen, stopped by a
        fault or by run()'s time limit."""
        return self.verdict.over or bool(self.stopped_reason) or self.standing_at_end

    @property
    def outcome(self) -> str:
        """How the walk ended, or "" while it goes on: "walked" (standing at the end),
        "fell", "fault" (the controller stopped it) or "stopped" (run()'s time limit came
        first)."""
        return self.verdict.outcome(self.standing_at_end)

    @property
    def outcome_reason(self) -> str:
        return self.verdict.reason(self.outcome)

    @property
    def outcome_time_s(self) -> float | None:
        """When the outcome was decided [s of sim time] (None while the walk goes on)."""
        return self.verdict.time_s(self.outcome)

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
        p, old = self._pending_params, self.params
        self._pending_params = None
        self.params = p
        if self._own_planner is None and p.com_planner != old.com_planner:
            self.planner = make_planner(p.com_planner)
        if self._own_swing_planner is None and p.swing_rule != old.swing_rule:
            self.swing_planner = make_swing_planner(p.swing_rule)
        self.plan.adopt(p, old)

    def walk_again(self, direction: float = 1.0) -> bool:
        """After a walk ends standing: walk `distance` again, forward (+1) or back (-1).

        Returns False (and does nothing) unless the robot is standing at the end of a walk
        and the walk stays on the ground (WALK_AREA_HALF_M; `message` says why not).
        """
        if self.verdict.over or not self.plan.at_end:
            return False
        why_not = self.plan.walk_again(self.params, direction, WALK_AREA_HALF_M)
        if why_not:
            self.verdict.message = why_not
            return False
        self.verdict.walk_on()
        self.phase_time = 0.0
        self._start_phase()
        return True

    # ------------------------------------------------------------------ phases
    def _start_phase(self) -> None:
        spec = self.spec
        kin = self.kin
        qp = self.controllers[spec.phase.support_sides]  # this phase's controller
        if qp is not self.qp_now:
            qp.expect_all_points_loaded()
        self.qp_now = qp
        feet = {s: kin.position(self.robot.foot_frame_id[s]).copy() for s in M.SIDES}
        previous = self.phase_plan.com if self.phase_plan is not None else None
        params = self.params
        if self.balance.plan_from_measured:
            # After a step that moved: the CoM plan from DART's CoM and its velocity (the
            # old plan's state is where the robot would have been without the push).
            self.balance.plan_from_measured = False
            params = params.replace(preview_feedback=True)
        plan = self.plan.phase_plan(params, self.planner, self.swing_planner, kin.com,
                                    kin.com_velocity, feet, previous, self._last_phase_s)
        self.phase_plan = plan
        self.references.start_phase(plan.com, plan.swing, spec.phase.swing_side,
                                    plan.swing_yaw, feet, self.plan.feet_yaw)
        self._phase_code = PHASE_CODE[spec.phase]
        self.balance.start_phase(spec)

    def _advance_phase(self, touched_down: bool) -> None:
        """To the next phase; `touched_down`: DART reports the swing foot on the ground (a
        step counts only then; otherwise the swing timed out in the air). A step that the
        step adjustment moved lands where it was sent (walking.balance)."""
        spec = self.spec
        moved = self.balance.landed_step(spec) if spec.phase.swing_side else None
        if moved is not None:
            self.plan.move_step(moved)
            self.stats.adjusted_steps += 1
        if self.plan.advance() is not None:
            if touched_down:
                self.stats.steps_completed += 1
            else:
                self.stats.missed_touchdowns += 1
        self._last_phase_s = self.phase_time
        self.phase_time = 0.0
        if self.spec.phase is Phase.DSP:
            self._apply_pending_params()
            if self.balance.replan_pending:
                # The footsteps ahead from where the moved foot landed, to the same goal;
                # this phase's CoM plan from the robot's measured state (_start_phase).
                self.balance.replan_pending = False
                self.balance.plan_from_measured = True
                self.plan.replan_after_moved_step(
                    self.params, other_side(spec.phase.swing_side or FIRST_SWING_SIDE),
                    LATERAL_RETURN_M, self.balance.recovery_dsp_s(
                        self.params, self.plan.feet_landed, self.plan.feet_yaw))
        self._start_phase()

    # ------------------------------------------------------------------ control
    def references_now(self) -> tuple[Reference, dict[str, Reference]]:
        """The CoM's and the feet's references now (copies of the loop's rows)."""
        return self.references.now(self.phase_time)

    def task_stack(self, com_ref: Reference, foot_refs: dict[str, Reference]) -> TaskStack:
        """The QP's tasks at the state in `kin` (walking.tasks.WalkingTasks)."""
        return self.tasks.update(com_ref, foot_refs, self.references.rotations, self.q0,
                                 task_gains(self.params),
                                 phase_weights(self.params, self.spec.phase),
                                 self.references.angular)

    def _solve(self, tasks: TaskStack) -> QPSolution | None:
        p = self.params
        qp = self.qp_now
        if self._mu_key != (p.mu, p.cone):
            self._mu_key = (p.mu, p.cone)
            self._mu_tilde = pyramid_mu(p.mu, p.cone)
        args = (self.kin, tasks, self._mu_tilde, p.regularization, p.torque_limits,
                p.joint_limits, p.joint_damping)
        try:
            return qp.solve(*args)
        except QPError:
            self.stats.qp_cold_restarts += 1
            qp.reset_warm_start()
            try:
                return qp.solve(*args)
            except QPError as err:
                self.stats.qp_failures += 1
                self.verdict.message = str(err)
                return None

    def tick(self) -> None:
        """One control tick and one 1 ms physics step. After the walk the robot keeps
        standing under control; after a fall or a fault nothing happens.

        Each piece of math runs once, in its one definition: the references
        (walking.references.TickReferences), the tasks (walking.tasks.walking_task_rows),
        the QP (walking.qp), the log row (walking.recorder.fill_log_row). At 1 kHz, right
        after the physics step has evicted the caches, each Python-level step costs about
        a microsecond, so the loop makes few of them.
        """
        if self.verdict.over:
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
        fall = self.falls.check(kin, q, v)
        if fall:
            self.verdict.declare_fall(fall, sim.time_s)
            return
        spec = self.spec
        # Phase transitions (time-based; a swing waits for touchdown up to a bound, and a
        # foot landed up to TOUCHDOWN_EARLY_S early is held where it is until then). A
        # swing the step adjustment re-timed ends at its new time (walking.balance).
        side = spec.phase.swing_side
        over, landed, hold = swing_over(self.phase_time, self.balance.phase_end_s, side,
                                        force_left, force_right)
        references = self.references
        if over:
            self._advance_phase(landed)
        elif hold and side is not None:
            references.hold_swing(kin.position(self.robot.foot_frame_id[side]),
                                  self.phase_time)
        refs = references.fill(self.phase_time)
        if references.turning:
            references.fill_rotations(self.phase_time)
        p = self.params
        # The DCM; in single support the step adjustment may move the swing and the CoM
        # rows (walking.balance). com_des: the CoM plan's position, for the log.
        com_des = self.balance.tick(p, self.spec, self.phase_time, refs, self.plan.feet_yaw,
                                    kin.com, kin.com_velocity, self.stats)
        weights = self.balance.task_weights(p, phase_weights(p, self.spec.phase))
        tasks = self.tasks.update_rows(refs, references.rotations, self.q0, task_gains(p),
                                       weights, references.angular)
        if self.extra_tasks:
            extra = [checked_rows(task, kin) for task in self.extra_tasks]
            self.extra_rows = tuple(len(rows.acceleration) for rows in extra)
            tasks = stack_with_tasks(tasks, extra)
        self.tasks_now = tasks
        t2 = clock()
        sol = self._solve(tasks)
        t3 = clock()
        stats = self.stats
        if sol is None:
            self._hold_ticks += 1
            if self.last_solution is None or self._hold_ticks > QP_HOLD_MAX_TICKS:
                self.verdict.declare_qp_failed(self._hold_ticks, sim.time_s, self.balance.dcm, kin,
                                               self.robot.foot_frame_id, force_left, force_right)
                return
            tau = self.last_solution.tau_nm
            status, solve_us, iters = _HELD_CODE, float("nan"), 0
        else:
            self._hold_ticks = 0
            self.last_solution = sol
            tau = sol.tau_nm
            status, solve_us, iters = _SOLVED_CODE, sol.solve_time_us, sol.iterations
            stats.qp_solve_us.append(solve_us)
            stats.qp_update_us.append(sol.update_time_us)
            stats.qp_iterations.append(iters)
        self.qp_tick = (status, solve_us, iters)
        tau = limit_torques(tau, self.robot.effort_limit_nm, p.torque_limits, stats.peak_tau_nm)
        if self._log_enabled:
            # Desired and actual at the same instant; actual = DART's state (q, v read from
            # DART this tick) through forward kinematics; tau as applied.
            self.log.append_row(
                sim.time_s, self._phase_code, com_des, kin.com, refs[3], placements[0, :3, 3],
                refs[6], placements[1, :3, 3], force_left, force_right, solve_us, status,
                iters, q, v, tau, placements, references.rotations, contacts,
                self.balance.dcm, self.balance.dcm_des)
        t4 = clock()
        if self._pushes and sim.time_s >= self._pushes[0].at_s - 1e-9:
            self.push(self._pushes.pop(0).impulse_world_ns)
        sim.step(tau)
        t5 = clock()
        self.ticks += 1
        self.phase_time += TIME_STEP_S
        if self.verdict.finish_time_s is None and self.standing_at_end:
            self.verdict.finish_time_s = sim.time_s
        # In STAGES order, then the whole tick.
        stats.times_us.append(((t1 - t0) * 1e6, (t2 - t1) * 1e6, (t3 - t2) * 1e6,
                               (t4 - t3) * 1e6, (t5 - t4) * 1e6, (t5 - t0) * 1e6))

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
            if self.phase_index != phase_index:
                phase_index = self.phase_index
                if max_sim_time_s is None:  # a re-plan (step adjustment) may add steps
                    limit = max(limit, self.planned_duration_s() + RUN_OVERTIME_S)
                if each_phase is not None:
                    each_phase()
        if self.finished:
            return
        if max_sim_time_s is None:
            self.verdict.declare_fault(f"the walk had not ended {RUN_OVERTIME_S:g} s after "
                                       f"its plan ({limit:.3f} s)", self.sim.time_s)
        else:
            self.verdict.declare_stopped(f"time limit of {limit:g} s reached", self.sim.time_s)

    def planned_duration_s(self) -> float:
        return self.plan.planned_duration_s() + FINAL_SETTLE_S

    def snapshot(self) -> Snapshot:
        """An immutable picture of the walk now (walking.walker_snapshot)."""
        return make_snapshot(self)

    def record(self) -> RunRecord:
        """What the run's files are written from, now (walking.run_record, walking.report):
        the log frozen as it is, copies of the counters, a snapshot."""
        return RunRecord(
            log=self.log.frozen(), stats=copy.deepcopy(self.stats), robot=self.robot,
            params=self.params, schedule=tuple(self.schedule), footsteps=tuple(self.footsteps),
            time_s=self.time_s, outcome=self.outcome, outcome_reason=self.outcome_reason,
            outcome_time_s=self.outcome_time_s, fell=self.fell, fall_time_s=self.fall_time_s,
            fall_reason=self.fall_reason, fault=self.fault, final=self.snapshot(),
            contact_solver_stats=self.contact_solver_stats)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_parts(self) -> dict[str, Checkpointable]:
        """The walk's stateful parts, by name, each offering its own state to a checkpoint
        (walking.checkpoint). A part added to the walker joins checkpoints here."""
        parts: dict[str, Checkpointable] = {
            "sim": self.sim, "plan": self.plan, "references": self.references,
            "com_planner": self.planner, "swing_planner": self.swing_planner,
            "falls": self.falls, "verdict": self.verdict, "stats": self.stats,
            "balance": self.balance}
        parts.update({"qp:" + "+".join(sides): qp for sides, qp in self.controllers.items()})
        return parts

    def checkpoint(self) -> Checkpoint:
        """Everything the walk's future depends on, now, as plain picklable data
        (walking.checkpoint). Take it between ticks."""
        loop = {"params": self.params, "pending_params": self._pending_params,
                "q0": self.q0.copy(), "phase_time": self.phase_time,
                "phase_plan": self.phase_plan, "last_phase_s": self._last_phase_s,
                "phase_code": self._phase_code, "qp_sides": self.qp_now.contact_sides,
                "last_solution": copy.deepcopy(self.last_solution), "qp_tick": self.qp_tick,
                "hold_ticks": self._hold_ticks, "extra_rows": self.extra_rows,
                "kin": (self.kin.q.copy(), self.kin.v.copy()), "pushes": list(self._pushes)}
        return Checkpoint(CHECKPOINT_VERSION, self._model_key, _PROXSUITE_BUILD,
                          self.walk_id, self.ticks, self.sim.time_s, loop,
                          take_parts(self.checkpoint_parts()))

    def restore(self, checkpoint: Checkpoint) -> None:
        """Back exactly to `checkpoint` (from this walker or another of the same model and
        QP form, in any process): walking on with nothing changed repeats the future that
        followed it. The log's rows after it are dropped; a log that does not reach back
        to it (another walk, another walker, rows trimmed) starts afresh from it."""
        ck = checked_checkpoint(checkpoint, self._model_key)
        s = ck.loop
        if ck.parts["sim"].sim_key != self._sim_key:
            friction, damping, solver = self._sim_key = ck.parts["sim"].sim_key
            self.sim = DartSim(friction, damping, contact_solver=solver)
        p = self.params = s["params"]
        self._pending_params = s["pending_params"]
        if self._own_planner is None and self.planner.name != p.com_planner:
            self.planner = make_planner(p.com_planner)
        if self._own_swing_planner is None and self.swing_planner.name != p.swing_rule:
            self.swing_planner = make_swing_planner(p.swing_rule)
        restore_parts(self.checkpoint_parts(), ck.parts)
        self.q0 = s["q0"].copy()
        self.phase_time, self.phase_plan = s["phase_time"], s["phase_plan"]
        self._last_phase_s, self._phase_code = s["last_phase_s"], s["phase_code"]
        self.qp_now = self.controllers[s["qp_sides"]]
        self.last_solution = copy.deepcopy(s["last_solution"])
        self.qp_tick, self._hold_ticks = s["qp_tick"], s["hold_ticks"]
        self.extra_rows = s["extra_rows"]
        self._pushes = list(s["pushes"])
        self.tasks_now = None  # the last tick's tasks (qp_view's residuals): not kept
        self._mu_key = None  # recomputed from the parameters at the next tick
        self.kin.update(s["kin"][0].copy(), s["kin"][1].copy())
        first = self.ticks - len(self.log)  # the tick of the log's first row
        if self._log_enabled and self.walk_id == ck.walk_id and first <= ck.ticks <= self.ticks:
            self.log.truncate(ck.ticks - first)
        else:
            self.log = Recorder(self.robot.na)
        self.walk_id, self.ticks = ck.walk_id, ck.ticks

    def schedule_pushes(self, pushes: list[PushSpec] | tuple[PushSpec, ...]) -> None:
        """Pushes to apply at their sim times (walking.push_spec; the CLI's --push), each
        by `push` at the first tick at or after its time (a push that starts while another
        is under way replaces it). Cleared by reset."""
        self._pushes = sorted(pushes, key=lambda push: push.at_s)

    def push(self, impulse_world_ns: np.ndarray, duration_s: float = PUSH_DURATION_S) -> None:
        """A push on the pelvis: `impulse_world_ns` [N s] spread over `duration_s` (a shove;
        a 1 ms blow of tens of N s makes the light pelvis link explode numerically)."""
        if not (np.isfinite(impulse_world_ns).all() and TIME_STEP_S <= duration_s <= 1.0):
            raise ParameterError(f"push impulse {impulse_world_ns!r} over {duration_s!r} s: "
                                 "need finite values and a duration in [0.001, 1] s")
        self.sim.push(np.asarray(impulse_world_ns, float) / duration_s, duration_s)

    @property
    def push_in_flight(self) -> bool:
        return self.sim.push_in_flight

"""A Walker's Snapshot (walking.snapshot): what a renderer sees of the walk now, with
"actual" values from DART's state, and the QP's inner state (walking.observe.QPView).

`make_snapshot` reads a walker through the public names of `WalkerParts` (a Walker has
them all), so this module does not import the walker.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from walking import model as M
from walking.balance import Balance
from walking.com_planners import CoMPlanner
from walking.contacts import pyramid_mu
from walking.footsteps import Footstep
from walking.fsm import Phase
from walking.gait_plan import GaitPlan, PhasePlan
from walking.kinematics import Kinematics
from walking.observe import (
    QPView,
    centre_of_pressure,
    joints_at_position_limit,
    joints_at_torque_limit,
    planned_zmp,
    slip_ratios,
    task_residuals,
)
from walking.outcome import Verdict
from walking.params import GRAVITY_M_S2, WalkParams
from walking.qp import QPSolution, WholeBodyQP
from walking.recorder import QP_STATUSES, WalkStats
from walking.references import Reference, Trajectory
from walking.sim import DartSim
from walking.snapshot import Snapshot
from walking.tasks import Task, TaskStack, WalkingTasks

PLAN_SAMPLES = 30  # points of a drawn trajectory
GROUND_CONTACT_TOLERANCE_M = 1e-3  # a foot this close to the ground at t = 0 stands on it


class WalkerParts(Protocol):
    """What a snapshot reads of a walker (walking.walker.Walker's public names)."""

    sim: DartSim
    kin: Kinematics
    robot: M.RobotModel
    params: WalkParams
    plan: GaitPlan
    phase_plan: PhasePlan | None
    planner: CoMPlanner
    verdict: Verdict
    stats: WalkStats
    tasks: WalkingTasks
    tasks_now: TaskStack | None
    extra_tasks: tuple[Task, ...]
    extra_rows: tuple[int, ...]
    qp_now: WholeBodyQP
    qp_tick: tuple[int, float, int]
    last_solution: QPSolution | None
    balance: Balance
    phase_time: float

    @property
    def phase(self) -> Phase: ...

    @property
    def finished(self) -> bool: ...

    @property
    def outcome(self) -> str: ...

    def references_now(self) -> tuple[Reference, dict[str, Reference]]: ...


def _sample(traj: Trajectory) -> np.ndarray:
    return traj.positions(np.linspace(0.0, traj.duration_s, PLAN_SAMPLES))


def qp_view(w: WalkerParts) -> QPView:
    """The QP's state after the walker's last tick (walking.observe.QPView)."""
    status_code, solve_us, iterations = w.qp_tick
    qp = w.qp_now
    sol = w.last_solution
    planned: dict[str, float] = {}
    blocks = dict(w.tasks.blocks)
    row = w.tasks.jacobian.shape[0]
    stack = w.tasks_now
    for task, m in zip(w.extra_tasks, w.extra_rows, strict=True):  # after the walker's own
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


def _swing_now(w: WalkerParts, swing: Trajectory | None) -> np.ndarray:
    """The swing plan drawn: the phase's, or the rest of the swing re-targeted by the
    step adjustment (walking.balance) once it moved."""
    retargeted = w.balance.retargeted
    if retargeted is None:
        return _sample(swing) if swing is not None else np.zeros((0, 3))
    out = np.zeros((3, 3))
    points = []
    for t in np.linspace(w.phase_time, max(retargeted.end_s, w.phase_time), PLAN_SAMPLES):
        retargeted.evaluate(float(t), 0.0, out)
        points.append(out[0].copy())
    return np.array(points)


def make_snapshot(w: WalkerParts) -> Snapshot:
    """An immutable picture of `w` now (all arrays copied; DART values for 'actual')."""
    sim = w.sim
    q, _ = sim.state()
    contacts = sim.foot_contacts()
    # Before the first physics step DART has reported no contact yet (the feet start
    # exactly on the ground): a foot flat on the ground then counts as in contact.
    kin, robot, verdict = w.kin, w.robot, w.verdict
    on_ground = {s: sim.time_s == 0.0 and abs(kin.position(robot.foot_frame_id[s])[2])
                 < GROUND_CONTACT_TOLERANCE_M for s in M.SIDES}
    in_contact = tuple(s for s in M.SIDES if contacts[s].in_contact or on_ground[s])
    corners = {}
    for s in M.SIDES:
        T = sim.body_transform(M.SOLE_FRAME[s])
        corners[s] = M.foot_corners_in_sole() @ T[:3, :3].T + T[:3, 3]
    points = np.vstack([contacts[s].points_world_m for s in M.SIDES])
    forces = np.vstack([contacts[s].point_forces_world_n for s in M.SIDES])
    com_ref, foot_refs = w.references_now()
    ghost_com, ghost_zmp = w.planner.ghost()
    at_torque_limit: tuple[str, ...] = ()
    if w.last_solution is not None:
        at_torque_limit = joints_at_torque_limit(robot.joint_names, w.last_solution.tau_nm,
                                                 robot.effort_limit_nm)
    at_position_limit = joints_at_position_limit(robot.joint_names, q[M.NQ_BASE:],
                                                 robot.lower_position_rad,
                                                 robot.upper_position_rad)
    phase_plan = w.phase_plan
    swing = phase_plan.swing if phase_plan is not None else None
    spec = w.plan.spec
    stance = {"left": "right", "right": "left"}.get(spec.phase.swing_side or "", "left")
    support = (np.vstack([corners[s][:, :2] for s in in_contact]) if in_contact
               else np.zeros((0, 2)))
    footsteps = tuple(w.plan.footsteps)
    target = w.balance.step_target
    if (w.balance.engaged and target is not None and spec.footstep is not None
            and any(f is spec.footstep for f in footsteps)):
        # The step adjustment is moving this swing's footstep: show where the foot is sent.
        moved = Footstep(spec.footstep.side, np.array([target[0], target[1], 0.0]),
                         spec.footstep.yaw_rad)
        footsteps = tuple(moved if f is spec.footstep else f for f in footsteps)
    zero_step, one_step = w.balance.capture_regions(
        w.params, spec, w.phase_time, support, kin.position(robot.foot_frame_id[stance]),
        w.plan.feet_yaw[stance])
    return Snapshot(
        t=sim.time_s, phase=w.phase.value, q=q, com=sim.com_world_m(),
        com_des=com_ref.position.copy(), footsteps=footsteps,
        next_footstep_index=w.plan.steps_done, feet_in_contact=in_contact,
        foot_corners=corners, contact_points=points, contact_forces=forces,
        mu_tilde=pyramid_mu(w.params.mu, w.params.cone),
        com_plan=_sample(phase_plan.com) if phase_plan is not None else np.zeros((0, 3)),
        com_ghost=ghost_com.copy(), zmp_reference=ghost_zmp.copy(),
        swing_plan=_swing_now(w, swing),
        fell=verdict.fell, fall_reason=verdict.fall_reason, fault=verdict.fault,
        finished=w.finished, message=verdict.message, outcome=w.outcome,
        steps_landed=w.stats.steps_completed, missed_touchdowns=w.stats.missed_touchdowns,
        cop=centre_of_pressure(points, forces),
        zmp_plan=planned_zmp(com_ref.position, com_ref.acceleration, GRAVITY_M_S2),
        slip_ratio=slip_ratios(forces, w.params.mu),
        foot_des={s: foot_refs[s].position.copy() for s in M.SIDES},
        feet={s: kin.position(robot.foot_frame_id[s]).copy() for s in M.SIDES},
        force_z_n={s: float(contacts[s].force_world_n[2]) for s in M.SIDES},
        qp=qp_view(w), joints_at_torque_limit=at_torque_limit,
        joints_at_position_limit=at_position_limit,
        params=w.params, dcm=w.balance.dcm.copy(), dcm_des=w.balance.dcm_des.copy(),
        capture_zero_step=zero_step, capture_one_step=one_step,
        step_adjusting=w.balance.engaged, adjusted_steps=w.stats.adjusted_steps)

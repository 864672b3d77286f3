"""Is a gait physically possible for iCub? Inverse dynamics of the planned trajectories.

Before a walk, the nominal plan (CoM and swing splines of every phase, feet and pelvis as
planned, perfect tracking assumed) is turned into a whole-body motion q(t) by inverse
kinematics at every millisecond, differentiated to v(t), a(t), and checked against what
the ground and the motors can do:

- unilateral contact: the total vertical ground force m (a_com,z + g) must stay >= 0;
- friction: |F_xy| <= mu F_z (mu from the parameters, the pyramid's mu~);
- centre of pressure: the ZMP, from the CoM motion and the centroidal angular momentum
  rate, must stay inside the support polygon (one foot in SSP, both in DSP);
- the swing alone: one swing with the pelvis and the stance foot held still (the
  simplest possible body motion), its vertical ground force and joint torques;
- joint torques in single support: tau = rnea(q, v, a) - J_c^T w, with the stance-foot
  wrench w from the floating-base rows (unique on one foot), within the URDF limits. On two
  feet the split of the wrench is not unique, so no torque verdict is given there.

The inverse kinematics moves the floating base and the legs only (arms and torso hold
their posture), so the CoM plan is carried by the legs, as the QP does when walking.

Each check reports its worst value, where (time and phase) and by how much it breaks.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from walking import model as M
from walking.com_planners import CoMPlanner, CoMTrajectory, make_planner
from walking.contacts import pyramid_mu
from walking.footsteps import yaw_rotation
from walking.fsm import Phase
from walking.gait_plan import GaitPlan
from walking.params import GRAVITY_M_S2, WalkParams
from walking.swing import SwingContext, SwingPlanner, make_swing_planner

SAMPLE_DT_S = 0.002
IK_ITERATIONS = 30
IK_TOLERANCE = 1e-12
IK_DAMPING = 1e-10
# The walk's IK is damped so that a pose out of reach ends at the nearest one instead of
# diverging; a residual above IK_REACH_M is reported as out of reach.
IK_PLAN_DAMPING = 1e-6
IK_REACH_M = 1e-3
# The dynamics are differentiated only over samples whose IK converged this closely [m]: the
# second difference over 2 ms turns a residual of e into e / (2 ms)^2 of acceleration.
IK_CONVERGED_M = 1e-6
IK_REACH_TOLERANCE = 1e-8
FINAL_STAND_S = 0.2
# Steps of a walk the check covers (then the walk stops): the start, the steady gait and
# the stop are all in them, and later steps repeat the steady ones.
FEASIBILITY_MAX_STEPS = 12


@dataclass(frozen=True)
class Violation:
    requirement: str
    worst_value: float
    allowed: str
    time_s: float
    phase: str
    detail: str


@dataclass(frozen=True)
class SwingAloneReport:
    """One full swing with the pelvis and the stance foot held still: the swing foot goes
    from step_length behind the pelvis to step_length ahead of it (2 x step_length, as in
    mid-walk), apex swing_height, in T_SSP. What the stance foot's ground contact and the
    joints must supply for the swing leg's motion alone."""

    min_vertical_force_n: float
    max_vertical_force_n: float
    worst_joint: str  # of the swing leg, relative to its limit
    worst_joint_torque_nm: float
    worst_joint_limit_nm: float
    torque_by_joint_nm: dict[str, float]  # peak |torque| of every joint


@dataclass(frozen=True)
class FeasibilityReport:
    feasible: bool
    violations: tuple[Violation, ...]
    min_vertical_force_n: float
    max_vertical_force_n: float
    max_friction_ratio: float
    max_zmp_outside_m: float
    max_torque_ratio: float
    max_torque_joint: str
    max_torque_nm: float
    peak_com_horizontal_acc_m_s2: float
    checked_distance_m: float  # the plan checked: the walk's first steps (check_feasibility)
    # None when the swing foot cannot reach step_length behind or ahead of a still pelvis
    # (long steps): the walk's own plan, checked above, moves the pelvis along.
    swing_pelvis_still: SwingAloneReport | None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["violations"] = [asdict(v) for v in self.violations]
        return d

    def summary(self) -> str:
        over = f" (checked over the walk's first {self.checked_distance_m:g} m)"
        if self.feasible:
            lines = [f"feasibility: tracking the plan exactly meets every requirement{over}"]
        else:
            lines = ["feasibility: tracking the plan exactly would break (the controller "
                     f"must deviate from it){over}:"]
        for v in self.violations:
            when = f"at t = {v.time_s:.3f} s, " if np.isfinite(v.time_s) else ""
            lines.append(f"  - {v.requirement}: {v.detail} ({when}{v.phase})")
        if self.swing_pelvis_still is None:
            lines.append("  (the swing alone with the pelvis held still is not checked: the "
                         "foot cannot reach step_length behind and ahead of a still pelvis)")
        return "\n".join(lines)


class PlanSample(NamedTuple):
    """One instant of the nominal plan."""

    t: float  # [s]
    phase: Phase
    com: np.ndarray  # (3, 3): CoM position, velocity, acceleration
    feet: dict[str, np.ndarray]  # each foot's centre (3,)
    feet_yaw: dict[str, float]  # each foot's heading [rad]


def nominal_plan(params: WalkParams, planner: CoMPlanner | None = None,
                 swing_planner: SwingPlanner | None = None) -> list[PlanSample]:
    """The ideal walk (perfect tracking), sampled every SAMPLE_DT_S: the walker's own gait
    plan (walking.gait_plan: footsteps, schedule, the CoM planner `params.com_planner`
    unless given, the swing rule `params.swing_rule` unless given), each phase starting
    from where the plan's last one ended and lasting exactly its duration."""
    p = params
    planner = planner or make_planner(p.com_planner)
    swing_planner = swing_planner or make_swing_planner(p.swing_rule)
    gait = GaitPlan(p)
    com = np.array([0.0, 0.0, p.com_height])
    velocity = np.zeros(3)
    previous: CoMTrajectory | None = None
    elapsed = 0.0
    t0 = 0.0
    samples = []
    while True:
        spec = gait.spec
        duration = spec.duration_s if np.isfinite(spec.duration_s) else FINAL_STAND_S
        phase = gait.phase_plan(p, planner, swing_planner, com, velocity, gait.feet_landed,
                                previous, elapsed)
        swing_side = spec.phase.swing_side
        n = round(duration / SAMPLE_DT_S)
        for k in range(n):
            t = k * SAMPLE_DT_S
            foot_pos = {s: gait.feet_landed[s].copy() for s in M.SIDES}
            foot_yaw = dict(gait.feet_yaw)
            if phase.swing is not None and swing_side is not None:
                foot_pos[swing_side] = np.asarray(phase.swing.evaluate(t).position, float)
                if phase.swing_yaw is not None:
                    foot_yaw[swing_side] = float(phase.swing_yaw.evaluate(t)[0][0])
            samples.append(PlanSample(t0 + t, spec.phase, np.array(phase.com.evaluate(t)),
                                      foot_pos, foot_yaw))
        t0 += n * SAMPLE_DT_S
        elapsed = n * SAMPLE_DT_S
        end = phase.com.evaluate(elapsed)
        com, velocity = end.position.copy(), end.velocity.copy()
        previous = phase.com
        if gait.at_end:
            return samples
        gait.advance()


def _leg_and_base_dofs(robot: M.RobotModel) -> np.ndarray:
    """Velocity indices the IK may move: the floating base and both legs (arms and torso
    keep their posture, so the CoM is carried by the legs as in the walk)."""
    free = list(range(M.NV_BASE))
    for prefix in ("l_", "r_"):
        for name in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll"):
            free.append(M.NV_BASE + M.joint_index(robot, prefix + name))
    return np.array(free)


def _ik(robot: M.RobotModel, data: pin.Data, q: np.ndarray, com: np.ndarray,
        feet: dict[str, np.ndarray], feet_yaw: dict[str, float], R_pelvis: np.ndarray,
        free: np.ndarray) -> tuple[np.ndarray, float]:
    """Damped Gauss-Newton on feet poses, CoM position and pelvis orientation (18
    unknowns). Returns q and the norm of what is left of the error (0 when the pose is
    reached; a pose out of the legs' reach ends at the nearest one)."""
    model = robot.model
    for _ in range(IK_ITERATIONS):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        errs, jacs = [], []
        for s in M.SIDES:
            fid = robot.foot_frame_id[s]
            target = pin.SE3(yaw_rotation(feet_yaw[s]), feet[s])
            errs.append(pin.log6(data.oMf[fid].actInv(target)).vector)
            jacs.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL))
        errs.append(com - pin.centerOfMass(model, data, q))
        jacs.append(pin.jacobianCenterOfMass(model, data, q))
        fid = robot.pelvis_frame_id
        errs.append(pin.log3(data.oMf[fid].rotation.T @ R_pelvis))
        jacs.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL)[3:])
        e = np.concatenate(errs)
        if e @ e < IK_TOLERANCE:
            break
        J = np.vstack(jacs)[:, free]
        dq = np.zeros(model.nv)
        dq[free] = J.T @ np.linalg.solve(J @ J.T + IK_PLAN_DAMPING * np.eye(len(e)), e)
        q = pin.integrate(model, q, dq)
    return q, float(np.sqrt(e @ e))


def checked_walk(params: WalkParams, max_steps: int) -> WalkParams:
    """`params` shortened to at most `max_steps` steps, turning as tightly: the same start,
    steady gait and stop, since every later step repeats the steady ones."""
    steps = max(1, min(max_steps, math.ceil(params.distance / params.step_length)))
    distance = min(params.distance, steps * params.step_length)
    if distance >= params.distance:
        return params
    return params.replace(distance=distance,
                          turn_deg=params.turn_deg * distance / params.distance)


def check_feasibility(params: WalkParams, max_steps: int = FEASIBILITY_MAX_STEPS,
                      com_planner: CoMPlanner | None = None,
                      swing_planner: SwingPlanner | None = None) -> FeasibilityReport:
    """Inverse dynamics of `params`' nominal plan over its first `max_steps` steps (then
    the stop), with the planners the parameters name unless given (a student's); see
    the module docstring."""
    params = checked_walk(params, max_steps)
    robot = M.load_robot_model()
    model = robot.model
    data = model.createData()
    q = M.standing_configuration(robot, params.spread, params.com_height)
    pin.framesForwardKinematics(model, data, q)
    R_pelvis = data.oMf[robot.pelvis_frame_id].rotation.copy()
    free = _leg_and_base_dofs(robot)
    samples = nominal_plan(params, com_planner, swing_planner)
    qs = []
    reach = (0.0, 0)  # the largest IK residual and where
    reached = []  # per sample: the IK reached the planned pose
    for k, sample in enumerate(samples):
        # The pelvis at the feet's mean heading, as the walker's pelvis task has it.
        heading = (sample.feet_yaw["left"] + sample.feet_yaw["right"]) / 2
        q, residual = _ik(robot, data, q, sample.com[0], sample.feet, sample.feet_yaw,
                          yaw_rotation(heading) @ R_pelvis, free)
        if residual > reach[0]:
            reach = (residual, k)
        reached.append(residual <= IK_CONVERGED_M)
        qs.append(q)
    dt = SAMPLE_DT_S
    n = len(qs)
    phases = [sample[1] for sample in samples]
    mass = robot.mass_kg
    mu_tilde = pyramid_mu(params.mu, params.cone)
    corners_local = M.foot_corners_in_centre_frame()
    # Worst value of each requirement and the sample index where it happened.
    worst: dict[str, Any] = dict(fz_min=(np.inf, 0), fz_max=(-np.inf, 0), friction=(0.0, 0),
                                 zmp=(0.0, 0), torque=(0.0, 0, 0, 0.0), acc=(0.0, 0))
    effort = robot.effort_limit_nm
    for k in range(2, n - 2):
        # Differences inside one phase only: the plan's accelerations jump at phase
        # boundaries, and a stencil across one would blend two phases' contacts.
        if phases[k + 1] is not phases[k]:
            i0, i1, i2 = k - 2, k - 1, k
        elif phases[k - 1] is not phases[k]:
            i0, i1, i2 = k, k + 1, k + 2
        else:
            i0, i1, i2 = k - 1, k, k + 1
        if not (reached[i0] and reached[i1] and reached[i2]):
            continue  # no motion to differentiate where the pose was not reached
        d01 = pin.difference(model, qs[i0], qs[i1])
        d12 = pin.difference(model, qs[i1], qs[i2])
        qk = qs[k]
        ak = (d12 - d01) / (dt * dt)
        vk = (d01 + d12) / (2 * dt) + ak * (k - i1) * dt
        phase = samples[k].phase
        tau = pin.rnea(model, data, qk, vk, ak)
        pin.computeCentroidalMomentumTimeVariation(model, data, qk, vk, ak)
        dh = data.dhg.vector  # rate of centroidal momentum: (linear, angular) about the CoM
        c = data.com[0]
        F = dh[:3] + np.array([0.0, 0.0, mass * GRAVITY_M_S2])  # total ground force
        dL = dh[3:]
        acc_h = float(np.linalg.norm(dh[:2]) / mass)
        if acc_h > worst["acc"][0]:
            worst["acc"] = (acc_h, k)
        if F[2] < worst["fz_min"][0]:
            worst["fz_min"] = (float(F[2]), k)
        if F[2] > worst["fz_max"][0]:
            worst["fz_max"] = (float(F[2]), k)
        ratio = float(np.linalg.norm(F[:2]) / F[2]) if F[2] > 1e-6 else np.inf
        if ratio > worst["friction"][0]:
            worst["friction"] = (ratio, k)
        # ZMP on z = 0: moment about p of the ground wrench vanishes in x, y.
        if F[2] > 1e-6:
            zmp = np.array([c[0] - (c[2] * F[0] + dL[1]) / F[2],
                            c[1] - (c[2] * F[1] - dL[0]) / F[2]])
        else:
            zmp = np.array([np.inf, np.inf])
        pin.computeJointJacobians(model, data, qk)
        pin.updateFramePlacements(model, data)
        support = phase.support_sides
        pts = np.vstack([corners_local @ data.oMf[robot.foot_frame_id[s]].rotation.T
                         + data.oMf[robot.foot_frame_id[s]].translation for s in support])
        outside = _distance_outside_box(zmp, pts[:, :2])
        if outside > worst["zmp"][0]:
            worst["zmp"] = (outside, k)
        if len(support) != 1:
            continue  # on two feet the wrench split is not unique: no torque verdict
        # The contact wrench at the stance foot centre from the floating-base rows.
        Jc = np.vstack([pin.getFrameJacobian(model, data, robot.foot_frame_id[s],
                                             pin.LOCAL_WORLD_ALIGNED) for s in support])
        w = np.linalg.lstsq(Jc[:, :6].T, tau[:6], rcond=None)[0]
        tau_j = tau[6:] - Jc[:, 6:].T @ w
        ratios = np.abs(tau_j) / effort
        j = int(np.argmax(ratios))
        if ratios[j] > worst["torque"][0]:
            worst["torque"] = (float(ratios[j]), k, j, float(tau_j[j]))
    names = [model.names[i] for i in range(2, model.njoints)]

    def at(k: int) -> tuple[float, str]:
        return samples[k].t, samples[k].phase.value

    violations = []
    if reach[0] > IK_REACH_M:
        violations.append(Violation(
            "reach", reach[0], f"<= {IK_REACH_M * 1000:g} mm", *at(reach[1]),
            f"the planned feet, CoM and upright pelvis are out of the legs' reach by "
            f"{reach[0] * 1000:.0f} mm (with the arms and torso in their posture); the "
            f"rest is checked where the pose was reached ({reached.count(True)} of "
            f"{len(reached)} samples)"))
    fz, k = worst["fz_min"]
    if fz < 0:
        violations.append(Violation(
            "unilateral contact", fz, ">= 0 N", *at(k),
            f"the ground would have to pull with {-fz:.0f} N (vertical force "
            f"{fz:.0f} .. {worst['fz_max'][0]:.0f} N; weight {mass * GRAVITY_M_S2:.0f} N)"))
    fr, k = worst["friction"]
    if fr > mu_tilde:
        violations.append(Violation(
            "friction", fr, f"<= {mu_tilde:.3f}", *at(k),
            f"|F_xy| / F_z reaches {fr:.2f}, the pyramid allows {mu_tilde:.2f}"))
    zo, k = worst["zmp"]
    if zo > 1e-3:
        violations.append(Violation(
            "centre of pressure", zo, "inside the support polygon", *at(k),
            f"the ZMP leaves the support polygon by {zo * 1000:.0f} mm "
            f"(peak horizontal CoM acceleration {worst['acc'][0]:.1f} m/s^2)"))
    tr, k, j, tj = worst["torque"]
    if tr > 1.0:
        violations.append(Violation(
            "joint torque", tr, "<= 1 x URDF limit", *at(k),
            f"{names[j]} needs {abs(tj):.0f} N m, limit {effort[j]:.0f} N m ({tr:.1f}x)"))
    swing = swing_alone(params, swing_planner)
    if swing is not None and swing.min_vertical_force_n < 0:
        violations.append(Violation(
            "unilateral contact (swing alone)", swing.min_vertical_force_n, ">= 0 N",
            float("nan"), "ssp",
            f"with the pelvis held still the swing alone needs a vertical ground force of "
            f"{swing.min_vertical_force_n:.0f} .. {swing.max_vertical_force_n:.0f} N; "
            f"swing-leg {swing.worst_joint} {swing.worst_joint_torque_nm:.0f} N m "
            f"(limit {swing.worst_joint_limit_nm:.0f})"))
    return FeasibilityReport(
        swing_pelvis_still=swing,
        feasible=not violations, violations=tuple(violations),
        min_vertical_force_n=worst["fz_min"][0], max_vertical_force_n=worst["fz_max"][0],
        max_friction_ratio=worst["friction"][0], max_zmp_outside_m=worst["zmp"][0],
        max_torque_ratio=tr, max_torque_joint=names[j] if tr > 0 else "",
        max_torque_nm=abs(tj), peak_com_horizontal_acc_m_s2=worst["acc"][0],
        checked_distance_m=params.distance)


def swing_alone(params: WalkParams, swing_planner: SwingPlanner | None = None
                ) -> SwingAloneReport | None:
    """Inverse dynamics of one swing with the floating base (pelvis) and the stance foot
    still; see SwingAloneReport. None when the swing foot is out of reach."""
    robot = M.load_robot_model()
    model = robot.model
    data = model.createData()
    q = M.standing_configuration(robot, params.spread, params.com_height)
    swing_side, stance_side = "right", "left"
    prefix = "r_"
    leg = np.array([M.NV_BASE + M.joint_index(robot, prefix + name)
                    for name in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch",
                                 "ankle_roll")])
    p0 = np.array([-params.step_length, -params.spread, 0.0])
    p1 = np.array([params.step_length, -params.spread, 0.0])
    planner = swing_planner or make_swing_planner(params.swing_rule)
    traj = planner.plan(SwingContext(params, p0, p1, params.t_ssp))
    fid = robot.foot_frame_id[swing_side]
    ts = np.arange(0.0, params.t_ssp + 1e-12, SAMPLE_DT_S)
    qs = []
    for t in ts:
        target = pin.SE3(np.eye(3), traj.evaluate(t).position)
        for _ in range(IK_ITERATIONS):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            e = pin.log6(data.oMf[fid].actInv(target)).vector
            if e @ e < IK_TOLERANCE:
                break
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, leg]
            dq = np.zeros(model.nv)
            dq[leg] = np.linalg.solve(J.T @ J + IK_DAMPING * np.eye(len(leg)), J.T @ e)
            q = pin.integrate(model, q, dq)
        if e @ e > IK_REACH_TOLERANCE:
            return None
        qs.append(q.copy())
    fz, peak = [], np.zeros(robot.na)
    effort = robot.effort_limit_nm
    stance = robot.foot_frame_id[stance_side]
    for k in range(1, len(qs) - 1):
        d01 = pin.difference(model, qs[k - 1], qs[k])
        d12 = pin.difference(model, qs[k], qs[k + 1])
        v = (d01 + d12) / (2 * SAMPLE_DT_S)
        a = (d12 - d01) / SAMPLE_DT_S**2
        tau = pin.rnea(model, data, qs[k], v, a)
        pin.computeJointJacobians(model, data, qs[k])
        pin.updateFramePlacements(model, data)
        Jc = pin.getFrameJacobian(model, data, stance, pin.LOCAL_WORLD_ALIGNED)
        w = np.linalg.solve(Jc[:, :M.NV_BASE].T, tau[:M.NV_BASE])
        fz.append(w[2])
        np.maximum(peak, np.abs(tau[M.NV_BASE:] - Jc[:, M.NV_BASE:].T @ w), out=peak)
    names = [model.names[i] for i in range(2, model.njoints)]
    # The worst joint of the swing leg (the stance leg also carries the static load of a
    # CoM held between the feet, which is not the swing's doing).
    swing_joints = leg - M.NV_BASE
    j = int(swing_joints[np.argmax(peak[swing_joints] / effort[swing_joints])])
    return SwingAloneReport(float(min(fz)), float(max(fz)), names[j], float(peak[j]),
                            float(effort[j]), dict(zip(names, peak.tolist(), strict=True)))


def _distance_outside_box(point: np.ndarray, corners: np.ndarray) -> float:
    """Distance of a 2D `point` outside the convex hull of `corners`; 0 inside."""
    if not np.isfinite(point).all():
        return np.inf
    hull = convex_hull(corners)
    edges = np.roll(hull, -1, axis=0) - hull
    # Outward normals of a counter-clockwise hull.
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    if np.all(np.einsum("ij,ij->i", normals, point - hull) <= 0):
        return 0.0
    s = np.clip(np.einsum("ij,ij->i", point - hull, edges) / np.einsum("ij,ij->i", edges, edges),
                0.0, 1.0)
    closest = hull + s[:, None] * edges
    return float(np.min(np.linalg.norm(point - closest, axis=1)))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (monotone chain) of 2D points."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    upper: list[tuple[float, ...]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])

"""Acceleration-level tasks of the whole-body QP: the walker's own (WalkingTasks) and a
student's (Task).

A task of point or frame p with Jacobian J contributes w || J dv - (a_des - J_dot v) ||^2,
where a_des = a_ff + Kp e + Kd (v_des - v) (feed-forward plus PD), e the position error
(t_d - t for translation, log3(R_d R^T) for orientation, both in world axes) and
Kd = 2 sqrt(Kp) (critically damped). In the QP's variable x = [dv, ...] the task is the
pair (W = [J 0], t = a_des - J_dot v).

The walker's tasks are computed in one place, `walking.kernels.walking_task_rows` (compiled:
at 1 kHz a per-task numpy version spent its time in call overhead), filled into one
preallocated stack by WalkingTasks. tests/test_tasks.py checks each block against finite
differences of the robot's kinematics: moving with the dv that meets a block's rows, its
point or frame accelerates as a_des says.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from walking.errors import TaskError
from walking.fsm import Phase
from walking.jit import compiled
from walking.kinematics import Kinematics, walking_frame_ids
from walking.model import NQ_BASE, NV_BASE
from walking.params import WalkParams
from walking.references import Reference


def critically_damped_kd(kp: float) -> float:
    """Kd = 2 sqrt(Kp): the damping of a critically damped unit-mass PD."""
    return 2.0 * math.sqrt(max(kp, 0.0))


@functools.lru_cache(maxsize=4)
def _joint_selection(na: int, nv: int) -> np.ndarray:
    """[0 I]: the actuated joints' rows of dv (read-only, shared)."""
    J = np.zeros((na, nv))
    J[:, NV_BASE:] = np.eye(na)
    J.flags.writeable = False
    return J


@dataclass(frozen=True)
class TaskStack:
    """Tasks stacked row by row: sum over rows of weight_row (jacobian_row dv - target_row)^2.

    This is what the QP consumes; `stack_terms` builds one from TaskTerms and
    `WalkingTasks` fills one in place every tick.
    """

    jacobian: np.ndarray  # (m, nv)
    target: np.ndarray  # (m,)
    sqrt_weight: np.ndarray  # (m,) square roots of the row weights


# WalkingTasks' tasks in the order of their rows and of the walker's weights.
TASK_NAMES = ("com", "left_foot", "right_foot", "chest", "pelvis", "posture")


# Task weights in TASK_NAMES' order.
PhaseWeights = tuple[float, float, float, float, float, float]


def phase_weights(params: WalkParams, phase: Phase) -> PhaseWeights:
    """The task weights in `phase`, in TASK_NAMES' order: the CoM's and each foot's of the
    phase (stand, double support, or a swing: the swing foot's and the stance foot's),
    then the chest's, the pelvis' and the posture's."""
    p = params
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


def task_gains(params: WalkParams) -> tuple[float, float, float, float]:
    """Task stiffnesses: CoM, feet, orientations, posture [1/s^2] (each task's Kd is
    critically damped: critically_damped_kd)."""
    p = params
    return p.kp_com, p.kp_foot, p.kp_orientation, p.kp_posture


class WalkingTasks:
    """The walker's tasks in one preallocated stack, refilled in place every tick.

    Rows (walking.kernels.walking_task_rows, the module docstring's expression): CoM (3,
    its position), left and right foot pose (6 each: position, then orientation), chest
    and pelvis orientation (3 each), posture (na: ddq_a = Kp (q_ref - q) - Kd dq, a
    reference posture held loosely).
    """

    def __init__(self, kin: Kinematics) -> None:
        """`kin` must track (in this order) the left foot, right foot, chest and pelvis
        frames: Kinematics' default."""
        robot = kin.robot
        if kin.tracked_frame_ids[:4] != walking_frame_ids(robot):
            raise ValueError("WalkingTasks needs Kinematics tracking the feet, chest and "
                             "pelvis first")
        self.kin = kin
        m = 21 + robot.na
        self.jacobian = np.zeros((m, robot.nv))
        self.jacobian[21:] = _joint_selection(robot.na, robot.nv)
        self.target = np.zeros(m)
        self.error = np.zeros(m)
        self._gains: tuple[float, ...] = ()
        self._kp = np.zeros(m)
        self._kd = np.zeros(m)
        self._weights: tuple[float, ...] = ()
        self._sqrt_w = np.zeros(m)
        self.stack = TaskStack(self.jacobian, self.target, self._sqrt_w)

    def _set_gains(self, kp_com: float, kp_foot: float, kp_orientation: float,
                   kp_posture: float) -> None:
        gains = (kp_com, kp_foot, kp_orientation, kp_posture)
        if gains == self._gains:
            return
        for sl, kp in zip(self._blocks(), (kp_com, kp_foot, kp_foot, kp_orientation,
                                           kp_orientation, kp_posture), strict=True):
            self._kp[sl] = kp
            self._kd[sl] = critically_damped_kd(kp)
        self._gains = gains

    def _set_weights(self, weights: tuple[float, ...]) -> None:
        if weights == self._weights:
            return
        for sl, w in zip(self._blocks(), weights, strict=True):
            self._sqrt_w[sl] = np.sqrt(w)
        self._weights = weights

    def _blocks(self) -> tuple[slice, ...]:
        return (slice(0, 3), slice(3, 9), slice(9, 15), slice(15, 18), slice(18, 21),
                slice(21, None))

    @property
    def blocks(self) -> dict[str, slice]:
        """The rows of each task, by name (in the order of the weights)."""
        return dict(zip(TASK_NAMES, self._blocks(), strict=True))

    def update(self, com_ref: Reference, foot_refs: dict[str, Reference],
               rotations_desired: np.ndarray, q_reference: np.ndarray,
               gains: tuple[float, float, float, float],
               weights: PhaseWeights,
               angular_references: np.ndarray) -> TaskStack:
        """Fill the stack at the state in `kin` (updated this tick).

        Args:
            rotations_desired: (4, 3, 3), of the left foot, right foot, chest and pelvis;
                angular_references (4, 2, 3): their angular velocity and acceleration.
            gains: kp of CoM, feet, orientations, posture [1/s^2].
            weights: CoM, left foot, right foot, chest, pelvis, posture.
        """
        left, right = foot_refs["left"], foot_refs["right"]
        references = np.array((com_ref.position, com_ref.velocity, com_ref.acceleration,
                               left.position, left.velocity, left.acceleration,
                               right.position, right.velocity, right.acceleration))
        return self.update_rows(references, rotations_desired, q_reference, gains, weights,
                                angular_references)

    def update_rows(self, references: np.ndarray, rotations_desired: np.ndarray,
                    q_reference: np.ndarray, gains: tuple[float, float, float, float],
                    weights: PhaseWeights,
                    angular_references: np.ndarray) -> TaskStack:
        """`update` with the references as rows (9, 3): position, velocity and
        acceleration of the CoM, the left foot and the right foot (the walker's form);
        `angular_references` (4, 2, 3): the desired angular velocity and acceleration of
        the feet, chest and pelvis (turning)."""
        kin = self.kin
        self._set_gains(*gains)
        self._set_weights(weights)
        walking_task_rows(
            kin.J_com, kin.com, kin.com_drift, kin.frame_jacobians, kin.frame_placements,
            kin.frame_drifts, rotations_desired, angular_references, references,
            q_reference[NQ_BASE:],
            kin.q[NQ_BASE:], kin.v, self._kp, self._kd, self.jacobian, self.error,
            self.target)
        return self.stack


# --------------------------------------------------------------------------- your own tasks
class TaskRows(NamedTuple):
    """A task's rows at one state: the QP adds weight * ||jacobian dv - acceleration||^2."""

    jacobian: np.ndarray  # (m, nv): J, rows of the velocity the task controls
    acceleration: np.ndarray  # (m,): what J dv should be, a_des - J_dot v
    weight: float


class Task:
    """A task of your own, added to the walker's QP beside its own tasks:
    ``Walker(params, extra_tasks=[MyTask(...)])``.

    Subclass it and define `rows(kin)`: given the kinematics at DART's state this tick
    (`kin.q`, `kin.v`, `kin.position(frame_id)`, `kin.jacobian(frame_id)`, ...), return
    TaskRows. `name` names the task in errors and in the app's QP panel.
    """

    name = "task"

    def rows(self, kin: Kinematics) -> TaskRows:
        raise NotImplementedError(f"{type(self).__name__}.rows(kin) must return TaskRows")


def checked_rows(task: Task, kin: Kinematics) -> TaskRows:
    """`task.rows(kin)`, or a TaskError in one line saying what is wrong with them."""
    rows = task.rows(kin)
    name = getattr(task, "name", type(task).__name__)
    if not isinstance(rows, tuple) or len(rows) != 3:
        raise TaskError(f"task {name!r}: rows(kin) returned {type(rows).__name__}, expected "
                        "TaskRows(jacobian, acceleration, weight)")
    jacobian = np.asarray(rows[0], dtype=float)
    acceleration = np.asarray(rows[1], dtype=float).reshape(-1)
    weight = rows[2]
    nv = kin.robot.nv
    if jacobian.ndim != 2 or jacobian.shape[1] != nv or jacobian.shape[0] == 0:
        raise TaskError(f"task {name!r}: jacobian has shape {jacobian.shape}, expected "
                        f"(m, {nv}) with m >= 1 (one column per velocity: 6 base, then the "
                        "joints)")
    if acceleration.shape[0] != jacobian.shape[0]:
        raise TaskError(f"task {name!r}: acceleration has {acceleration.shape[0]} rows, "
                        f"the jacobian {jacobian.shape[0]}")
    if isinstance(weight, bool) or not isinstance(weight, (int, float, np.floating)) \
            or not np.isfinite(weight) or weight < 0:
        raise TaskError(f"task {name!r}: weight {weight!r} must be a finite number >= 0")
    if not (np.isfinite(jacobian).all() and np.isfinite(acceleration).all()):
        raise TaskError(f"task {name!r}: NaN or inf in its jacobian or acceleration")
    return TaskRows(jacobian, acceleration, float(weight))


def stack_with_tasks(stack: TaskStack, rows: list[TaskRows]) -> TaskStack:
    """`stack` with the rows of further tasks below it (a new stack)."""
    if not rows:
        return stack
    return TaskStack(
        np.vstack([stack.jacobian, *(r.jacobian for r in rows)]),
        np.concatenate([stack.target, *(r.acceleration for r in rows)]),
        np.concatenate([stack.sqrt_weight,
                        *(np.full(len(r.acceleration), np.sqrt(r.weight)) for r in rows)]))


# ---------------------------------------------------------------------------- compiled
# Below this rotation angle [rad] log3 uses the series of theta / (2 sin theta).
_LOG3_SMALL_RAD = 1e-4
# Above pi minus this [rad] the axis comes from the symmetric part of R (sin theta ~ 0).
_LOG3_NEAR_PI_RAD = 1e-3


@compiled
def log3(R: np.ndarray) -> np.ndarray:
    """The rotation vector theta * axis of a rotation matrix, theta in [0, pi]
    (pinocchio.log3's result, computed in a kernel)."""
    out = np.empty(3)
    cos_theta = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    theta = np.arccos(cos_theta)
    vx, vy, vz = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]  # 2 sin(theta) axis
    if theta < _LOG3_SMALL_RAD:
        k = 0.5 * (1.0 + theta * theta / 6.0)
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
        return out
    if theta < np.pi - _LOG3_NEAR_PI_RAD:
        k = theta / (2.0 * np.sin(theta))
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
        return out
    # Near pi: R = cos I + (1 - cos) a a^T + sin [a]x; the largest a_i from the diagonal,
    # the others from the symmetric off-diagonal terms, the sign from the skew part.
    one_minus = 1.0 - cos_theta
    i = 0
    for j in range(1, 3):
        if R[j, j] > R[i, i]:
            i = j
    axis = np.empty(3)
    axis[i] = np.sqrt(max(0.0, (R[i, i] - cos_theta) / one_minus))
    for j in range(3):
        if j != i:
            axis[j] = (R[i, j] + R[j, i]) / (2.0 * one_minus * axis[i])
    if axis[0] * vx + axis[1] * vy + axis[2] * vz < 0.0:
        axis = -axis
    axis /= np.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    return theta * axis


@compiled
def walking_task_rows(J_com, com, com_drift, frame_jacobians, frame_placements,
                      frame_drifts, rotations_desired, angular_references, references,
                      q_reference_a, q_a, v, kp, kd, J_out, error_out, target_out) -> None:
    """Fill the rows of walking.tasks.WalkingTasks in place.

    Rows: CoM (3), left foot pose (6), right foot pose (6), chest orientation (3), pelvis
    orientation (3), posture (na, whose Jacobian rows J_out already holds). Per row,
    target = (kp e + a_ff + kd (v_ref - J v)) - drift, the expression of
    walking.tasks.desired_acceleration.

    Args:
        frame_jacobians (4, 6, nv), frame_placements (4, 4, 4), frame_drifts (4, 6),
            rotations_desired (4, 3, 3), angular_references (4, 2, 3) (desired angular
            velocity and acceleration, world axes): of the left foot, right foot, chest
            and pelvis.
        references: (9, 3), position, velocity and acceleration of the CoM, the left
            foot and the right foot, in that order.
    """
    ref_velocity = np.zeros(J_out.shape[0])
    feedforward = np.zeros(J_out.shape[0])
    drift = np.zeros(J_out.shape[0])
    e = error_out
    J_out[0:3] = J_com
    for i in range(3):
        e[i] = references[0, i] - com[i]
        ref_velocity[i] = references[1, i]
        feedforward[i] = references[2, i]
        drift[i] = com_drift[i]
    for foot in range(2):
        r0 = 3 + 6 * foot
        J_out[r0:r0 + 6] = frame_jacobians[foot]
        ref = 3 + 3 * foot  # this foot's position, velocity, acceleration references
        for i in range(3):
            e[r0 + i] = references[ref, i] - frame_placements[foot, i, 3]
            ref_velocity[r0 + i] = references[ref + 1, i]
            feedforward[r0 + i] = references[ref + 2, i]
        e[r0 + 3:r0 + 6] = log3(_times_transpose(rotations_desired[foot],
                                                 frame_placements[foot, :3, :3]))
        for i in range(3):
            ref_velocity[r0 + 3 + i] = angular_references[foot, 0, i]
            feedforward[r0 + 3 + i] = angular_references[foot, 1, i]
        drift[r0:r0 + 6] = frame_drifts[foot]
    for k in range(2):  # chest, pelvis: orientation only
        r0 = 15 + 3 * k
        J_out[r0:r0 + 3] = frame_jacobians[2 + k, 3:]
        e[r0:r0 + 3] = log3(_times_transpose(rotations_desired[2 + k],
                                             frame_placements[2 + k, :3, :3]))
        for i in range(3):
            ref_velocity[r0 + i] = angular_references[2 + k, 0, i]
            feedforward[r0 + i] = angular_references[2 + k, 1, i]
        drift[r0:r0 + 3] = frame_drifts[2 + k, 3:]
    na = q_a.shape[0]
    for i in range(na):
        e[21 + i] = q_reference_a[i] - q_a[i]
    velocity = J_out @ v
    for i in range(J_out.shape[0]):
        t = kp[i] * e[i] + feedforward[i]
        t += kd[i] * (ref_velocity[i] - velocity[i])
        target_out[i] = t - drift[i]


@compiled
def _times_transpose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A B^T for 3 x 3 matrices."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]
    return out

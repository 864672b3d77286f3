"""Acceleration-level tasks of the whole-body QP.

A task of point or frame p with Jacobian J contributes w || J dv - (a_des - J_dot v) ||^2,
where a_des = a_ff + Kp e + Kd (v_des - v) (feed-forward plus PD), e the position error
(t_d - t for translation, log3(R_d R^T) for orientation, both in world axes) and
Kd = 2 sqrt(Kp) (critically damped). In the QP's variable x = [dv, ...] the task is the
pair (W = [J 0], t = a_des - J_dot v).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from walking.kinematics import Kinematics
from walking.model import NQ_BASE, NV_BASE
from walking.trajectories import Reference


def critically_damped_kd(kp: float) -> float:
    """Kd = 2 sqrt(Kp): the damping of a critically damped unit-mass PD."""
    return 2.0 * math.sqrt(max(kp, 0.0))


@dataclass(frozen=True)
class TaskTerm:
    """One weighted least-squares term on dv: weight * || jacobian dv - target ||^2."""

    name: str
    jacobian: np.ndarray  # (m, nv)
    target: np.ndarray  # (m,)
    weight: float
    error: np.ndarray  # (m,) position/orientation error, for logs and tests

    @property
    def inactive(self) -> bool:
        return self.weight <= 0.0


def desired_acceleration(error: np.ndarray, velocity: np.ndarray, reference_velocity: np.ndarray,
                         feedforward: np.ndarray, kp: float) -> np.ndarray:
    return feedforward + kp * error + critically_damped_kd(kp) * (reference_velocity - velocity)


def com_task(kin: Kinematics, ref: Reference, kp: float, weight: float) -> TaskTerm:
    """CoM translation task."""
    error = ref.position - kin.com
    a_des = desired_acceleration(error, kin.com_velocity, ref.velocity, ref.acceleration, kp)
    return TaskTerm("com", kin.J_com, a_des - kin.com_drift, weight, error)


def translation_task(kin: Kinematics, frame_id: int, ref: Reference, kp: float, weight: float,
                     name: str) -> TaskTerm:
    """Translation of a frame's origin."""
    error = ref.position - kin.position(frame_id)
    v = kin.velocity(frame_id)[:3]
    a_des = desired_acceleration(error, v, ref.velocity, ref.acceleration, kp)
    return TaskTerm(name, kin.jacobian(frame_id)[:3], a_des - kin.drift(frame_id)[:3], weight,
                    error)


def orientation_error(rotation_desired: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """log3(R_d R^T): the world-axes rotation vector that takes R to R_d."""
    return pin.log3(rotation_desired @ rotation.T)


def orientation_task(kin: Kinematics, frame_id: int, rotation_desired: np.ndarray, kp: float,
                     weight: float, name: str) -> TaskTerm:
    """Orientation of a frame toward a constant rotation (zero desired angular velocity)."""
    error = orientation_error(rotation_desired, kin.rotation(frame_id))
    omega = kin.velocity(frame_id)[3:]
    zero = np.zeros(3)
    a_des = desired_acceleration(error, omega, zero, zero, kp)
    return TaskTerm(name, kin.jacobian(frame_id)[3:], a_des - kin.drift(frame_id)[3:], weight,
                    error)


def pose_task(kin: Kinematics, frame_id: int, ref: Reference, rotation_desired: np.ndarray,
              kp: float, weight: float, name: str) -> TaskTerm:
    """Translation and orientation of a frame (a foot): 6 rows (linear, angular)."""
    error = np.concatenate([ref.position - kin.position(frame_id),
                            orientation_error(rotation_desired, kin.rotation(frame_id))])
    ref_velocity = np.concatenate([ref.velocity, np.zeros(3)])
    feedforward = np.concatenate([ref.acceleration, np.zeros(3)])
    a_des = desired_acceleration(error, kin.velocity(frame_id), ref_velocity, feedforward, kp)
    return TaskTerm(name, kin.jacobian(frame_id), a_des - kin.drift(frame_id), weight, error)


def posture_task(kin: Kinematics, q_reference: np.ndarray, kp: float, weight: float) -> TaskTerm:
    """Actuated joints toward a reference posture: ddq_a = Kp (q_ref - q) - Kd dq_a."""
    error = q_reference[NQ_BASE:] - kin.q[NQ_BASE:]
    a_des = kp * error - critically_damped_kd(kp) * kin.v[NV_BASE:]
    return TaskTerm("posture", _joint_selection(kin.robot.na, kin.robot.nv), a_des, weight, error)


@functools.lru_cache(maxsize=4)
def _joint_selection(na: int, nv: int) -> np.ndarray:
    """[0 I]: the actuated joints' rows of dv (read-only, shared)."""
    J = np.zeros((na, nv))
    J[:, NV_BASE:] = np.eye(na)
    J.flags.writeable = False
    return J

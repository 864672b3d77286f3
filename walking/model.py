"""The iCub model, loaded into Pinocchio (for control) and DART (for physics), and the
state conversion between the two.

State conventions (measured; see the project's facts note):

- Pinocchio free-flyer: ``q = [p, quat(x, y, z, w), joints]``, ``v = [v_lin, omega]`` in
  the LOCAL (base) frame.
- DART FreeJoint: positions ``[log3(R), p]``, velocities ``[omega, v_origin]`` both in
  WORLD-aligned axes.
- Joint DOFs map one to one (DART dof ``6+i`` is Pinocchio ``v[6+i]`` and ``q[7+i]``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from walking.errors import ModelError

SIDES = ("left", "right")
SOLE_FRAME = {"left": "l_sole", "right": "r_sole"}
# A frame added at the centre of each foot's support rectangle (sole plane): the point the
# foot tasks track and footsteps name.
FOOT_CENTRE_FRAME = {"left": "l_foot_centre", "right": "r_foot_centre"}
CHEST_FRAME = "chest"
PELVIS_FRAME = "root_link"

# Foot collision box in the sole frame (measured from the foot meshes): x in
# [-0.0293, 0.1272], y in [-0.030, 0.031], bottom at z = 0.
FOOT_X_MIN_M = -0.0293
FOOT_X_MAX_M = 0.1272
FOOT_Y_MIN_M = -0.030
FOOT_Y_MAX_M = 0.031
FOOT_BOX_HEIGHT_M = 0.02
# Half the box's length and width [m] (walking.footsteps keeps its own copy of the width
# to stay free of Pinocchio; tests/test_footsteps.py checks that they agree).
FOOT_HALF_LENGTH_M = (FOOT_X_MAX_M - FOOT_X_MIN_M) / 2
FOOT_HALF_WIDTH_M = (FOOT_Y_MAX_M - FOOT_Y_MIN_M) / 2

NQ_BASE = 7
NV_BASE = 6


def foot_box_center_in_sole() -> np.ndarray:
    """Centre of the foot's support rectangle in the sole frame (z = 0)."""
    return np.array([(FOOT_X_MIN_M + FOOT_X_MAX_M) / 2, (FOOT_Y_MIN_M + FOOT_Y_MAX_M) / 2, 0.0])


def foot_corners_in_centre_frame() -> np.ndarray:
    """The 4 contact points of a foot in its FOOT_CENTRE_FRAME, 4x3."""
    return foot_corners_in_sole() - foot_box_center_in_sole()


def foot_corners_in_sole() -> np.ndarray:
    """The 4 contact points of a foot (sole-frame corners of the support rectangle), 4x3."""
    return np.array([
        [FOOT_X_MIN_M, FOOT_Y_MIN_M, 0.0],
        [FOOT_X_MAX_M, FOOT_Y_MIN_M, 0.0],
        [FOOT_X_MAX_M, FOOT_Y_MAX_M, 0.0],
        [FOOT_X_MIN_M, FOOT_Y_MAX_M, 0.0],
    ])


def share_dir() -> Path:
    """example-robot-data's share folder (it ships URDFs and meshes, no Python loader)."""
    import cmeel  # installed with example-robot-data

    path = Path(cmeel.__file__).parent.parent / "cmeel.prefix" / "share" / "example-robot-data"
    if not path.is_dir():
        import sysconfig

        path = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data"
    if not path.is_dir():
        raise ModelError(f"example-robot-data share folder not found at {path}; "
                         "install the example-robot-data package")
    return path


def urdf_path() -> Path:
    path = share_dir() / "robots" / "icub_description" / "robots" / "icub_reduced.urdf"
    if not path.is_file():
        raise ModelError(f"iCub URDF not found at {path}")
    return path


@dataclass(frozen=True)
class RobotModel:
    """Pinocchio model of iCub with the frame ids the controller uses."""

    model: pin.Model
    sole_frame_id: dict[str, int]
    foot_frame_id: dict[str, int]  # FOOT_CENTRE_FRAME ids
    chest_frame_id: int
    pelvis_frame_id: int
    effort_limit_nm: np.ndarray  # (nv - 6,) URDF effort limits of the actuated joints
    lower_position_rad: np.ndarray  # (nv - 6,) URDF position ranges of the actuated joints
    upper_position_rad: np.ndarray
    velocity_limit_rad_s: np.ndarray  # (nv - 6,) URDF velocity limits
    damping_nms_rad: np.ndarray  # (nv - 6,) URDF viscous damping of the actuated joints

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The actuated joints' URDF names, in the order of q[7:] and v[6:]."""
        return tuple(self.model.names[i] for i in range(2, self.model.njoints))

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def na(self) -> int:
        return self.model.nv - NV_BASE

    @property
    def mass_kg(self) -> float:
        return float(sum(inertia.mass for inertia in self.model.inertias))


@functools.lru_cache(maxsize=1)
def load_robot_model() -> RobotModel:
    """Load the iCub reduced URDF into Pinocchio with a free-flyer root joint.

    The kinematic and inertial model only: the geometry models would load every mesh
    (about 40 MB) and the backend uses none (the app's renderer loads its own).
    """
    model = pin.buildModelFromUrdf(str(urdf_path()), pin.JointModelFreeFlyer())
    for name in (*SOLE_FRAME.values(), CHEST_FRAME, PELVIS_FRAME):
        if not model.existFrame(name):
            raise ModelError(f"frame {name!r} missing from {urdf_path()}")
    for side in SIDES:
        sole = model.frames[model.getFrameId(SOLE_FRAME[side])]
        placement = sole.placement * pin.SE3(np.eye(3), foot_box_center_in_sole())
        model.addFrame(pin.Frame(FOOT_CENTRE_FRAME[side], sole.parentJoint,
                                 model.getFrameId(SOLE_FRAME[side]), placement,
                                 pin.FrameType.OP_FRAME))
    return RobotModel(
        model=model,
        sole_frame_id={side: model.getFrameId(SOLE_FRAME[side]) for side in SIDES},
        foot_frame_id={side: model.getFrameId(FOOT_CENTRE_FRAME[side]) for side in SIDES},
        chest_frame_id=model.getFrameId(CHEST_FRAME),
        pelvis_frame_id=model.getFrameId(PELVIS_FRAME),
        effort_limit_nm=np.array(model.effortLimit[NV_BASE:], dtype=float),
        lower_position_rad=np.array(model.lowerPositionLimit[NQ_BASE:], dtype=float),
        upper_position_rad=np.array(model.upperPositionLimit[NQ_BASE:], dtype=float),
        velocity_limit_rad_s=np.array(model.velocityLimit[NV_BASE:], dtype=float),
        damping_nms_rad=np.array(model.damping[NV_BASE:], dtype=float),
    )


def joint_index(robot: RobotModel, joint_name: str) -> int:
    """Index of an actuated joint in the actuated vector (0 .. na-1)."""
    if not robot.model.existJointName(joint_name):
        names = [robot.model.names[i] for i in range(2, robot.model.njoints)]
        raise ModelError(f"joint {joint_name!r} does not exist. Available: {names}")
    jid = robot.model.getJointId(joint_name)
    return robot.model.joints[jid].idx_v - NV_BASE


# ---------------------------------------------------------------------------
# State conversion. R is the base rotation (world <- base).


def q_pin_to_dart(q_pin: np.ndarray) -> np.ndarray:
    quat = pin.Quaternion(q_pin[6], q_pin[3], q_pin[4], q_pin[5])  # (w, x, y, z)
    quat.normalize()
    return np.concatenate([pin.log3(quat.toRotationMatrix()), q_pin[0:3], q_pin[7:]])


def base_rotation_from_q_pin(q_pin: np.ndarray) -> np.ndarray:
    quat = pin.Quaternion(q_pin[6], q_pin[3], q_pin[4], q_pin[5])
    quat.normalize()
    return quat.toRotationMatrix()


def v_pin_to_dart(v_pin: np.ndarray, rotation_base_to_world: np.ndarray) -> np.ndarray:
    R = rotation_base_to_world
    return np.concatenate([R @ v_pin[3:6], R @ v_pin[0:3], v_pin[6:]])


# ---------------------------------------------------------------------------
# The initial standing configuration.

# Arm pose for walking (rad): elbows bent so the forearms stay clear of the thighs.
ARM_POSE_RAD = {
    "shoulder_pitch": -0.3,
    "shoulder_roll": 0.4,
    "shoulder_yaw": 0.0,
    "elbow": 0.6,
}
# A bent-knee seed keeps the IK out of knee hyperextension (knee flexion is negative).
IK_SEED_RAD = {"hip_pitch": 0.3, "knee": -0.6, "ankle_pitch": -0.3}
# The robot faces -x in the URDF's root frame; yaw pi makes forward +x.
INITIAL_BASE_YAW_RAD = np.pi


def standing_configuration(robot: RobotModel, spread_m: float, com_height_m: float,
                           iterations: int = 200, tol: float = 1e-10) -> np.ndarray:
    """Pinocchio q with both feet flat on z = 0, their support-rectangle centres at
    (0, +-spread, 0), the pelvis upright and facing +x, and the CoM at (0, 0, com_height).

    Damped least squares on the stacked 6D sole errors, 3D CoM error and pelvis
    orientation error.
    """
    model = robot.model
    data = model.createData()
    q = pin.neutral(model)
    q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0, 0, INITIAL_BASE_YAW_RAD)).coeffs()
    # iCub's left and right joints are mirrored: the same values give a symmetric pose.
    for prefix in ("l_", "r_"):
        for name, value in {**IK_SEED_RAD, **ARM_POSE_RAD}.items():
            q[7 + joint_index(robot, prefix + name)] = value
    q[2] = com_height_m + 0.12

    foot_targets = {
        "left": pin.SE3(np.eye(3), np.array([0.0, spread_m, 0.0])),
        "right": pin.SE3(np.eye(3), np.array([0.0, -spread_m, 0.0])),
    }
    com_target = np.array([0.0, 0.0, com_height_m])
    R_pelvis_target = pin.utils.rpyToMatrix(0, 0, INITIAL_BASE_YAW_RAD)
    # Only legs and base move in the IK; arms and torso keep their pose.
    free = np.zeros(model.nv, dtype=bool)
    free[:6] = True
    for prefix in ("l_", "r_"):
        for name in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll"):
            free[NV_BASE + joint_index(robot, prefix + name)] = True
    for _ in range(iterations):
        pin.forwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        errors, jacobians = [], []
        for side in SIDES:
            fid = robot.foot_frame_id[side]
            err = pin.log6(data.oMf[fid].actInv(foot_targets[side])).vector
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
            errors.append(err)
            jacobians.append(J)
        com = pin.centerOfMass(model, data, q)
        J_com = pin.jacobianCenterOfMass(model, data, q)
        errors.append(com_target - com)
        jacobians.append(J_com)
        R_pelvis = data.oMf[robot.pelvis_frame_id].rotation
        errors.append(pin.log3(R_pelvis.T @ R_pelvis_target))
        jacobians.append(pin.getFrameJacobian(model, data, robot.pelvis_frame_id, pin.LOCAL)[3:])
        e = np.concatenate(errors)
        if e @ e < tol:
            break
        J = np.vstack(jacobians)[:, free]
        dq_free = np.linalg.solve(J.T @ J + 1e-8 * np.eye(J.shape[1]), J.T @ e)
        dq = np.zeros(model.nv)
        dq[free] = dq_free
        q = pin.integrate(model, q, dq)
    else:
        raise ModelError(f"standing IK did not converge (spread {spread_m} m, CoM height "
                         f"{com_height_m} m): residual {np.sqrt(e @ e):.2e}")
    return q

"""Everything the controller needs from Pinocchio at one state, computed once per tick.

All frame quantities are LOCAL_WORLD_ALIGNED: the velocity of the frame's origin and its
angular velocity, both in world axes. Drift terms are the accelerations at dv = 0
(J_dot v, "classical" for the linear part): the tracked frames' from data.J and data.dJ,
the CoM's and any other frame's from data.a, all three filled by computeAllTerms.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from walking import kernels
from walking.model import RobotModel

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def walking_frame_ids(robot: RobotModel) -> tuple[int, int, int, int]:
    """The walking tasks' frames, in the order Kinematics tracks them by default: left
    foot, right foot, chest, pelvis."""
    return (robot.foot_frame_id["left"], robot.foot_frame_id["right"], robot.chest_frame_id,
            robot.pelvis_frame_id)


class Kinematics:
    """Mass matrix, nonlinear terms, CoM and frame quantities at (q, v).

    The arrays (M, h, J_com, com, ...) are views of Pinocchio's data, valid until the
    next `update`: copy what must outlive the tick.
    """

    def __init__(self, robot: RobotModel, tracked_frame_ids: tuple[int, ...] | None = None
                 ) -> None:
        """Args:
            tracked_frame_ids: frames whose placement, Jacobian and drift every update
                computes at once (kernels.frame_jacobians_and_drifts); by default
                `walking_frame_ids`, the frames of the walking tasks.
                Other frames are computed on request.
        """
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        if tracked_frame_ids is None:
            tracked_frame_ids = walking_frame_ids(robot)
        self.tracked_frame_ids = tracked_frame_ids
        self._tracked_index = {fid: i for i, fid in enumerate(tracked_frame_ids)}
        # frame ids -> views of the tracked arrays holding them (Jacobians, rotations), or
        # None when they are not tracked side by side
        self._tracked_runs: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray] | None] = {}
        n_tracked, nv = len(tracked_frame_ids), robot.nv
        self._supports = np.zeros((n_tracked, nv))
        for i, fid in enumerate(tracked_frame_ids):
            for j in self.model.supports[self.model.frames[fid].parentJoint]:
                joint = self.model.joints[j]
                if joint.nv > 0:  # the universe has none
                    self._supports[i, joint.idx_v:joint.idx_v + joint.nv] = 1.0
        # Tracked frames, refilled by every update: world placements (F, 4, 4),
        # Jacobians (F, 6, nv) and drifts (F, 6).
        self.frame_placements = np.zeros((n_tracked, 4, 4))
        self.frame_jacobians = np.zeros((n_tracked, 6, nv))
        self.frame_drifts = np.zeros((n_tracked, 6))
        self.q = pin.neutral(robot.model)
        self.v = np.zeros(robot.nv)
        # Views of Pinocchio's data (its memory stays put; every update refills it).
        data = self.data
        self.M = data.M
        self.h = data.nle
        self.J_com = data.Jcom
        self.com = data.com[0]
        self.com_velocity = data.vcom[0]
        self.com_drift = data.acom[0]
        # The tracked frames' rows of frame_placements by frame id (views, refilled in
        # place); the placements of other frames are added on request.
        self._tracked_placements = {fid: self.frame_placements[i]
                                    for i, fid in enumerate(tracked_frame_ids)}
        self._placements: dict[int, np.ndarray] = dict(self._tracked_placements)
        self._jacobians: dict[int, np.ndarray] = {}
        self._velocities: dict[int, np.ndarray] = {}
        self._drifts: dict[int, np.ndarray] = {}

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        model, data = self.model, self.data
        self.q, self.v = q, v
        pin.computeAllTerms(model, data, q, v)
        kernels.symmetrize_upper(self.M)  # crba fills the upper triangle only
        # computeAllTerms' forward pass leaves the body accelerations at dv = 0 in data.a;
        # the CoM's drift follows from them without another pass.
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
        if len(self._placements) > len(self._tracked_placements):
            self._placements = dict(self._tracked_placements)
        for cache in (self._jacobians, self._velocities, self._drifts):
            if cache:
                cache.clear()
        placements = self.frame_placements
        for i, fid in enumerate(self.tracked_frame_ids):
            placements[i] = pin.updateFramePlacement(model, data, fid).homogeneous
        kernels.frame_jacobians_and_drifts(data.J, data.dJ, v, placements, self._supports,
                                           self.frame_jacobians, self.frame_drifts)

    # --- frames (each quantity computed once per update) ---
    def _homogeneous(self, frame_id: int) -> np.ndarray:
        T = self._placements.get(frame_id)
        if T is None:
            # Frames are placed on request (all of them would cost more than the few used).
            T = self._placements[frame_id] = pin.updateFramePlacement(
                self.model, self.data, frame_id).homogeneous
        return T

    def position(self, frame_id: int) -> np.ndarray:
        """World position of the frame's origin (3,)."""
        return self._homogeneous(frame_id)[:3, 3]

    def rotation(self, frame_id: int) -> np.ndarray:
        """World <- frame rotation (3, 3)."""
        return self._homogeneous(frame_id)[:3, :3]

    def jacobian(self, frame_id: int) -> np.ndarray:
        """6 x nv, rows (linear, angular), LOCAL_WORLD_ALIGNED."""
        i = self._tracked_index.get(frame_id)
        if i is not None:
            return self.frame_jacobians[i]
        J = self._jacobians.get(frame_id)
        if J is None:
            J = self._jacobians[frame_id] = pin.getFrameJacobian(self.model, self.data,
                                                                 frame_id, LWA)
        return J

    def velocity(self, frame_id: int) -> np.ndarray:
        """(linear, angular) velocity, 6, LOCAL_WORLD_ALIGNED."""
        v = self._velocities.get(frame_id)
        if v is None:
            v = self._velocities[frame_id] = pin.getFrameVelocity(
                self.model, self.data, frame_id, LWA).vector
        return v

    def drift(self, frame_id: int) -> np.ndarray:
        """Classical acceleration at dv = 0: (linear, angular), 6, LOCAL_WORLD_ALIGNED."""
        i = self._tracked_index.get(frame_id)
        if i is not None:
            return self.frame_drifts[i]
        a = self._drifts.get(frame_id)
        if a is None:
            a = self._drifts[frame_id] = pin.getFrameClassicalAcceleration(
                self.model, self.data, frame_id, LWA).vector
        return a

    def frames_jacobians_and_rotations(self, frame_ids: tuple[int, ...]
                                       ) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians (k, 6, nv) and rotations (k, 3, 3) of several frames: views of the
        tracked arrays (refilled by every update) when the frames are tracked side by
        side, else new arrays."""
        if frame_ids not in self._tracked_runs:
            ids = self.tracked_frame_ids
            first = ids.index(frame_ids[0]) if frame_ids and frame_ids[0] in ids else -1
            run = first >= 0 and ids[first:first + len(frame_ids)] == frame_ids
            run_slice = slice(first, first + len(frame_ids))
            self._tracked_runs[frame_ids] = (
                (self.frame_jacobians[run_slice], self.frame_placements[run_slice, :3, :3])
                if run else None)
        views = self._tracked_runs[frame_ids]
        if views is None:
            return (np.array([self.jacobian(f) for f in frame_ids]),
                    np.array([self.rotation(f) for f in frame_ids]))
        return views

    def points_world(self, frame_id: int, points_local_m: np.ndarray) -> np.ndarray:
        T = self._homogeneous(frame_id)
        return points_local_m @ T[:3, :3].T + T[:3, 3]

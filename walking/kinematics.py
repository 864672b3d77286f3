"""Everything the controller needs from Pinocchio at one state, computed once per tick.

All frame quantities are LOCAL_WORLD_ALIGNED: the velocity of the frame's origin and its
angular velocity, both in world axes. Drift terms are the accelerations at dv = 0
(J_dot v, "classical" for the linear part): the tracked frames' from data.J and data.dJ,
the CoM's and any other frame's from data.a, all three filled by computeAllTerms.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from walking.jit import compiled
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
                computes at once (frame_jacobians_and_drifts); by default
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
        symmetrize_upper(self.M)  # crba fills the upper triangle only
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
        frame_jacobians_and_drifts(data.J, data.dJ, v, placements, self._supports,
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


# ---------------------------------------------------------------------------- compiled
@compiled
def symmetrize_upper(M: np.ndarray) -> None:
    """Copy the upper triangle of a square matrix onto its lower one, in place."""
    n = M.shape[0]
    for i in range(n):
        for j in range(i):
            M[i, j] = M[j, i]


@compiled
def frame_jacobians_and_drifts(J_world: np.ndarray, dJ_world: np.ndarray, v: np.ndarray,
                               placements: np.ndarray, supports: np.ndarray,
                               J_out: np.ndarray, drift_out: np.ndarray) -> None:
    """LOCAL_WORLD_ALIGNED Jacobians and drifts of frames, from the world-frame joint
    Jacobian and its time derivative (Pinocchio's data.J and data.dJ).

    A frame at world position p on a body whose ancestors move dofs `supports` (a 0/1
    mask): with the body's world twist V = (v_O, omega) = J v at the world origin,
    v_p = v_O + omega x p, so J_p = J_lin + J_ang x p (column by column) and, at dv = 0,
    a_p = dJ_lin v + (dJ_ang v) x p + omega x v_p; the angular rows are J_ang, dJ_ang v.

    Args:
        placements: (F, 4, 4) world placements of the frames.
        supports: (F, nv) 1 where the frame's ancestors have the dof.
        J_out: (F, 6, nv), rows (linear, angular). drift_out: (F, 6).
    """
    nv = v.shape[0]
    for f in range(placements.shape[0]):
        px, py, pz = placements[f, 0, 3], placements[f, 1, 3], placements[f, 2, 3]
        w = np.zeros(3)  # omega
        vp = np.zeros(3)
        dlin = np.zeros(3)  # dJ_lin v
        dang = np.zeros(3)  # dJ_ang v
        for c in range(nv):
            if supports[f, c] == 0.0:
                for r in range(6):
                    J_out[f, r, c] = 0.0
                continue
            ax, ay, az = J_world[3, c], J_world[4, c], J_world[5, c]
            lx = J_world[0, c] + (ay * pz - az * py)
            ly = J_world[1, c] + (az * px - ax * pz)
            lz = J_world[2, c] + (ax * py - ay * px)
            J_out[f, 0, c], J_out[f, 1, c], J_out[f, 2, c] = lx, ly, lz
            J_out[f, 3, c], J_out[f, 4, c], J_out[f, 5, c] = ax, ay, az
            vc = v[c]
            w[0] += ax * vc
            w[1] += ay * vc
            w[2] += az * vc
            vp[0] += lx * vc
            vp[1] += ly * vc
            vp[2] += lz * vc
            for r in range(3):
                dlin[r] += dJ_world[r, c] * vc
                dang[r] += dJ_world[3 + r, c] * vc
        drift_out[f, 0] = dlin[0] + (dang[1] * pz - dang[2] * py) + (w[1] * vp[2] - w[2] * vp[1])
        drift_out[f, 1] = dlin[1] + (dang[2] * px - dang[0] * pz) + (w[2] * vp[0] - w[0] * vp[2])
        drift_out[f, 2] = dlin[2] + (dang[0] * py - dang[1] * px) + (w[0] * vp[1] - w[1] * vp[0])
        drift_out[f, 3], drift_out[f, 4], drift_out[f, 5] = dang[0], dang[1], dang[2]


@compiled
def contact_jacobian(J_feet: np.ndarray, R_feet: np.ndarray, points_local_m: np.ndarray,
                     out: np.ndarray) -> None:
    """Linear Jacobians of the contact points, foot by foot, into `out` (3 k n_feet, nv).

    v_p = v_o + omega x r with r = R p_local (world axes); J_feet are the feet's
    LOCAL_WORLD_ALIGNED Jacobians (n_feet, 6, nv), rows (linear, angular).
    """
    n_feet, nv = J_feet.shape[0], J_feet.shape[2]
    k = points_local_m.shape[0]
    for f in range(n_feet):
        R = R_feet[f]
        for i in range(k):
            p = points_local_m[i]
            rx = R[0, 0] * p[0] + R[0, 1] * p[1] + R[0, 2] * p[2]
            ry = R[1, 0] * p[0] + R[1, 1] * p[1] + R[1, 2] * p[2]
            rz = R[2, 0] * p[0] + R[2, 1] * p[1] + R[2, 2] * p[2]
            row = 3 * (f * k + i)
            for c in range(nv):
                wx, wy, wz = J_feet[f, 3, c], J_feet[f, 4, c], J_feet[f, 5, c]
                out[row, c] = J_feet[f, 0, c] + (wy * rz - wz * ry)
                out[row + 1, c] = J_feet[f, 1, c] + (wz * rx - wx * rz)
                out[row + 2, c] = J_feet[f, 2, c] + (wx * ry - wy * rx)

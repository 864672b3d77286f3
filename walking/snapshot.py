"""What a renderer sees of the walk: an immutable Snapshot (numpy and dataclasses only).

Kept apart from walking.walker so that the app's server process, which only draws
snapshots, does not load the simulation (DART) or the compiled kernels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from walking.footsteps import Footstep
from walking.observe import QPView
from walking.params import WalkParams


@dataclass(frozen=True)
class Snapshot:
    """An immutable picture of the walk for renderers (the app) and tests."""

    t: float
    phase: str
    q: np.ndarray  # Pinocchio configuration, from DART
    com: np.ndarray
    com_des: np.ndarray
    footsteps: tuple[Footstep, ...]
    next_footstep_index: int  # index in footsteps of the next (or current) landing
    feet_in_contact: tuple[str, ...]
    foot_corners: dict[str, np.ndarray]  # (4, 3) world corners of each foot's sole
    contact_points: np.ndarray  # (k, 3) DART contact points
    contact_forces: np.ndarray  # (k, 3) DART contact forces
    mu_tilde: float
    com_plan: np.ndarray  # (n, 3) samples of the current CoM trajectory
    swing_plan: np.ndarray  # (n, 3) samples of the current swing trajectory (or empty)
    fell: bool
    fall_reason: str
    fault: str  # non-empty when the controller stopped the walk (QP unusable)
    finished: bool
    message: str
    steps_landed: int  # swings that ended with DART reporting touchdown
    missed_touchdowns: int  # swings that timed out in the air
    outcome: str  # Walker.outcome: "walked", "fell", "fault", "stopped", or "" while walking
    # --- the lesson (walking.observe): why it works or fails ---
    cop: np.ndarray | None  # (3,) centre of pressure of DART's contact forces (None: none)
    zmp_plan: np.ndarray  # (3,) the ZMP the CoM reference asks for, c - (c_z / g) c_ddot
    slip_ratio: np.ndarray  # (k,) |f_t| / (mu f_n) at each contact point (mu: the QP's)
    foot_des: dict[str, np.ndarray]  # (3,) desired foot-centre positions now
    feet: dict[str, np.ndarray]  # (3,) foot-centre positions (DART's state)
    force_z_n: dict[str, float]  # vertical contact force per foot, DART [N]
    qp: QPView
    joints_at_torque_limit: tuple[str, ...]  # the QP's torque within 0.1% of the limit
    joints_at_position_limit: tuple[str, ...]  # within 1 mrad of the range's end
    params: WalkParams
    # What the CoM planner predicts from the phase's start on (the LIPM "ghost" of the
    # zmp-preview planner, empty for the Hermite one): CoM positions and the ZMP reference,
    # (n, 3) each, on the same times.
    com_ghost: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    zmp_reference: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # --- balance (walking.balance): the capture point, measured (DART) and planned
    # (x, y), and the capture regions (k, 2): the 0-step one (the support polygon) and the
    # 1-step one (empty outside single support, or when no step can capture the robot).
    dcm: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    dcm_des: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    capture_zero_step: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    capture_one_step: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    step_adjusting: bool = False  # the step adjustment is moving this swing's footstep
    adjusted_steps: int = 0  # steps that landed where the step adjustment sent them

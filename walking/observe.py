"""What a class sees of the walk besides the robot: the centre of pressure DART measures,
the ZMP the plan asks for, how close each contact is to slipping (and where DART's
friction goes beyond Coulomb), and the QP's inner state. Computed from the walker's own
numbers (DART's contacts, the references, the last QP solution), in the process that runs
the walk, so a renderer only draws them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Below this total vertical force [N] there is no centre of pressure to speak of.
COP_MIN_FORCE_N = 1.0
# A joint counts as at its torque limit within this fraction of it, and at its position
# limit within AT_POSITION_LIMIT_RAD of its range's end (the page's red and orange links).
AT_TORQUE_LIMIT_FRACTION = 1e-3
AT_POSITION_LIMIT_RAD = 1e-3

# A contact whose normal force is at most this [N] carries none (DART's lambda_n is then 0
# up to rounding); friction above FRICTION_READ_N there is friction without normal force.
NO_NORMAL_FORCE_N = 1e-6
FRICTION_READ_N = 1e-6
# The layout of walking.sim.DartSim.contact_reading's row, one float each, per physics
# step (the walker logs it as it is: walking.recorder, walking.report).
CONTACT_READING_FIELDS = (
    "normal_left", "normal_right",  # sum of the normal forces on each foot [N]
    "friction_left_x", "friction_left_y", "friction_left_z",  # sum of the friction forces
    "friction_right_x", "friction_right_y", "friction_right_z",  # on each foot [N]
    # contacts with friction but no normal force: how many, the largest friction and the
    # sum of their friction magnitudes [N]
    "unloaded_friction_contacts", "unloaded_friction_max", "unloaded_friction_sum",
    # the largest |f_t| / f_n of a single contact that carries normal force
    "contact_ratio_max",
)


def centre_of_pressure(points_world_m: np.ndarray, forces_world_n: np.ndarray
                       ) -> np.ndarray | None:
    """The centre of pressure on the flat ground: the contact points weighted by their
    vertical forces, p = sum_i f_z,i p_i / sum_i f_z,i (z = 0). None without contact."""
    fz = forces_world_n[:, 2] if len(forces_world_n) else np.zeros(0)
    total = float(fz.sum())
    if total < COP_MIN_FORCE_N:
        return None
    cop = (points_world_m * fz[:, None]).sum(axis=0) / total
    cop[2] = 0.0
    return cop


def planned_zmp(com_m: np.ndarray, com_acceleration_m_s2: np.ndarray,
                gravity_m_s2: float) -> np.ndarray:
    """The ZMP a CoM motion asks for on the cart-table model (flat ground at z = 0):
    p = c - (c_z / g) c_ddot, horizontally; z = 0."""
    p = com_m - (com_m[2] / gravity_m_s2) * com_acceleration_m_s2
    return np.array([p[0], p[1], 0.0])


def slip_ratios(forces_world_n: np.ndarray, mu: float) -> np.ndarray:
    """|f_t| / (mu f_n) per contact force on horizontal ground: 1 is the edge of the
    Coulomb cone of coefficient mu, above it the force asks for more friction than mu."""
    if len(forces_world_n) == 0:
        return np.zeros(0)
    tangential = np.hypot(forces_world_n[:, 0], forces_world_n[:, 1])
    normal = np.maximum(forces_world_n[:, 2], 1e-9)
    return tangential / (mu * normal)


def joints_at_torque_limit(names: tuple[str, ...], tau_nm: np.ndarray,
                           limit_nm: np.ndarray) -> tuple[str, ...]:
    """The joints whose |torque| is within AT_TORQUE_LIMIT_FRACTION of its limit."""
    at = np.abs(tau_nm) >= limit_nm * (1.0 - AT_TORQUE_LIMIT_FRACTION)
    return tuple(names[j] for j in np.flatnonzero(at))


def joints_at_position_limit(names: tuple[str, ...], q_rad: np.ndarray,
                             lower_rad: np.ndarray, upper_rad: np.ndarray
                             ) -> tuple[str, ...]:
    """The joints within AT_POSITION_LIMIT_RAD of an end of their range (or beyond it)."""
    near = np.minimum(q_rad - lower_rad, upper_rad - q_rad)
    return tuple(names[j] for j in np.flatnonzero(near < AT_POSITION_LIMIT_RAD))


@dataclass(frozen=True)
class QPView:
    """The QP's state after the last tick, for the page."""

    status: str  # "SOLVED", "HELD" (last torques held after a failure) or "NOT_RUN"
    iterations: int
    solve_time_us: float
    controller: tuple[str, ...]  # the contact set: ("left", "right"), ("left",) or ("right",)
    residuals: dict[str, float]  # per task: weight * ||J dv - target||^2
    active: dict[str, int]  # inequality rows at a bound, by kind
    rows: dict[str, int]  # inequality rows, by kind
    planned_force_z_n: dict[str, float]  # the QP's vertical force per foot in contact


def task_residuals(jacobian: np.ndarray, target: np.ndarray, sqrt_weight: np.ndarray,
                   dv: np.ndarray, blocks: dict[str, slice]) -> dict[str, float]:
    """Each task's weighted residual w ||J dv - t||^2 at the QP's solution dv (the terms
    of the QP's objective, without the regularization)."""
    r = (jacobian @ dv - target) * sqrt_weight
    return {name: float(r[sl] @ r[sl]) for name, sl in blocks.items()}

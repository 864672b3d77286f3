"""Contact points and linearized friction cones.

Each foot in contact has 4 contact points at the corners of its support rectangle, each
with a force f = (f_x, f_y, f_z) in world axes on a horizontal ground (normal +z).
The Coulomb cone ||f_t|| <= mu f_n is replaced by the pyramid |f_x| <= mu~ f_z,
|f_y| <= mu~ f_z, with mu~ = mu (outer pyramid, circumscribes the cone) or mu / sqrt 2
(inner pyramid, inscribed in it); f_z >= 0 (the ground pushes, never pulls).
"""

from __future__ import annotations

import math

import numpy as np

from walking import model as M

POINTS_PER_FOOT = 4
ROWS_PER_POINT = 5  # 4 pyramid faces + unilateral normal force
# Upper bound on one point's normal force [N]: several times the robot's weight, only
# there to keep the QP bounded if the tasks ask for something absurd.
MAX_NORMAL_FORCE_N = 2000.0


def pyramid_mu(mu: float, cone: str) -> float:
    if cone == "inner":
        return mu / math.sqrt(2.0)
    if cone == "outer":
        return mu
    raise ValueError(f"cone {cone!r}: expected 'inner' or 'outer'")


def friction_pyramid(mu_tilde: float, n_points: int) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """Rows (C, l, u) with l <= C f <= u for `n_points` stacked forces f (3 n_points).

    Per point: f_x - mu f_z <= 0, -f_x - mu f_z <= 0, f_y - mu f_z <= 0, -f_y - mu f_z <= 0,
    0 <= f_z <= MAX_NORMAL_FORCE_N.
    """
    block = np.array([
        [1.0, 0.0, -mu_tilde],
        [-1.0, 0.0, -mu_tilde],
        [0.0, 1.0, -mu_tilde],
        [0.0, -1.0, -mu_tilde],
        [0.0, 0.0, 1.0],
    ])
    C = np.kron(np.eye(n_points), block)
    lower = np.tile([-np.inf, -np.inf, -np.inf, -np.inf, 0.0], n_points)
    upper = np.tile([0.0, 0.0, 0.0, 0.0, MAX_NORMAL_FORCE_N], n_points)
    # proxsuite wants finite-ish bounds; 1e20 behaves as infinity.
    lower[np.isinf(lower)] = -1e20
    return C, lower, upper


def contact_points_local() -> np.ndarray:
    """The 4 contact points of a foot in its centre frame, (4, 3)."""
    return M.foot_corners_in_centre_frame()


def cone_edges_world(mu_tilde: float, height_m: float = 1.0) -> np.ndarray:
    """The 4 edge directions of the pyramid (for drawing), scaled to `height_m`, (4, 3)."""
    return height_m * np.array([[mu_tilde, mu_tilde, 1.0], [-mu_tilde, mu_tilde, 1.0],
                                [-mu_tilde, -mu_tilde, 1.0], [mu_tilde, -mu_tilde, 1.0]])

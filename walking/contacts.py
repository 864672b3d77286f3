"""Contact points and linearized friction cones.

Each foot in contact has 4 contact points at the corners of its support rectangle, each
with a force f = (f_x, f_y, f_z) in world axes on a horizontal ground (normal +z).
The Coulomb cone ||f_t|| <= mu f_n is replaced by the pyramid |f_x| <= mu~ f_z,
|f_y| <= mu~ f_z, with mu~ = mu (outer pyramid, circumscribes the cone) or mu / sqrt 2
(inner pyramid, inscribed in it). Its four faces are the only rows: f_z >= 0 (the ground
pushes, never pulls) follows from them for mu~ > 0 (the two x faces add up to
-2 mu~ f_z <= 0), so a row of its own would be redundant. It is not harmless: at a corner
that carries no force all rows of the point are active, and proxsuite factorizes one
more row per such corner (measured: without the f_z rows the double-support QPs solve
about 12% faster, the same solutions to the solver's tolerance; benchmarks/qp_floor.py).
"""

from __future__ import annotations

import math

import numpy as np

from walking import model as M

POINTS_PER_FOOT = 4
ROWS_PER_POINT = 4  # the pyramid's faces


def pyramid_mu(mu: float, cone: str) -> float:
    if cone == "inner":
        return mu / math.sqrt(2.0)
    if cone == "outer":
        return mu
    raise ValueError(f"cone {cone!r}: expected 'inner' or 'outer'")


def friction_pyramid(mu_tilde: float, n_points: int) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """Rows (C, l, u) with l <= C f <= u for `n_points` stacked forces f (3 n_points).

    Per point: f_x - mu f_z <= 0, -f_x - mu f_z <= 0, f_y - mu f_z <= 0, -f_y - mu f_z <= 0
    (which imply f_z >= 0 for mu > 0; see the module docstring).
    """
    if not (math.isfinite(mu_tilde) and mu_tilde > 0.0):
        raise ValueError(f"pyramid coefficient {mu_tilde!r}: must be finite and > 0 (the "
                         "faces alone keep f_z >= 0 only then)")
    block = np.array([
        [1.0, 0.0, -mu_tilde],
        [-1.0, 0.0, -mu_tilde],
        [0.0, 1.0, -mu_tilde],
        [0.0, -1.0, -mu_tilde],
    ])
    C = np.kron(np.eye(n_points), block)
    # proxsuite wants finite-ish bounds; -1e20 behaves as minus infinity.
    lower = np.full(ROWS_PER_POINT * n_points, -1e20)
    upper = np.zeros(ROWS_PER_POINT * n_points)
    return C, lower, upper


def contact_points_local() -> np.ndarray:
    """The 4 contact points of a foot in its centre frame, (4, 3)."""
    return M.foot_corners_in_centre_frame()


def cone_edges_world(mu_tilde: float, height_m: float = 1.0) -> np.ndarray:
    """The 4 edge directions of the pyramid (for drawing), scaled to `height_m`, (4, 3)."""
    return height_m * np.array([[mu_tilde, mu_tilde, 1.0], [-mu_tilde, mu_tilde, 1.0],
                                [-mu_tilde, -mu_tilde, 1.0], [mu_tilde, -mu_tilde, 1.0]])

"""The follow camera: each client's camera keeps the robot in the part of its view that
the side panel leaves free, with the client's own orbit and zoom.

viser's panel floats over the right of the canvas, so the robot is framed left of the
canvas centre: the camera looks at a point to the robot's screen right, by as much as
puts the robot in the middle of the free part (`look_at_for`). The camera is placed
from the robot each time (not moved by the robot's displacements): a camera state the
client reports late cannot make it drift, and a robot that jumps (a Reset) is followed
at once.

Conventions: world frame, metres, z up; viser's `fov` is the vertical field of view.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
import viser

# The side panel: viser's "large" control width is 24 em of 16 px; it floats with a
# margin from the canvas's right edge.
PANEL_WIDTH_PX = 24 * 16 + 16
# Where the followed point sits: above the pelvis's ground point, so that the feet, the
# ground markers and the head all show (iCub stands about 1 m tall).
FOLLOW_HEIGHT_M = 0.35
# A camera is moved when its look-at point is this far from where it should be.
FOLLOW_STEP_M = 0.02
# The default view, as an offset from the followed point in the robot's heading frame
# (x forward, y left): from the front right, above, so the ground between the feet shows.
FRAME_OFFSET_M = (0.8, -0.8, 0.75)


# iCub's floating base (root_link) faces backward: standing at heading 0 its yaw is pi.
BASE_YAW_AT_HEADING_0_RAD = math.pi


def heading_rad(q: np.ndarray) -> float:
    """The robot's heading in (-pi, pi] (0: facing +x) from Pinocchio's configuration `q`
    (position, then the base's quaternion x, y, z, w)."""
    x, y, z, w = (float(c) for c in q[3:7])
    base_yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    turned = base_yaw - BASE_YAW_AT_HEADING_0_RAD
    return math.atan2(math.sin(turned), math.cos(turned))


def followed_point(q: np.ndarray) -> np.ndarray:
    """The point the camera keeps in view: above the pelvis, at FOLLOW_HEIGHT_M."""
    return np.array([float(q[0]), float(q[1]), FOLLOW_HEIGHT_M])


def free_view_centre_ndc(image_width_px: float) -> float:
    """The horizontal normalized device coordinate (-1 left edge, +1 right edge) of the
    middle of the part of the canvas the panel leaves free."""
    free_px = max(image_width_px - PANEL_WIDTH_PX, image_width_px / 2)
    return free_px / image_width_px - 1.0


def look_at_for(target_m: np.ndarray, offset_m: np.ndarray, fov_rad: float,
                aspect: float, image_width_px: float) -> np.ndarray:
    """The look-at point that shows `target_m` in the middle of the free part of the
    view, for a camera at `target_m`'s look-at plus `offset_m` (camera minus look-at).

    A point at depth d and lateral offset s (along the camera's right) projects to
    s / (d tan(hfov / 2)) in NDC, tan(hfov / 2) = aspect tan(fov / 2); the look-at point
    moves the opposite way.
    """
    forward = -np.asarray(offset_m, float)
    depth = float(np.linalg.norm(forward))
    forward /= depth
    right = np.cross(forward, [0.0, 0.0, 1.0])
    norm = float(np.linalg.norm(right))
    if norm < 1e-6:  # looking straight down: no horizontal shift defined
        return np.asarray(target_m, float).copy()
    right /= norm
    shift = -free_view_centre_ndc(image_width_px) * depth * aspect * math.tan(fov_rad / 2)
    return np.asarray(target_m, float) + shift * right


def projected_px(point_m: np.ndarray, position_m: np.ndarray, look_at_m: np.ndarray,
                 fov_rad: float, width_px: float, height_px: float) -> tuple[float, float]:
    """Where `point_m` shows in a camera's image (pixels from the top left), z up."""
    forward = np.asarray(look_at_m, float) - np.asarray(position_m, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.asarray(point_m, float) - np.asarray(position_m, float)
    depth = float(rel @ forward)
    tan_half = math.tan(fov_rad / 2)
    x_ndc = float(rel @ right) / (depth * tan_half * width_px / height_px)
    y_ndc = float(rel @ up) / (depth * tan_half)
    return (x_ndc + 1.0) / 2.0 * width_px, (1.0 - y_ndc) / 2.0 * height_px


def frame_offset(heading: float) -> np.ndarray:
    """FRAME_OFFSET_M turned to the robot's heading (world frame)."""
    c, s = math.cos(heading), math.sin(heading)
    x, y, z = FRAME_OFFSET_M
    return np.array([c * x - s * y, s * x + c * y, z])


def reported(client: viser.ClientHandle) -> bool:
    """The client has told its camera (its size and field of view) at least once."""
    try:
        return client.camera.image_width > 0
    except AssertionError:  # viser: no camera message yet
        return False


def place(client: viser.ClientHandle, target_m: np.ndarray,
          offset_m: np.ndarray | None = None) -> bool:
    """Point `client`'s camera so that `target_m` shows in the free part of its view,
    from `offset_m` (default: where the camera is now, relative to its look-at point).
    Returns False if the camera is already there (within FOLLOW_STEP_M) or the client
    has not reported its camera yet."""
    if not reported(client):
        return False
    camera = client.camera
    if offset_m is None:
        offset_m = np.asarray(camera.position) - np.asarray(camera.look_at)
    offset_m = np.asarray(offset_m, float)
    if float(np.linalg.norm(offset_m)) < 1e-6:
        return False
    width, height = camera.image_width, max(camera.image_height, 1)
    look_at = look_at_for(target_m, offset_m, camera.fov, width / height, width)
    moved = float(np.linalg.norm(look_at - np.asarray(camera.look_at)))
    same_offset = np.allclose(offset_m, np.asarray(camera.position) - camera.look_at)
    if moved < FOLLOW_STEP_M and same_offset:
        return False
    # A client that left since get_clients() only makes viser warn: expected here.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Queued a SetCamera", category=UserWarning)
        with client.atomic():
            # viser moves the look-at point with the position (the orbit is kept), then
            # the look-at point is set where it belongs.
            camera.position = look_at + offset_m
            camera.look_at = look_at
    return True


def follow(clients: Sequence[viser.ClientHandle], q: np.ndarray) -> int:
    """Keep the robot (configuration `q`) in every client's free view; returns how many
    cameras moved."""
    target = followed_point(q)
    return sum(place(client, target) for client in clients)


def frame(clients: Sequence[viser.ClientHandle], q: np.ndarray) -> int:
    """The default view of the robot, from its front right (Reset, "Frame the robot")."""
    offset = frame_offset(heading_rad(q))
    target = followed_point(q)
    return sum(place(client, target, offset) for client in clients)

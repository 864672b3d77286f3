"""Drawing one `Snapshot` into the viser scene.

Everything here is world frame, metres, z up, the ground at z = 0. The renderer thread
calls `SceneRenderer.draw` about 30 times a second; scene nodes are created once and
then only their poses or points are updated (footprints are rebuilt when the plan or
the next footstep changes, which happens once per step).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import viser

from view import camera
from view.capture import CaptureLayer
from view.meshes import MeshPoses, RobotMeshes
from walking import model as M
from walking.contacts import cone_edges_world
from walking.footsteps import Footstep, yaw_rotation
from walking.snapshot import Snapshot

# --- colours (RGB) ---
LEFT_RGB = (40, 110, 230)
RIGHT_RGB = (225, 60, 45)
NEXT_STEP_RGB = (250, 200, 0)
DONE_DIM = 0.55  # completed footprints: this much of their colour over light grey
DIM_BASE_RGB = (205, 205, 205)
SUPPORT_RGB = (30, 160, 70)
COM_RGB = (25, 25, 25)
COM_DESIRED_RGB = (130, 60, 200)
SWING_PLAN_RGB = (245, 130, 0)
CONE_RGB = (0, 150, 200)
FORCE_RGB = (200, 0, 120)
GROUND_RGB = (246, 246, 242)
COP_RGB = (0, 170, 160)  # the centre of pressure DART measures (teal)
ZMP_PLAN_RGB = (235, 90, 0)  # the ZMP the CoM plan asks for (dark orange)
# The zmp-preview planner's prediction from the phase start on: the ZMP reference it
# tracks (on the ground, the plan ZMP pin's colour: the pin runs along it) and the linear
# inverted pendulum's CoM (the "ghost").
ZMP_REFERENCE_RGB = ZMP_PLAN_RGB
GHOST_RGB = (120, 150, 255)
# The future a branch abandoned (app.rewind): its CoM and feet paths, muted.
ABANDONED_RGB = {"com": (140, 140, 140), "left": (150, 180, 235), "right": (235, 165, 155)}
ABANDONED_LINE_M = 0.004
AT_TORQUE_LIMIT_RGB = (230, 20, 20)  # a link whose joint is at its torque limit
AT_POSITION_LIMIT_RGB = (255, 150, 0)  # a link whose joint is at its position limit
ENVIRONMENT_MAP: Final = "city"  # viser's own default map, back after the light display
# Friction cones coloured by the slip ratio |f_t| / (mu f_n): these colours at 0, 0.5
# and 1 (and above), linearly between.
SLIP_COLORMAP = ((0.0, (0, 150, 200)), (0.5, (250, 200, 0)), (1.0, (220, 0, 0)))
# --- sizes [m] ---
FOOTPRINT_THICKNESS_M = 0.001
# Footprints overlap (a step is shorter than a foot), so they are stacked: done lowest,
# then planned, the next landing on top; all above the ground so none z-fights the grid.
FOOTPRINT_LIFT_M = {"done": 0.001, "planned": 0.002, "next": 0.003}
FOOTPRINT_OUTLINE_M = 0.002
OUTLINE_DARKEN = 0.6  # outline colour = this times the fill colour
SUPPORT_LIFT_M = 0.005  # above the footprints
SUPPORT_LINE_M = 0.006
CURVE_LINE_M = 0.005
GHOST_LINE_M = 0.005
CONE_LINE_M = 0.0025
CONE_HEIGHT_M = 0.06
CONE_SEGMENTS = 8  # lines drawn per pyramid: its 4 edges and the 4 sides of its rim
COM_RADIUS_M = 0.025
COM_DESIRED_RADIUS_M = 0.012
COM_GROUND_RADIUS_M = 0.015
COM_GROUND_FLATTENING = (1.0, 1.0, 0.1)  # the ground projection is a flat disc
PLUMB_LINE_M = 0.002
# A cross through the CoM, so it shows even inside the pelvis.
COM_CROSS_HALF_M = 0.09
COM_CROSS_LINE_M = 0.004
FORCE_SCALE_M_PER_N = 0.0012  # arrow length per newton (about 0.08 m per 70 N)
FORCE_SHAFT_M = 0.004
FORCE_HEAD_RADIUS_M = 0.01
FORCE_HEAD_LENGTH_M = 0.02
# A contact point whose force (normal and friction together) is smaller is not drawn; one
# with friction and no normal force is (a red pyramid and a flat arrow: DART's dantzig
# solver applies such forces, walking.sim).
ACTIVE_CONTACT_FORCE_N = 1.0
SUPPORT_FILL_OPACITY = 0.35
COP_RADIUS_M = 0.02
ZMP_RADIUS_M = 0.02
MARKER_LIFT_M = 0.008  # the trail, above the support polygon
# The centre of pressure and the plan's ZMP lie under the stance foot most of the time:
# each is drawn as a pin standing on its ground point, a ball at its top above the foot.
MARKER_PIN_HEIGHT_M = 0.14
MARKER_PIN_LINE_M = 0.007
COP_TRAIL_POINTS = 60  # the centre of pressure's trail: its last positions drawn
TRAIL_LINE_M = 0.003
# --- ground and camera (the follow camera: view.camera) ---
GRID_CELL_M = 0.1
GRID_SECTION_M = 0.5
# Under any walk of up to 12 m from the start, whichever way it turns (larger grids of
# 0.1 m cells shimmer toward the horizon; DART's ground is larger still).
GRID_SIZE_M = (24.0, 24.0)
GRID_CENTRE_M = (0.0, 0.0, 0.0)
# The page a first camera is framed for before it reports its own (view.browser's).
INITIAL_VIEW_PX = (1400, 900)
INITIAL_FOV_RAD = np.radians(75.0)  # viser's default vertical field of view
# A link pose is re-sent when it moved more than this (well below a pixel).
POSE_TOLERANCE_M = 1e-4
POSE_TOLERANCE_QUAT = 1e-4  # quaternion component, about 0.01 deg
# Every polygon drawn has at most this many vertices (two feet, four corners each).
MAX_SUPPORT_VERTICES = 2 * 4


@dataclass(frozen=True)
class _FootprintKey:
    """What the footprints show; they are rebuilt when this changes."""

    steps: tuple[tuple[str, float, float, float], ...]  # side, x, y, yaw
    next_index: int


def convex_hull_xy(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of the xy of `points` (Andrew's monotone chain).

    Returns the hull vertices, (h, 2); collinear points are dropped.
    """
    xy = np.unique(np.asarray(points, float)[:, :2], axis=0)  # sorted by x, then y
    if len(xy) < 3:
        return xy

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq: Sequence[np.ndarray]) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in seq:
            while len(chain) >= 2 and cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(list(xy)), half(list(xy[::-1]))
    return np.array(lower[:-1] + upper[:-1])


def polyline_segments(points: np.ndarray, closed: bool = False) -> np.ndarray:
    """(n, 3) points -> (n - 1, 2, 3) segments (n segments if closed)."""
    points = np.asarray(points, float)
    ends = np.roll(points, -1, axis=0) if closed else points[1:]
    starts = points if closed else points[:-1]
    return np.stack([starts, ends], axis=1)


def friction_cone_segments(apexes_world_m: np.ndarray, mu_tilde: float,
                           height_m: float = CONE_HEIGHT_M) -> np.ndarray:
    """Line segments of one linearized friction pyramid per apex: 4 edges and the 4
    sides of the rim at `height_m` (CONE_SEGMENTS per apex), (CONE_SEGMENTS k, 2, 3)."""
    edges = cone_edges_world(mu_tilde, height_m)  # (4, 3), opening along +z
    segments: list[np.ndarray] = []
    for apex in apexes_world_m:
        rim = apex + edges
        segments.extend(np.stack([np.broadcast_to(apex, rim.shape), rim], axis=1))
        segments.extend(polyline_segments(rim, closed=True))
    return np.array(segments).reshape(-1, 2, 3)


def footprint_outline_world(centre_world_m: np.ndarray, yaw_rad: float = 0.0) -> np.ndarray:
    """The 4 ground corners of a footprint whose support rectangle is centred at
    `centre_world_m`, the foot heading `yaw_rad` from +x, (4, 3)."""
    return (M.foot_corners_in_centre_frame() @ yaw_rotation(yaw_rad).T
            + np.array([centre_world_m[0], centre_world_m[1], 0.0]))


def yaw_wxyz(yaw_rad: float) -> np.ndarray:
    """The quaternion (w, x, y, z) of a rotation by `yaw_rad` about +z."""
    return np.array([np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2)])


def slip_color(ratio: float) -> tuple[int, int, int]:
    """SLIP_COLORMAP at `ratio` (clamped to its ends)."""
    stops = SLIP_COLORMAP
    if not np.isfinite(ratio) or ratio <= stops[0][0]:
        return stops[0][1] if np.isfinite(ratio) else stops[-1][1]
    for (r0, c0), (r1, c1) in zip(stops[:-1], stops[1:], strict=True):
        if ratio <= r1:
            a = (ratio - r0) / (r1 - r0)
            return tuple(round(x0 + a * (x1 - x0))  # type: ignore[return-value]
                         for x0, x1 in zip(c0, c1, strict=True))
    return stops[-1][1]


def drawn_contacts(forces_world_n: np.ndarray) -> np.ndarray:
    """Which contact points are drawn (a bool per point): those whose force, normal and
    friction together, exceeds ACTIVE_CONTACT_FORCE_N."""
    forces = np.asarray(forces_world_n, float).reshape(-1, 3)
    return np.linalg.norm(forces, axis=1) > ACTIVE_CONTACT_FORCE_N


def _dim(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    return tuple(round(DONE_DIM * c + (1 - DONE_DIM) * b)  # type: ignore[return-value]
                 for c, b in zip(rgb, DIM_BASE_RGB, strict=True))


def _side_rgb(side: str) -> tuple[int, int, int]:
    return LEFT_RGB if side == "left" else RIGHT_RGB


def footstep_status(index: int, next_index: int) -> str:
    """"done", "next" (the next or current landing) or "planned"."""
    if index < next_index:
        return "done"
    return "next" if index == next_index else "planned"


def footstep_colors(footsteps: Sequence[Footstep], next_index: int) -> np.ndarray:
    """RGB per footstep: side colour for planned ones, dimmed once done, NEXT_STEP_RGB for
    the next (or current) landing. (n, 3) uint8."""
    colors = []
    for i, step in enumerate(footsteps):
        status = footstep_status(i, next_index)
        if status == "done":
            colors.append(_dim(_side_rgb(step.side)))
        elif status == "next":
            colors.append(NEXT_STEP_RGB)
        else:
            colors.append(_side_rgb(step.side))
    return np.array(colors, dtype=np.uint8).reshape(-1, 3)


class SceneRenderer:
    """Creates the scene once and updates it from snapshots."""

    def __init__(self, server: viser.ViserServer, meshes: RobotMeshes) -> None:
        self._server = server
        self._meshes = meshes
        scene = server.scene
        scene.set_up_direction("+z")
        # The view Reset and "Frame the robot" give (view.camera), of the robot at rest.
        offset = camera.frame_offset(0.0)
        look_at = camera.look_at_for(camera.followed_point(np.zeros(7)), offset,
                                     INITIAL_FOV_RAD, INITIAL_VIEW_PX[0] / INITIAL_VIEW_PX[1],
                                     INITIAL_VIEW_PX[0])
        server.initial_camera.position = look_at + offset
        server.initial_camera.look_at = look_at
        scene.add_grid("/ground", width=GRID_SIZE_M[0], height=GRID_SIZE_M[1],
                       position=GRID_CENTRE_M, cell_size=GRID_CELL_M,
                       section_size=GRID_SECTION_M, plane_color=GROUND_RGB,
                       plane_opacity=1.0, shadow_opacity=0.2)
        self._robot = [
            scene.add_mesh_simple(f"/robot/{mesh.name}", mesh.vertices_m, mesh.faces,
                                  color=mesh.color_rgb, cast_shadow=True)
            for mesh in meshes.meshes
        ]
        self._sent_poses: MeshPoses | None = None
        self._abandoned: dict[str, viser.LineSegmentsHandle] = {}
        self._footprints: viser.BatchedMeshHandle | None = None
        self._footprint_outlines: viser.LineSegmentsHandle | None = None
        self._footprint_key: _FootprintKey | None = None
        box = _box_mesh(M.FOOT_X_MAX_M - M.FOOT_X_MIN_M, M.FOOT_Y_MAX_M - M.FOOT_Y_MIN_M,
                        FOOTPRINT_THICKNESS_M)
        self._footprint_mesh = box
        unit_square = np.zeros((1, 2, 3))
        self._support_line = scene.add_line_segments(
            "/support/outline", unit_square, SUPPORT_RGB, thickness=SUPPORT_LINE_M,
            visible=False)
        fan_faces = np.array([[0, i, i + 1] for i in range(1, MAX_SUPPORT_VERTICES - 1)],
                             dtype=np.uint32)
        self._support_fill = scene.add_mesh_simple(
            "/support/fill", np.zeros((MAX_SUPPORT_VERTICES, 3), np.float32), fan_faces,
            color=SUPPORT_RGB, opacity=SUPPORT_FILL_OPACITY, side="double",
            cast_shadow=False, receive_shadow=False, visible=False)
        self._com = scene.add_icosphere("/com/actual", COM_RADIUS_M, COM_RGB)
        self._com_ground = scene.add_icosphere(
            "/com/ground", COM_GROUND_RADIUS_M, COM_RGB, scale=COM_GROUND_FLATTENING,
            cast_shadow=False)
        self._plumb = scene.add_line_segments("/com/plumb", unit_square, COM_RGB,
                                              thickness=PLUMB_LINE_M)
        cross = COM_CROSS_HALF_M * np.array([[[-1, 0, 0], [1, 0, 0]], [[0, -1, 0], [0, 1, 0]],
                                             [[0, 0, -1], [0, 0, 1]]], dtype=float)
        self._com_cross = scene.add_line_segments("/com/actual/cross", cross, COM_RGB,
                                                  thickness=COM_CROSS_LINE_M)
        self._com_desired = scene.add_icosphere("/com/desired", COM_DESIRED_RADIUS_M,
                                                COM_DESIRED_RGB, cast_shadow=False)
        self._com_plan = scene.add_line_segments("/plan/com", unit_square, COM_DESIRED_RGB,
                                                 thickness=CURVE_LINE_M, visible=False)
        self._swing_plan = scene.add_line_segments(
            "/plan/swing", unit_square, SWING_PLAN_RGB, thickness=CURVE_LINE_M,
            visible=False)
        self._ghost = scene.add_line_segments("/plan/ghost_com", unit_square, GHOST_RGB,
                                              thickness=GHOST_LINE_M, visible=False)
        self._zmp_reference = scene.add_line_segments(
            "/plan/zmp_reference", unit_square, ZMP_REFERENCE_RGB, thickness=GHOST_LINE_M,
            visible=False)
        self._cones = scene.add_line_segments("/contacts/cones", unit_square, CONE_RGB,
                                              thickness=CONE_LINE_M, visible=False)
        self._forces = scene.add_arrows(
            "/contacts/forces", unit_square, FORCE_RGB, shaft_radius=FORCE_SHAFT_M,
            head_radius=FORCE_HEAD_RADIUS_M, head_length=FORCE_HEAD_LENGTH_M,
            visible=False)
        self._cop = scene.add_icosphere("/zmp/cop", COP_RADIUS_M, COP_RGB,
                                        cast_shadow=False, visible=False)
        self._cop_pin = scene.add_line_segments("/zmp/cop_pin", unit_square, COP_RGB,
                                                thickness=MARKER_PIN_LINE_M, visible=False)
        self._cop_trail = scene.add_line_segments("/zmp/cop_trail", unit_square, COP_RGB,
                                                  thickness=TRAIL_LINE_M, visible=False)
        self._cop_history: list[np.ndarray] = []
        self._zmp_plan = scene.add_icosphere("/zmp/plan", ZMP_RADIUS_M, ZMP_PLAN_RGB,
                                             cast_shadow=False)
        self._zmp_pin = scene.add_line_segments("/zmp/plan_pin", unit_square, ZMP_PLAN_RGB,
                                                thickness=MARKER_PIN_LINE_M)
        self.capture = CaptureLayer(scene)  # the DCM and the capture regions
        # What each drawn element shows now (tests compare them with the snapshot).
        self.cone_colors: np.ndarray = np.zeros((0, 3), dtype=np.uint8)  # one per cone
        self.highlighted: dict[str, tuple[int, int, int]] = {}  # joint -> colour
        self._mesh_colors = [mesh.color_rgb for mesh in meshes.meshes]
        self._highlighted_meshes: set[int] = set()
        self.drawn_t = -1.0  # sim time of the snapshot drawn last

    def draw_abandoned(self, paths: dict[str, np.ndarray] | None) -> None:
        """The abandoned future's paths ("com", "left", "right": (n, 3) each), in muted
        colours; None hides them."""
        scene = self._server.scene
        with self._server.atomic():
            for name, rgb in ABANDONED_RGB.items():
                points = None if paths is None else np.asarray(paths.get(name, ()), float)
                handle = self._abandoned.get(name)
                if points is None or len(points) < 2:
                    if handle is not None:
                        handle.visible = False
                    continue
                segments = polyline_segments(points)
                if handle is None:
                    self._abandoned[name] = scene.add_line_segments(
                        f"/abandoned/{name}", segments, rgb, thickness=ABANDONED_LINE_M)
                else:
                    handle.points = segments
                    handle.visible = True

    @property
    def abandoned_shown(self) -> tuple[str, ...]:
        """The abandoned future's paths drawn now (draw_abandoned)."""
        return tuple(name for name, handle in self._abandoned.items() if handle.visible)
    def set_full_lighting(self, on: bool) -> None:
        """viser's full lighting (its image-based lighting from an environment map, and
        the robot's shadows) on, or off for plain lights. With software WebGL (Chromium
        without a GPU: SwiftShader) the environment map is what makes a frame slow: a
        standing page ran 0.4-0.5 animation frames a second with it, 20-27 with the light
        display (benchmarks/browser_load.py; 1400x900, 2 cores; docs/performance.md)."""
        scene = self._server.scene
        scene.configure_environment_map(ENVIRONMENT_MAP if on else None)
        scene.configure_default_lights(cast_shadow=on)
        for handle in self._robot:
            handle.cast_shadow = on

    def set_robot_opacity(self, opacity: float) -> None:
        """1 opaque; lower values show the CoM and forces through the robot."""
        for handle in self._robot:
            handle.opacity = None if opacity >= 1.0 else opacity

    def draw(self, snap: Snapshot) -> None:
        """Update every scene node from `snap` (one batch of messages)."""
        with self._server.atomic():
            self._draw_robot(snap.q)
            self._draw_footprints(snap.footsteps, snap.next_footstep_index)
            self._draw_support(snap)
            self._draw_com(snap)
            self._draw_plans(snap)
            self._draw_contacts(snap)
            self._draw_zmp(snap)
            self.capture.draw(snap)
            self._draw_limits(snap)
        self.drawn_t = snap.t
    # ------------------------------------------------------------------ parts
    def _draw_robot(self, q: np.ndarray) -> None:
        """Send only the link poses that moved visibly since they were last sent (each
        pose update costs about 50 us of viser's time, under the GIL)."""
        poses = self._meshes.poses(q)
        moved = np.ones(len(self._robot), dtype=bool)
        if self._sent_poses is not None:
            last = self._sent_poses
            moved = ((np.abs(poses.positions_world_m - last.positions_world_m).max(axis=1)
                      > POSE_TOLERANCE_M)
                     | (np.abs(poses.wxyz - last.wxyz).max(axis=1) > POSE_TOLERANCE_QUAT))
        for i in np.flatnonzero(moved):
            self._robot[i].position = poses.positions_world_m[i]
            self._robot[i].wxyz = poses.wxyz[i]
        if self._sent_poses is None:
            self._sent_poses = poses
        else:
            self._sent_poses.positions_world_m[moved] = poses.positions_world_m[moved]
            self._sent_poses.wxyz[moved] = poses.wxyz[moved]

    def _draw_footprints(self, footsteps: tuple[Footstep, ...], next_index: int) -> None:
        key = _FootprintKey(tuple((s.side, round(float(s.position_world_m[0]), 6),
                                   round(float(s.position_world_m[1]), 6),
                                   round(float(s.yaw_rad), 6))
                                  for s in footsteps), next_index)
        if key == self._footprint_key:
            return
        self._footprint_key = key
        for handle in (self._footprints, self._footprint_outlines):
            if handle is not None:
                handle.remove()
        self._footprints = self._footprint_outlines = None
        if not footsteps:
            return
        n = len(footsteps)
        lifts = np.array([FOOTPRINT_LIFT_M[footstep_status(i, next_index)] for i in range(n)])
        positions = np.array([[s.position_world_m[0], s.position_world_m[1], lift]
                              for s, lift in zip(footsteps, lifts, strict=True)])
        colors = footstep_colors(footsteps, next_index)
        vertices, faces = self._footprint_mesh
        self._footprints = self._server.scene.add_batched_meshes_simple(
            "/footsteps/fill", vertices, faces,
            batched_wxyzs=np.array([yaw_wxyz(s.yaw_rad) for s in footsteps]),
            batched_positions=positions, batched_colors=colors, side="double",
            cast_shadow=False, receive_shadow=False)
        outlines = [polyline_segments(footprint_outline_world(p, s.yaw_rad)
                                      + [0.0, 0.0, p[2] + FOOTPRINT_THICKNESS_M], closed=True)
                    for p, s in zip(positions, footsteps, strict=True)]
        outline_colors = np.repeat((colors * OUTLINE_DARKEN).astype(np.uint8), 4 * 2,
                                   axis=0).reshape(-1, 2, 3)
        self._footprint_outlines = self._server.scene.add_line_segments(
            "/footsteps/outline", np.concatenate(outlines), outline_colors,
            thickness=FOOTPRINT_OUTLINE_M)

    def _draw_support(self, snap: Snapshot) -> None:
        corners = [snap.foot_corners[s] for s in snap.feet_in_contact]
        if not corners:
            self._support_line.visible = False
            self._support_fill.visible = False
            return
        hull = convex_hull_xy(np.vstack(corners))
        if len(hull) < 3:
            self._support_line.visible = False
            self._support_fill.visible = False
            return
        hull3 = np.column_stack([hull, np.full(len(hull), SUPPORT_LIFT_M)])
        self._support_line.points = polyline_segments(hull3, closed=True)
        self._support_line.visible = True
        # A fan with a fixed vertex count: pad with the last vertex (zero-area triangles).
        padded = np.vstack([hull3, np.repeat(hull3[-1:], MAX_SUPPORT_VERTICES - len(hull3),
                                             axis=0)])[:MAX_SUPPORT_VERTICES]
        self._support_fill.vertices = padded.astype(np.float32)
        self._support_fill.visible = True

    def _draw_com(self, snap: Snapshot) -> None:
        com = np.asarray(snap.com, float)
        self._com.position = com
        self._com_ground.position = (com[0], com[1], SUPPORT_LIFT_M)
        self._plumb.points = np.array([[com, [com[0], com[1], 0.0]]])
        self._com_desired.position = np.asarray(snap.com_des, float)

    def _draw_plans(self, snap: Snapshot) -> None:
        zmp_reference = np.asarray(snap.zmp_reference, float).reshape(-1, 3)
        zmp_reference = zmp_reference + [0.0, 0.0, MARKER_LIFT_M]  # above the polygon
        for handle, plan in ((self._com_plan, snap.com_plan),
                             (self._swing_plan, snap.swing_plan),
                             (self._ghost, snap.com_ghost), (self._zmp_reference, zmp_reference)):
            if len(plan) >= 2:
                handle.points = polyline_segments(plan)
                handle.visible = True
            else:
                handle.visible = False

    def _draw_contacts(self, snap: Snapshot) -> None:
        forces = np.asarray(snap.contact_forces, float).reshape(-1, 3)
        points = np.asarray(snap.contact_points, float).reshape(-1, 3)
        if snap.t == 0.0:
            # No physics step since the (re)start: whatever DART reports is from the
            # previous run (after Walker.reset the last collision result is kept).
            forces, points = forces[:0], points[:0]
        active = drawn_contacts(forces)
        if not active.any():
            self._cones.visible = False
            self._forces.visible = False
            return
        self._cones.points = friction_cone_segments(points[active], snap.mu_tilde)
        ratios = np.asarray(snap.slip_ratio, float)[active]  # one per contact point
        self.cone_colors = np.array([slip_color(r) for r in ratios], dtype=np.uint8)
        # every segment of a pyramid, both of its ends, the pyramid's colour
        self._cones.colors = np.repeat(self.cone_colors, CONE_SEGMENTS * 2,
                                       axis=0).reshape(-1, 2, 3)
        self._cones.visible = True
        tips = points[active] + FORCE_SCALE_M_PER_N * forces[active]
        self._forces.points = np.stack([points[active], tips], axis=1)
        self._forces.visible = True


    def _draw_zmp(self, snap: Snapshot) -> None:
        """The centre of pressure (DART) with a short trail, and the plan's ZMP."""
        if snap.t < self.drawn_t:  # a reset: the trail starts anew
            self._cop_history.clear()
        if snap.cop is None or snap.t == 0.0:
            self._cop.visible = self._cop_pin.visible = False
        else:
            cop = np.array([snap.cop[0], snap.cop[1], MARKER_LIFT_M])
            self._place_pin(self._cop, self._cop_pin, cop)
            self._cop.visible = self._cop_pin.visible = True
            self._cop_history.append(cop)
            del self._cop_history[:-COP_TRAIL_POINTS]
        if len(self._cop_history) >= 2:
            self._cop_trail.points = polyline_segments(np.array(self._cop_history))
            self._cop_trail.visible = True
        else:
            self._cop_trail.visible = False
        zmp = snap.zmp_plan
        self._place_pin(self._zmp_plan, self._zmp_pin,
                        np.array([float(zmp[0]), float(zmp[1]), 0.0]))

    @staticmethod
    def _place_pin(ball: viser.IcosphereHandle, pin: viser.LineSegmentsHandle,
                   ground_m: np.ndarray) -> None:
        top = np.array([ground_m[0], ground_m[1], MARKER_PIN_HEIGHT_M])
        ball.position = top
        pin.points = np.array([[[ground_m[0], ground_m[1], 0.0], top]])

    def _draw_limits(self, snap: Snapshot) -> None:
        """Links whose joint is at its torque limit red, at its position limit orange."""
        wanted: dict[str, tuple[int, int, int]] = {
            j: AT_POSITION_LIMIT_RGB for j in snap.joints_at_position_limit}
        wanted.update({j: AT_TORQUE_LIMIT_RGB for j in snap.joints_at_torque_limit})
        if wanted == self.highlighted:
            return
        meshes = {i: rgb for joint, rgb in wanted.items()
                  for i in self._meshes.meshes_of_joint(joint)}
        for i in self._highlighted_meshes - set(meshes):
            self._robot[i].color = self._mesh_colors[i]
        for i, rgb in meshes.items():
            self._robot[i].color = rgb
        self._highlighted_meshes = set(meshes)
        self.highlighted = wanted


def _box_mesh(length_m: float, width_m: float, height_m: float) -> tuple[np.ndarray,
                                                                         np.ndarray]:
    """Vertices (8, 3) and faces (12, 3) of a box centred at the origin."""
    half = np.array([length_m, width_m, height_m]) / 2
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
    faces = np.array([
        [0, 2, 3], [0, 3, 1],  # x-
        [4, 5, 7], [4, 7, 6],  # x+
        [0, 1, 5], [0, 5, 4],  # y-
        [2, 6, 7], [2, 7, 3],  # y+
        [0, 4, 6], [0, 6, 2],  # z-
        [1, 3, 7], [1, 7, 5],  # z+
    ], dtype=np.uint32)
    return corners.astype(np.float32), faces

"""Footstep generation: where each foot lands, in order, along a straight or turning path.

A walk follows a `WalkPath`: a line or a circular arc on the ground, starting at a pose
(x, y, heading) and parametrised by its arc length s. Footprints sit `spread` to the left
or right of the path, at arc lengths `step_length` apart (the usual definition of step
length, measured along the path), each foot pointing along the path's heading there. So a
foot travels about 2 x step_length per swing once walking and step_length on the first
step, and the walk ends with the feet side by side at s = distance. A turn of
`turn_rad` over `distance` bends the path with curvature kappa = turn_rad / distance; its
radius R = 1 / kappa must leave the inner foot a path of its own (`check_turn`).

`plan_footsteps` plans from any stance (re-planning mid-walk, walking back) in the
path's coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from walking.errors import ParameterError

# The foot that steps first.
FIRST_SWING_SIDE = "right"
# Half the width of iCub's sole box [m] (walking.model.FOOT_BOX, 0.061 m wide); the
# footprint check below keeps the feet this far apart plus FOOT_CLEARANCE_M.
FOOT_HALF_WIDTH_M = 0.0305
# Least gap between the inner edges of the two feet's soles at any double support [m].
FOOT_CLEARANCE_M = 0.01
# Curvatures below this are a straight line [1/m].
STRAIGHT_CURVATURE_1_M = 1e-9


def other_side(side: str) -> str:
    return "left" if side == "right" else "right"


def lateral_sign(side: str) -> float:
    """+1 for the left foot (left of the path when walking along it), -1 for the right."""
    return 1.0 if side == "left" else -1.0


def yaw_rotation(yaw_rad: float) -> np.ndarray:
    """The rotation about the world z axis by `yaw_rad` (3, 3)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def left_normal(yaw_rad: float) -> np.ndarray:
    """The horizontal unit vector to the left of heading `yaw_rad` (3,)."""
    return np.array([-math.sin(yaw_rad), math.cos(yaw_rad), 0.0])


@dataclass(frozen=True)
class Footstep:
    side: str  # "left" or "right": the foot that lands here
    position_world_m: np.ndarray  # (3,) centre of the support rectangle, z = 0
    yaw_rad: float = 0.0  # heading of the foot (its x axis) about the world z axis

    @property
    def x(self) -> float:
        return float(self.position_world_m[0])


@dataclass(frozen=True)
class WalkPath:
    """A line or circular arc on the ground, parametrised by arc length s [m].

    Starts at `start_world_m` (z = 0) heading `start_yaw_rad`; `curvature_1_m` > 0 turns
    left. At s the path is at
        p(s) = p0 + (sin(k s) t0 + (1 - cos(k s)) n0) / k   (p0 + s t0 when k = 0),
    heading yaw0 + k s, with t0 and n0 the start's heading and left normal.
    """

    start_world_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start_yaw_rad: float = 0.0
    curvature_1_m: float = 0.0

    @property
    def straight(self) -> bool:
        return abs(self.curvature_1_m) < STRAIGHT_CURVATURE_1_M

    def heading_rad(self, s_m: float) -> float:
        return self.start_yaw_rad + self.curvature_1_m * s_m

    def point(self, s_m: float) -> np.ndarray:
        """The path's point at arc length s (3,), z = 0."""
        t0 = np.array([math.cos(self.start_yaw_rad), math.sin(self.start_yaw_rad), 0.0])
        n0 = left_normal(self.start_yaw_rad)
        if self.straight:
            return self.start_world_m + s_m * t0
        k = self.curvature_1_m
        return self.start_world_m + (math.sin(k * s_m) * t0 + (1.0 - math.cos(k * s_m)) * n0) / k

    def offset_point(self, s_m: float, lateral_m: float) -> np.ndarray:
        """The point `lateral_m` to the left of the path at s (negative: to the right)."""
        return self.point(s_m) + lateral_m * left_normal(self.heading_rad(s_m))

    def coordinates(self, point_world_m: np.ndarray) -> tuple[float, float]:
        """(s, lateral) of a ground point: the arc length of its foot on the path and its
        distance to the left of it. On an arc, s is taken within half a turn of the
        start's angle about the centre, so it is unique for |k s| < pi."""
        p = np.asarray(point_world_m, dtype=float)[:2] - self.start_world_m[:2]
        t0 = np.array([math.cos(self.start_yaw_rad), math.sin(self.start_yaw_rad)])
        n0 = np.array([-t0[1], t0[0]])
        if self.straight:
            return float(p @ t0), float(p @ n0)
        k = self.curvature_1_m
        radius = 1.0 / k  # signed: > 0 with the centre to the left
        rel = p - radius * n0  # from the centre
        # The start sits at angle -pi/2 (k > 0) about the centre in the (t0, n0) frame.
        angle = math.atan2(rel @ n0 * math.copysign(1.0, k), rel @ t0 * math.copysign(1.0, k))
        swept = math.remainder(angle + math.pi / 2.0, 2.0 * math.pi)
        s = swept / k
        lateral = abs(radius) - math.hypot(*rel)
        return float(s), float(lateral * math.copysign(1.0, k))

    def footstep(self, side: str, s_m: float, spread_m: float) -> Footstep:
        return Footstep(side, self.offset_point(s_m, lateral_sign(side) * spread_m),
                        self.heading_rad(s_m))


def straight_path(x0: float = 0.0) -> WalkPath:
    return WalkPath(np.array([x0, 0.0, 0.0]))


def turning_path(start_world_m: np.ndarray, start_yaw_rad: float, distance_m: float,
                 turn_rad: float) -> WalkPath:
    """The path that turns by `turn_rad` (positive left) over `distance_m` of arc."""
    curvature = turn_rad / distance_m if distance_m > 0 else 0.0
    return WalkPath(np.array([start_world_m[0], start_world_m[1], 0.0]), start_yaw_rad,
                    curvature)


def check_turn(distance_m: float, turn_rad: float, spread_m: float) -> None:
    """Raise ParameterError when a turn of `turn_rad` over `distance_m` makes the feet
    cross: the inner foot's path radius R - spread must keep its sole clear of the path
    (R > spread + FOOT_HALF_WIDTH_M + FOOT_CLEARANCE_M), and the turn stays below half a
    circle (the path's coordinates are unique there)."""
    if turn_rad == 0.0 or distance_m <= 0.0:
        return
    if abs(turn_rad) >= math.pi:
        raise ParameterError(f"turn_deg = {math.degrees(turn_rad):g}: a walk turns by less "
                             "than 180 deg")
    radius = distance_m / abs(turn_rad)
    least = spread_m + FOOT_HALF_WIDTH_M + FOOT_CLEARANCE_M
    if radius <= least:
        raise ParameterError(
            f"turn_deg = {math.degrees(turn_rad):g} over distance {distance_m:g} m is a "
            f"radius of {radius:.3f} m: the feet would cross (the radius must exceed spread "
            f"+ half a foot + clearance = {least:.3f} m; walk farther or turn less)")


def initial_feet(foot_spread: float, x0: float = 0.0) -> dict[str, Footstep]:
    """Where the feet stand before walking: side by side at x0, `foot_spread` off the line."""
    path = straight_path(x0)
    return {side: path.footstep(side, 0.0, foot_spread) for side in ("left", "right")}


def generate_footsteps(distance: float, step_length: float, foot_spread: float,
                       x0: float = 0.0, first_side: str = FIRST_SWING_SIDE,
                       turn_rad: float = 0.0) -> list[Footstep]:
    """The footsteps of a walk of `distance` metres of path (the method's signature, plus
    an optional turn).

    Args:
        distance: arc length the feet travel along the path [m], >= 0.
        step_length: arc length between consecutive footprints [m], > 0.
        foot_spread: lateral distance of each foot from the path [m], > 0.
        x0: x of the feet before walking [m] (side by side, facing +x).
        first_side: the foot that steps first.
        turn_rad: how much the path turns over `distance` [rad], positive to the left.

    Returns:
        Footsteps in order, alternating feet; the last two are side by side at the path's
        end. Empty for distance 0.
    """
    if not distance >= 0:
        raise ParameterError(f"distance = {distance!r} must be >= 0")
    check_turn(distance, turn_rad, foot_spread)
    path = turning_path(np.array([x0, 0.0, 0.0]), 0.0, distance, turn_rad)
    start = {side: path.offset_point(0.0, lateral_sign(side) * foot_spread)
             for side in ("left", "right")}
    return plan_footsteps(start, distance, step_length, foot_spread, first_side, path)


# Feet closer than this to their target need no step [m].
FOOTSTEP_TOLERANCE_M = 1e-3


def plan_footsteps(feet_world_m: dict[str, np.ndarray], goal_s: float, step_length: float,
                   foot_spread: float, first_side: str = FIRST_SWING_SIDE,
                   path: WalkPath | None = None, alternate: bool = False,
                   lateral_step_max_m: float | None = None) -> list[Footstep]:
    """Footsteps from where the feet are to both feet side by side at s = goal_s of `path`
    (the x axis by default, where s = x).

    The walk goes toward the goal (forward or backward along the path). The trailing foot
    steps first, to `step_length` beyond the leading one; feet alternate until a
    footprint reaches the goal, and the other foot then joins it. Feet already level use
    `first_side`, and so does every walk with `alternate` (the other foot steps next
    wherever the feet are: the re-plan after a step that moved to catch the robot,
    walking.balance). Every footprint is `foot_spread` off the path, facing along it; with
    `lateral_step_max_m`, the feet's mid-point comes back to the path from where it is by
    at most that much a step (a walk pushed sideways walks back to its line; at the goal
    it steps in place until it is back).
    """
    if not step_length > 0:
        raise ParameterError(f"step_length = {step_length!r} must be > 0")
    if not foot_spread > 0:
        raise ParameterError(f"foot_spread = {foot_spread!r} must be > 0")
    path = path if path is not None else straight_path()
    tol = FOOTSTEP_TOLERANCE_M
    coords = {side: path.coordinates(feet_world_m[side]) for side in ("left", "right")}
    s = {side: coords[side][0] for side in coords}

    def at_target(side: str, target_s: float) -> bool:
        return (abs(s[side] - target_s) < tol
                and abs(coords[side][1] - lateral_sign(side) * foot_spread) < tol)

    if at_target("left", goal_s) and at_target("right", goal_s):
        return []
    direction = 1.0 if goal_s >= (s["left"] + s["right"]) / 2 else -1.0
    if alternate or abs(s["left"] - s["right"]) < tol:
        side = first_side
    else:
        side = "left" if direction * (s["left"] - s["right"]) < 0 else "right"
    previous_s = s[other_side(side)]
    # The feet's mid-point off the path, brought back by at most lateral_step_max_m a step.
    mid = (coords["left"][1] + coords["right"][1]) / 2 if lateral_step_max_m else 0.0
    most = lateral_step_max_m or 0.0

    def footprint(side: str, target_s: float) -> Footstep:
        nonlocal mid
        mid -= min(max(mid, -most), most)
        return Footstep(side, path.offset_point(target_s, lateral_sign(side) * foot_spread
                                                + mid), path.heading_rad(target_s))

    steps = []
    while True:
        target = previous_s + direction * step_length
        reached = direction * (target - goal_s) >= -tol
        if reached:
            target = goal_s
        steps.append(footprint(side, target))
        if reached:
            other = other_side(side)
            stepped = set()
            while abs(mid) >= tol:  # in place at the goal until back on the line
                steps.append(footprint(other, goal_s))
                stepped.add(other)
                other = other_side(other)
            if other in stepped or not at_target(other, goal_s):
                steps.append(path.footstep(other, goal_s, foot_spread))
            return steps
        s[side] = previous_s = target
        side = other_side(side)

"""Footstep generation: where each foot lands, in order.

A footstep is the world position of the centre of the foot's support rectangle (on the
ground, z = 0) with the foot pointing along +x. Consecutive footprints are `step_length`
apart in x (the usual definition of step length), so a foot travels 2 x step_length per
swing once walking and step_length on the first step; the walk ends with the feet side by
side at x = distance. `plan_footsteps` plans from any stance (re-planning mid-walk, walking
back).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from walking.errors import ParameterError

# The foot that steps first.
FIRST_SWING_SIDE = "right"


def other_side(side: str) -> str:
    return "left" if side == "right" else "right"


def lateral_sign(side: str) -> float:
    """+1 for the left foot (at +y when facing +x), -1 for the right."""
    return 1.0 if side == "left" else -1.0


@dataclass(frozen=True)
class Footstep:
    side: str  # "left" or "right": the foot that lands here
    position_world_m: np.ndarray  # (3,) centre of the support rectangle, z = 0

    @property
    def x(self) -> float:
        return float(self.position_world_m[0])


def initial_feet(foot_spread: float, x0: float = 0.0) -> dict[str, Footstep]:
    """Where the feet stand before walking: side by side at x0, `foot_spread` off the line."""
    return {side: Footstep(side, np.array([x0, lateral_sign(side) * foot_spread, 0.0]))
            for side in ("left", "right")}


def generate_footsteps(distance: float, step_length: float, foot_spread: float,
                       x0: float = 0.0, first_side: str = FIRST_SWING_SIDE) -> list[Footstep]:
    """The footsteps of a straight walk of `distance` metres (the method's signature).

    Args:
        distance: forward travel of the feet [m], >= 0.
        step_length: x distance between consecutive footprints [m], > 0.
        foot_spread: lateral distance of each foot from the walking line [m], > 0.
        x0: x of the feet before walking [m] (side by side).
        first_side: the foot that steps first.

    Returns:
        Footsteps in order, alternating feet; the last two are side by side at
        x0 + distance. Empty for distance 0.
    """
    if not distance >= 0:
        raise ParameterError(f"distance = {distance!r} must be >= 0")
    start = {side: np.array([x0, lateral_sign(side) * foot_spread, 0.0])
             for side in ("left", "right")}
    return plan_footsteps(start, x0 + distance, step_length, foot_spread, first_side)


# Feet closer than this to their target need no step [m].
FOOTSTEP_TOLERANCE_M = 1e-3


def plan_footsteps(feet_world_m: dict[str, np.ndarray], goal_x: float, step_length: float,
                   foot_spread: float, first_side: str = FIRST_SWING_SIDE) -> list[Footstep]:
    """Footsteps from where the feet are to both feet side by side at x = goal_x.

    The walk goes toward the goal (forward or backward). The trailing foot steps first,
    to `step_length` beyond the leading one; feet alternate until a footprint reaches the
    goal, and the other foot then joins it. Feet already level use `first_side`.
    Every footprint is at y = +-foot_spread.
    """
    if not step_length > 0:
        raise ParameterError(f"step_length = {step_length!r} must be > 0")
    if not foot_spread > 0:
        raise ParameterError(f"foot_spread = {foot_spread!r} must be > 0")
    tol = FOOTSTEP_TOLERANCE_M
    x = {s: float(feet_world_m[s][0]) for s in ("left", "right")}

    def at_target(side: str, target_x: float) -> bool:
        return (abs(x[side] - target_x) < tol
                and abs(feet_world_m[side][1] - lateral_sign(side) * foot_spread) < tol)

    if at_target("left", goal_x) and at_target("right", goal_x):
        return []
    direction = 1.0 if goal_x >= (x["left"] + x["right"]) / 2 else -1.0
    if abs(x["left"] - x["right"]) < tol:
        side = first_side
    else:
        side = "left" if direction * (x["left"] - x["right"]) < 0 else "right"
    previous_x = x[other_side(side)]
    steps = []
    while True:
        target = previous_x + direction * step_length
        reached = direction * (target - goal_x) >= -tol
        if reached:
            target = goal_x
        steps.append(Footstep(side, np.array([target, lateral_sign(side) * foot_spread, 0.0])))
        if reached:
            other = other_side(side)
            if not at_target(other, goal_x):
                steps.append(Footstep(other, np.array([goal_x, lateral_sign(other) * foot_spread,
                                                       0.0])))
            return steps
        x[side] = previous_x = target
        side = other_side(side)

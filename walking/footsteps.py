"""Footstep generation: where each foot lands, in order.

A footstep is the world position of the centre of the foot's support rectangle (on the
ground, z = 0) with the foot pointing along +x. Consecutive footprints are `step_length`
apart in x (the usual definition of step length), so a foot travels 2 x step_length per
swing once walking and step_length on the first step; the walk ends with the feet side by
side at x = distance.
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
        x0: x of the feet before walking [m].
        first_side: the foot that steps first.

    Returns:
        Footsteps in order, alternating feet; the last two are side by side at
        x0 + distance. Empty for distance 0.
    """
    if not step_length > 0:
        raise ParameterError(f"step_length = {step_length!r} must be > 0")
    if not foot_spread > 0:
        raise ParameterError(f"foot_spread = {foot_spread!r} must be > 0")
    if not distance >= 0:
        raise ParameterError(f"distance = {distance!r} must be >= 0")
    if distance == 0:
        return []
    # Footprints at step_length, 2 step_length, ... strictly before the end (a remainder
    # shorter than 1 mm would be a pointless shuffle), then the end for both feet.
    n_inner = int(np.ceil(distance / step_length - 1e-3)) - 1
    xs = [x0 + step_length * (k + 1) for k in range(max(n_inner, 0))]
    xs += [x0 + distance, x0 + distance]
    steps = []
    side = first_side
    for x in xs:
        steps.append(Footstep(side, np.array([x, lateral_sign(side) * foot_spread, 0.0])))
        side = other_side(side)
    return steps

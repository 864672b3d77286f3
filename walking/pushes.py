"""Push recovery: how hard a push on the pelvis can the controller take?

A push is an impulse [N s] on the pelvis spread over walking.params.PUSH_DURATION_S. The
largest survived impulse is found by bisection; a push counts as survived when no fall
follows within SURVIVE_WINDOW_S. A direction is a name of DIRECTIONS or an angle in the
ground plane [deg] (0 = +x, 90 = +y, as the CLI's --push).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from walking.params import WalkParams
from walking.walker import Walker

# A push is survived when no fall follows within this window (standing: the robot is
# back at rest; walking: the next two or more steps are taken).
SURVIVE_WINDOW_S = 3.0
BISECTION_STEPS = 7
MAX_IMPULSE_NS = 30.0  # 1.1 m/s for the 28 kg robot: far beyond recovery
DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0),
              "right": (0.0, -1.0)}


def direction_vector(direction: str | float) -> tuple[float, float]:
    """The unit vector (x, y) of a DIRECTIONS name or an angle [deg]."""
    if isinstance(direction, str):
        return DIRECTIONS[direction]
    a = math.radians(float(direction))
    return math.cos(a), math.sin(a)


@dataclass(frozen=True)
class PushOutcome:
    impulse_ns: float
    direction: str | float
    fell: bool
    fall_time_after_push_s: float | None
    reason: str


def try_push(params: WalkParams, impulse_ns: float, direction: str | float,
             push_time_s: float, walker: Walker | None = None,
             window_s: float = SURVIVE_WINDOW_S) -> PushOutcome:
    """Run `params` from the start, push at `push_time_s`, and see whether it falls
    within `window_s`."""
    w = walker or Walker(params, log=False)
    w.reset(params)
    dx, dy = direction_vector(direction)
    while w.time_s < push_time_s - 1e-9 and not w.finished:
        w.tick()
    w.push(np.array([dx, dy, 0.0]) * impulse_ns)
    end = w.time_s + window_s
    while w.time_s < end and not (w.fell or w.fault):
        w.tick()
    after = (w.fall_time_s - push_time_s) if w.fall_time_s is not None else None
    return PushOutcome(impulse_ns, direction, w.fell or bool(w.fault), after,
                       w.fall_reason or w.fault)


def largest_survived(params: WalkParams, direction: str | float, push_time_s: float,
                     walker: Walker | None = None, max_impulse_ns: float = MAX_IMPULSE_NS,
                     steps: int = BISECTION_STEPS, window_s: float = SURVIVE_WINDOW_S
                     ) -> tuple[float, PushOutcome]:
    """Bisection on the impulse over [0, max_impulse_ns] in `steps` halvings: (largest
    survived [N s], the first failing outcome)."""
    w = walker or Walker(params, log=False)
    lo, hi = 0.0, max_impulse_ns
    failing = try_push(params, hi, direction, push_time_s, w, window_s)
    if not failing.fell:
        return hi, failing
    for _ in range(steps):
        mid = (lo + hi) / 2
        outcome = try_push(params, mid, direction, push_time_s, w, window_s)
        if outcome.fell:
            hi, failing = mid, outcome
        else:
            lo = mid
    return lo, failing

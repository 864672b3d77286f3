"""Exercise 3: friction and the pyramids."""

from __future__ import annotations

import math

from walking.exercises import runs
from walking.exercises.core import (
    ANSWER_GAIT,
    CheckResult,
    Exercise,
    Progress,
    at_most,
)
from walking.params import WalkParams

FLOOR_FRICTION = 0.1  # the floor's Coulomb friction in DART (the check sets it)
DISTANCE_M = 0.1  # the walk the check runs
MAX_SLIP_M = 0.002  # a stance foot's travel during one single support, at most

STATEMENT = f"""
The floor is polished: DART's ground friction is {FLOOR_FRICTION:g} (the check sets it,
whatever the sliders say). The QP does not know the floor: it keeps each contact force
inside a linearized cone of its own `mu`, a pyramid whose faces have slope mu / sqrt 2
(cone inner: the pyramid inside the round cone of mu) or mu (cone outer: around it, its
edges at mu sqrt 2).

Make the QP's pyramid a safe model of this floor (every force it allows is inside the
floor's round cone of {FLOOR_FRICTION:g}), and choose a gait whose plan needs no more
friction than the pyramid's faces allow (the feasibility check's |F_xy| / F_z over the
first {runs.CHECK_PLAN_STEPS} steps). Then it must walk {DISTANCE_M:g} m on that floor and end
walked, with no stance foot sliding more than {MAX_SLIP_M * 1000:g} mm in a single support.

Helps: Gait tab (mu, cone, the timing); the pyramids' colours in the scene (slip ratio);
the Plan tab's friction line; `python -m walking --ground-friction 0.1 --mu ...`.
"""


def pyramid_edge_slope(params: WalkParams) -> float:
    """The slope |f_t| / f_n of the pyramid's edges: the most friction the QP may ask
    for, in the diagonal directions (inner: mu, outer: mu sqrt 2)."""
    return params.mu if params.cone == "inner" else params.mu * math.sqrt(2.0)


def check(params: WalkParams, progress: Progress) -> CheckResult:
    params = params.replace(ground_friction=FLOOR_FRICTION, distance=DISTANCE_M)
    result = CheckResult("friction").add(
        at_most("the QP pyramid's edge slope |f_t| / f_n", pyramid_edge_slope(params),
                FLOOR_FRICTION))
    if runs.stop_if_failing(result, "the feasibility check and the walk"):
        return result
    report = runs.feasibility(params, progress)
    result.add(at_most("friction the plan needs, |F_xy| / F_z", report.max_friction_ratio,
                       params.cone_mu))
    if runs.stop_if_failing(result, "the walk"):
        return result
    walker = runs.walk(params, progress)
    return result.add(
        runs.outcome(walker),
        at_most("a stance foot's slide in one single support, worst",
                runs.stance_slip_m(walker.log.arrays()) * 1000, MAX_SLIP_M * 1000, "mm"))


EXERCISE = Exercise(
    id="friction", number=3, title="A polished floor: friction and the pyramids",
    concept="friction and the linearized cones", statement=STATEMENT, answer=ANSWER_GAIT,
    check=check, start_preset="classroom")

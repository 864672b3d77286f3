"""Exercise 9: a CoM planner of your own (zmp-planner)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from walking.exercises import runs
from walking.exercises.answers import answer_function, made
from walking.exercises.core import (
    ANSWER_FILE,
    BadAnswer,
    CheckResult,
    Exercise,
    Progress,
    at_most,
)
from walking.presets import PRESETS

if TYPE_CHECKING:
    from walking.com_planners import CoMPlanner

T_DSP_S = 0.2
MAX_ZMP_OUTSIDE_M = 0.005
PARAMS = PRESETS["classroom"].replace(t_dsp=T_DSP_S, distance=0.2)
SIGNATURE = "make_planner()"

STATEMENT = f"""
Write a CoM planner whose plan keeps the ZMP inside the feet on the classroom geometry at
T_DSP = {T_DSP_S:g} s: there the method's cubic asks for a ZMP 0.74 m outside them.

Hand in a Python file defining `{SIGNATURE}`, which returns a
`walking.com_planners.CoMPlanner` of your own (not one that ships: write its phase_plan).
The check runs the feasibility check of your planner's plan on the classroom gait at
T_DSP = {T_DSP_S:g} s over its first {runs.CHECK_PLAN_STEPS} steps, then walks that gait
{PARAMS.distance:g} m with your planner: PASS when the ZMP is at most
{MAX_ZMP_OUTSIDE_M * 1000:g} mm outside the support polygon and the walk ends walked.

Helps: README, "A CoM planner of your own" (PlanContext, the Lowered example);
examples/custom_planner.py; walking/com_planners.py (how the method's and the preview
planner are written); the Plan tab.
"""

TEMPLATE = '''"""hand_in.py for zmp-planner: make_planner() returns the walk's CoM planner."""
from walking.com_planners import CoMPlanner, HermitePlanner


class MyPlanner(CoMPlanner):
    name = "mine"

    def __init__(self):
        self.method = HermitePlanner()

    def phase_plan(self, ctx):
        # TODO: a plan whose ZMP, c - (c_z / g) c_ddot, stays on the feet at T_DSP = 0.2 s
        return self.method.phase_plan(ctx)


def make_planner():
    return MyPlanner()
'''


def _planner(path: str) -> CoMPlanner:
    from walking.com_planners import CoMPlanner, HermitePlanner, ZMPPreviewPlanner

    shipped = (HermitePlanner, ZMPPreviewPlanner)  # the planners that ship are no answer
    make_planner = answer_function(path, "make_planner", SIGNATURE)
    planner = made(path, make_planner, SIGNATURE, CoMPlanner)
    if type(planner) in shipped:
        raise BadAnswer(f"{SIGNATURE} returned the shipped {type(planner).__name__}: the "
                        "exercise asks for a planner of your own")
    return planner


def check(path: str, progress: Progress) -> CheckResult:
    result = CheckResult("zmp-planner")
    report = runs.feasibility(PARAMS, progress, com_planner=_planner(path))
    result.add(at_most("the plan's ZMP outside the support polygon",
                       report.max_zmp_outside_m * 1000, MAX_ZMP_OUTSIDE_M * 1000, "mm"))
    if runs.stop_if_failing(result, "the walk"):
        return result
    # A fresh planner for the walk: a planner may keep what it planned last.
    return result.add(runs.outcome(runs.walk(PARAMS, progress, com_planner=_planner(path))))


EXERCISE = Exercise(
    id="zmp-planner", number=9, title="A CoM planner of your own: the ZMP on the feet",
    concept="a CoM planner of your own", statement=STATEMENT, answer=ANSWER_FILE,
    check=check, template=TEMPLATE)

"""Exercise 2: the CoM plan's timing and the ZMP (the method's cubic)."""

from __future__ import annotations

from walking.exercises import runs
from walking.exercises.core import (
    ANSWER_GAIT,
    CheckResult,
    Exercise,
    Progress,
    at_most,
    equals,
)
from walking.params import WalkParams

DISTANCE_M = 0.2  # the walk whose plan is checked
MAX_T_DSP_S = 0.5  # the double support must be this short, at most
MAX_ZMP_OUTSIDE_M = 0.002  # the plan's ZMP this far outside the support polygon, at most

STATEMENT = f"""
The method moves the CoM in each double support with one rest-to-rest cubic: a shift d
in T_DSP peaks at 6 d / T_DSP^2, and the ZMP the plan asks for, p = c - (c_z / g) c_ddot,
leaves the CoM by c_z / g times that. At T_DSP = 0.7 s the classroom gait's plan already
puts it 7 mm outside the feet (the classroom preset takes 0.75 s, whose plan passes).

With the method's planner (com_planner hermite) and T_DSP at most {MAX_T_DSP_S:g} s, make
the plan keep its ZMP within {MAX_ZMP_OUTSIDE_M * 1000:g} mm of the support polygon over the
first {DISTANCE_M:g} m (the feasibility check, over its first {runs.CHECK_PLAN_STEPS} steps).
Which of d, T_DSP and c_z can you still move, and what does each cost in single support?

Helps: the Plan tab (the ZMP excursion, recomputed when the gait changes while paused);
the orange pin in the scene; `python -m walking --t-dsp 0.5 ...` prints the same check.
"""


def check(params: WalkParams, progress: Progress) -> CheckResult:
    result = CheckResult("dsp-timing").add(
        equals("CoM planner", params.com_planner, "hermite"),
        at_most("T_DSP", params.t_dsp, MAX_T_DSP_S, "s"))
    if runs.stop_if_failing(result, "the feasibility check"):
        return result
    report = runs.feasibility(params.replace(distance=DISTANCE_M), progress)
    return result.add(
        at_most("the plan's ZMP outside the support polygon", report.max_zmp_outside_m * 1000,
                MAX_ZMP_OUTSIDE_M * 1000, "mm"))


EXERCISE = Exercise(
    id="dsp-timing", number=2, title="A quick double support: the cubic and the ZMP",
    concept="the CoM plan's timing and the ZMP", statement=STATEMENT, answer=ANSWER_GAIT,
    check=check, start_preset="classroom")

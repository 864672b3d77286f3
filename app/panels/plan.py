"""The plan panel: is the gait on the sliders possible for iCub (walking.feasibility,
computed in the sim process whenever the gait changes and the walk is paused), and one
swing under both mid-point rules side by side (position, velocity, acceleration)."""

from __future__ import annotations

import numpy as np
import viser

from app.panels.plots import BLUE, ORANGE
from app.protocol import PLAN_CHECK_MAX_STEPS, PlanLesson, RunnerState
from walking.params import SWING_RULES

SWING_CHART_HEIGHT_PX = 140
SWING_QUANTITIES = (("position", "m"), ("velocity", "m/s"), ("acceleration", "m/s^2"))
AXIS_COLORS = {"x": BLUE, "z": ORANGE}


def feasibility_text(state: RunnerState) -> str:
    plan = state.plan
    if plan is None:
        return "*computing the plan's check...*"
    head = ("**The plan is possible:** tracking it exactly meets every requirement."
            if plan.feasible else
            "**The plan is not possible as drawn:** tracking it exactly would break "
            "what is marked ✗; the controller must deviate from it.")
    if not state.plan_current:
        head += ("  \n*For the gait before your last change; it is checked again once the "
                 "walk is paused.*")
    rows = ["| | requirement | the plan needs |", "| --- | --- | --- |"]
    rows += [f"| {'✓' if ok else '✗'} | {table_cell(name)} | {table_cell(numbers)} |"
             for name, ok, numbers in plan.checks]
    return head + "\n\n" + "\n".join(rows)


def table_cell(text: str) -> str:
    """`text` as one cell of a Markdown table: its pipes (as in |F_xy|) escaped, which
    would otherwise end the cell, and no line break."""
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


class PlanPanel:
    def __init__(self, gui: viser.GuiApi) -> None:
        gui.add_markdown("*Recomputed when the gait changes (while paused), over the "
                         f"walk's first {PLAN_CHECK_MAX_STEPS} steps: the inverse-dynamics "
                         "check `python -m walking` prints.*")
        self.verdict = gui.add_markdown("*computing the plan's check...*")
        gui.add_markdown("**Swing rules side by side** (one swing: 2 x step length forward, "
                         "apex at swing height; the rule in use is marked). x blue, z "
                         "orange.")
        self.charts: dict[tuple[str, str], viser.GuiUplotHandle] = {}
        self._titles: dict[str, viser.GuiMarkdownHandle] = {}
        for rule in SWING_RULES:
            self._titles[rule] = gui.add_markdown(rule)
            for quantity, unit in SWING_QUANTITIES:
                self.charts[rule, quantity] = gui.add_uplot(
                    (np.zeros(2), np.zeros(2), np.zeros(2)),
                    ({"label": "t [s]"},
                     {"label": "x", "stroke": AXIS_COLORS["x"], "width": 1.5},
                     {"label": "z", "stroke": AXIS_COLORS["z"], "width": 1.5}),
                    title=f"{quantity} [{unit}]", height=SWING_CHART_HEIGHT_PX,
                    scales={"x": {"time": False}})
        self._shown: PlanLesson | None = None
        self._verdict_text = ""

    def update(self, state: RunnerState) -> None:
        text = feasibility_text(state)
        if text != self._verdict_text:
            self.verdict.content = self._verdict_text = text
        plan = state.plan
        if plan is None or plan is self._shown:
            return
        self._shown = plan
        for rule in SWING_RULES:
            in_use = rule == plan.rule_in_use
            self._titles[rule].content = (f"**{rule} (in use)**" if in_use else
                                          f"{rule} (not in use)")
            for k, (quantity, _unit) in enumerate(SWING_QUANTITIES):
                curve = plan.swing[rule][k]
                self.charts[rule, quantity].data = (plan.swing_t_s, curve[:, 0], curve[:, 2])

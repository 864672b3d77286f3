"""The QP panel: the controller's inner state after the last tick, as the sim process
published it (walking.observe.QPView)."""

from __future__ import annotations

import time

import viser

from app.protocol import RunnerState

QP_PANEL_PERIOD_S = 0.2  # the text is rewritten at most this often
CONTROLLER_NAMES = {("left", "right"): "both feet (controller)", ("left",): "left foot "
                    "(controllerL)", ("right",): "right foot (controllerR)"}
KIND_NAMES = {"friction": "friction faces", "torque": "torque limits", "joint": "joint limits"}


def qp_text(state: RunnerState) -> str:
    snap = state.snapshot
    qp = snap.qp
    controller = CONTROLLER_NAMES.get(qp.controller, ", ".join(qp.controller))
    lines = [f"**Status:** {qp.status}, {qp.iterations} iterations, "
             f"{qp.solve_time_us:.0f} us  ",
             f"**Controller:** {controller}", "",
             "| task | weighted residual w \\|\\|J dv - a\\|\\|^2 |", "| --- | --- |"]
    lines += [f"| {name.replace('_', ' ')} | {value:.3g} |"
              for name, value in qp.residuals.items()]
    lines += ["", "| constraints at a bound | count |", "| --- | --- |"]
    lines += [f"| {KIND_NAMES[kind]} | {qp.active[kind]} of {qp.rows[kind]} |"
              for kind in KIND_NAMES]
    at_torque = ", ".join(snap.joints_at_torque_limit) or "none"
    at_position = ", ".join(snap.joints_at_position_limit) or "none"
    lines += ["", f"**At the torque limit** (red on the robot): {at_torque}  ",
              f"**At the position limit** (orange): {at_position}"]
    return "\n".join(lines)


class QPPanel:
    def __init__(self, gui: viser.GuiApi) -> None:
        self.text = gui.add_markdown("*the QP has not run yet*")
        self._last_s = -1.0

    def update(self, state: RunnerState) -> None:
        now = time.perf_counter()
        if now - self._last_s < QP_PANEL_PERIOD_S:
            return
        self._last_s = now
        content = qp_text(state)
        if content != self.text.content:
            self.text.content = content

"""The QP panel: the controller's inner state after the last tick, as the sim process
published it (walking.observe.QPView)."""

from __future__ import annotations

import time

import numpy as np
import viser

from app.protocol import RunnerState
from walking.observe import NO_NORMAL_FORCE_N
from walking.snapshot import Snapshot

QP_PANEL_PERIOD_S = 0.2  # the text is rewritten at most this often
CONTROLLER_NAMES = {("left", "right"): "both feet (controller)", ("left",): "left foot "
                    "(controllerL)", ("right",): "right foot (controllerR)"}
KIND_NAMES = {"friction": "friction faces", "torque": "torque limits", "joint": "joint limits"}


# A contact point with less force than this [N] is left out of the panel's contact line.
CONTACT_LINE_MIN_N = 1.0


def contact_lines(snap: Snapshot) -> list[str]:
    """The friction the QP assumes against the ground's, and DART's contacts of the last
    step: the worst |f_t| / f_n of a loaded contact and any friction at contacts that
    carry no normal force (forces on the robot, flat ground: f_n = f_z)."""
    p = snap.params
    lines = [f"**Friction:** the QP's cones assume mu = {p.mu:.2f} ({p.cone} pyramid, faces "
             f"at {snap.mu_tilde:.2f}); DART's ground has {p.ground_friction:.2f} "
             f"({p.contact_solver} solver)  "]
    if p.mu > p.ground_friction:
        lines.append("**The controller assumes more friction than the ground has.**  ")
    forces = np.asarray(snap.contact_forces, float).reshape(-1, 3)
    forces = forces[np.linalg.norm(forces, axis=1) > CONTACT_LINE_MIN_N]
    normal = forces[:, 2]
    friction = np.hypot(forces[:, 0], forces[:, 1])
    loaded = normal > NO_NORMAL_FORCE_N
    if not len(forces) or snap.t == 0.0:
        lines.append("**DART's contacts now:** none")
        return lines
    worst = float((friction[loaded] / normal[loaded]).max()) if loaded.any() else 0.0
    beyond = " (beyond the ground's cone)" if worst > p.ground_friction * (1 + 1e-9) else ""
    text = (f"**DART's contacts now:** {int(loaded.sum())} loaded, worst |f_t| / f_n "
            f"{worst:.2f}{beyond}; friction without normal force: ")
    unloaded = ~loaded
    text += (f"{int(unloaded.sum())} contacts, {friction[unloaded].sum():.1f} N"
             if unloaded.any() else "none")
    lines.append(text)
    return lines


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
              f"**At the position limit** (orange): {at_position}", ""]
    lines += contact_lines(snap)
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

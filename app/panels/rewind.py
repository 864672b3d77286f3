"""The Walk tab's timeline: rewind to any moment of the kept window, step through it, and
branch from there (the sim process's side is app.rewind).

Each control only submits a command; the sim process clamps a time outside the window
and refuses a branch it cannot make now (a push being applied, a download being built),
each with a notice. The slider's range follows the window (`Timeline`), moved at most
every RANGE_UPDATE_S of sim time so that it does not creep under a dragging hand.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import viser

from app.protocol import Branch, Command, ForgetBranch, RunnerState, ShowMoment, Timeline
from app.rewind import CHECKPOINT_EVERY_S, REWIND_WINDOW_S, SLIDER_AHEAD_S

STEP_S = CHECKPOINT_EVERY_S  # the step buttons move by one checkpoint's spacing
RANGE_MIN_S = 1.0  # the slider spans at least this much, so it is usable at t = 0
RANGE_UPDATE_S = SLIDER_AHEAD_S
SLIDER_STEP_S = 0.001  # one control tick


class RewindPanel:
    """The timeline slider, the step buttons, Branch from here and Forget branch.

    Args:
        gui: where the widgets go (inside the Walk tab's folder).
        submit: queues a command to the sim process.
        guard: wraps a callback (app.error_log.guarded: errors become notices).
    """

    def __init__(self, gui: viser.GuiApi, submit: Callable[[Command], int],
                 guard: Callable[[str, Callable[..., Any]], Callable[..., None]]) -> None:
        self._submit = submit
        gui.add_markdown(
            f"*Drag the timeline, or step, to see any moment of the last "
            f"{REWIND_WINDOW_S:g} s as it was (the walk pauses). **Branch from here** goes "
            "back to that moment and walks on with what the sliders say now; the first "
            "future stays drawn faded, in the scene and in Plots, until Reset or Forget "
            "branch.*")
        self.slider = gui.add_slider(
            "timeline t [s]", 0.0, RANGE_MIN_S, SLIDER_STEP_S, 0.0,
            hint=f"a moment of the walk: the kept window (checkpoints every "
            f"{CHECKPOINT_EVERY_S:g} s, the last {REWIND_WINDOW_S:g} s)")
        self.back = gui.add_button(f"Back {STEP_S:g} s", icon=viser.Icon.PLAYER_SKIP_BACK)
        self.forward = gui.add_button(f"Forward {STEP_S:g} s",
                                      icon=viser.Icon.PLAYER_SKIP_FORWARD)
        self.branch = gui.add_button("Branch from here", icon=viser.Icon.GIT_BRANCH,
                                     color="orange",
                                     hint="restore the checkpoint at (or just before) the "
                                     "timeline's time and walk on with the sliders' values")
        self.forget = gui.add_button("Forget branch", icon=viser.Icon.TRASH,
                                     hint="stop drawing the abandoned future")
        self._timeline: Timeline | None = None
        self.slider.on_update(guard("timeline", lambda _e: self._show(self.slider.value)))
        self.back.on_click(guard("rewind back", lambda _e: self._step(-STEP_S)))
        self.forward.on_click(guard("rewind forward", lambda _e: self._step(STEP_S)))
        self.branch.on_click(guard("branch", lambda _e: self._branch()))
        self.forget.on_click(guard("forget branch", lambda _e: submit(ForgetBranch())))

    def _show(self, raw: Any) -> None:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
            return  # viser's slider sends numbers; the sim process checks again
        t = min(max(float(raw), self.slider.min), self.slider.max)
        if t != raw:  # out of the slider's range: clamped, and every page shown so at once
            self.slider.value = t  # (an assignment runs no guarded callback)
        self._submit(ShowMoment(t))

    def _step(self, delta_s: float) -> None:
        tl = self._timeline
        if tl is None:
            return
        base = tl.viewing_s if tl.viewing_s is not None else tl.end_s
        t = min(max(base + delta_s, tl.start_s), tl.end_s)
        self.slider.value = t  # (an assignment runs no guarded callback)
        self._submit(ShowMoment(t))

    def _branch(self) -> None:
        tl = self._timeline
        t = tl.viewing_s if tl is not None and tl.viewing_s is not None else self.slider.value
        self._submit(Branch(float(t)))

    def update(self, state: RunnerState) -> None:
        tl = state.timeline
        self._timeline = tl
        if tl is None:
            return
        lo, hi = tl.start_s, max(tl.end_s, tl.start_s + RANGE_MIN_S)
        top = self.slider.max
        if abs(self.slider.min - lo) > RANGE_UPDATE_S or hi > top or \
                hi < top - 2 * RANGE_UPDATE_S:
            # The end a little ahead of the walk (app.rewind shows its last moment there).
            self.slider.min, self.slider.max = lo, hi + RANGE_UPDATE_S

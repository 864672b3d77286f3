"""Rewind and branch, in the sim process: checkpoints of the walk kept over the window the
app logs, the moments shown from the log, branches from a checkpoint.

- Before each tick that reaches CHECKPOINT_EVERY_S of sim time since the last one, the
  walker's checkpoint (walking.checkpoint) goes into a ring that keeps REWIND_WINDOW_S of
  them (its memory is bounded and reported: `Timeline.checkpoint_bytes`). The ring's
  window lies inside the log's (the sim loop keeps at least APP_LOG_KEEP_TICKS rows).
- `show(t)`: the moment at sim time t, drawn as replay.html draws a frame
  (view.replay.frame_snapshots: the robot posed from DART's logged state, the footprints
  of the plan as it was then, the phase's logged plans, the markers); the walk is paused.
- `branch(t)`: the checkpoint at or before t is restored (the log is cut back to it) and
  the walk goes on from there with the parameters the sliders show now. The future it
  leaves is kept, subsampled from the log, as the abandoned one (`AbandonedFuture`),
  drawn faded until the next Reset or "Forget branch".
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.export import APP_LOG_KEEP_TICKS
from app.protocol import AbandonedFuture, Timeline
from walking import model as M
from walking.checkpoint import CheckpointRing
from walking.errors import WalkingError
from walking.params import TIME_STEP_S, WalkParams
from walking.snapshot import Snapshot

if TYPE_CHECKING:
    from collections.abc import Callable

    from walking.walker import Walker

CHECKPOINT_EVERY_S = 0.1  # sim time between two kept checkpoints
REWIND_WINDOW_S = APP_LOG_KEEP_TICKS * TIME_STEP_S  # 50 s: always inside the log
ABANDONED_EVERY_TICKS = 10  # the abandoned future's paths, one point every 10 ms
TIME_EPS_S = 1e-9
# The timeline's slider reaches this far past the walk's last moment (so it need not be
# moved at every tick); a time there shows the last moment without a notice.
SLIDER_AHEAD_S = 0.5
OUTCOME_WORDS = {"fell": " (it fell)", "walked": " (it ended standing)",
                 "fault": " (the controller stopped it)", "stopped": " (it was stopped)"}


class Rewind:
    """The sim process's checkpoints and branches (module docstring). `notice(level,
    text)` tells the page."""

    def __init__(self, notice: Callable[[str, str], None]) -> None:
        self._notice = notice
        self.ring = CheckpointRing(REWIND_WINDOW_S, CHECKPOINT_EVERY_S)
        self._walk_id = ""
        self.branch_count = 0
        self.branched_at_s: float | None = None
        self.viewing_s: float | None = None
        self.moment: Snapshot | None = None
        self.abandoned: AbandonedFuture | None = None

    # ------------------------------------------------------------------ checkpoints
    def before_tick(self, w: Walker) -> None:
        """Keep a checkpoint if one is due (a new walk, after a Reset, starts a new
        ring)."""
        if w.walk_id != self._walk_id:
            self.ring.clear()
            self._walk_id = w.walk_id
        if self.ring.due(w.time_s) and not w.finished:
            self.ring.add(w.checkpoint())

    def reset(self) -> None:
        """A Reset: no checkpoints, no branch, nothing abandoned."""
        self.ring.clear()
        self.branch_count = 0
        self.branched_at_s = None
        self.abandoned = None
        self.live()

    def live(self) -> None:
        """Back to showing the live walk."""
        self.viewing_s = None
        self.moment = None

    def timeline(self, w: Walker) -> Timeline:
        window = self.ring.window_s
        return Timeline(window[0] if window else w.time_s, w.time_s, len(self.ring),
                        self.ring.nbytes, self.branch_count, self.branched_at_s,
                        self.viewing_s, self.abandoned is not None)

    # ------------------------------------------------------------------ a moment
    def show(self, w: Walker, t_s: float) -> None:
        """Show the moment at `t_s` (clamped into the window, with a notice)."""
        if not np.isfinite(t_s):
            self._notice("warning", f"rewind to {t_s!r} s refused: not a time")
            return
        window = self.ring.window_s
        log = w.log.arrays()
        if window is None or len(log["t"]) == 0:
            self._notice("warning", "nothing to rewind to yet: walk first")
            return
        start, end = window[0], float(log["t"][-1])
        if not start - TIME_EPS_S <= t_s <= end + SLIDER_AHEAD_S + TIME_EPS_S:
            shown = min(max(t_s, start), end)
            self._notice("warning", f"t = {t_s:.3f} s is outside the rewind window "
                         f"[{start:.2f}, {end:.2f}] s (checkpoints are kept for the last "
                         f"{REWIND_WINDOW_S:g} s): showing t = {shown:.3f} s")
            t_s = shown
        from view.replay import ReplaySource, frame_snapshots  # the sim process's, not the app's

        row = min(int(np.searchsorted(log["t"], t_s - TIME_EPS_S)), len(log["t"]) - 1)
        ck = self.ring.at_or_before(float(log["t"][row]))
        footsteps = tuple(ck.parts["plan"]["footsteps"]) if ck else tuple(w.footsteps)
        source = ReplaySource(log, footsteps, w.snapshot(), _steps_before_log(w, log))
        self.moment = next(frame_snapshots(source, np.array([row]), w.robot))
        self.viewing_s = float(log["t"][row])

    # ------------------------------------------------------------------ a branch
    def branch(self, w: Walker, t_s: float, params: WalkParams, exporting: bool) -> bool:
        """Restore the checkpoint at or before `t_s`, apply `params`, keep the abandoned
        future; False (with a notice) when it cannot be done now."""
        if exporting:
            self._notice("warning", "a download is being built from this walk's log: "
                         "branch once it is ready")
            return False
        if w.push_in_flight:
            self._notice("warning", "a push is being applied: branch once it has ended "
                         "(a few tens of ms of sim time)")
            return False
        if not np.isfinite(t_s):
            self._notice("warning", f"branch at {t_s!r} s refused: not a time")
            return False
        ck = self.ring.at_or_before(t_s)
        if ck is None:
            window = self.ring.window_s
            self._notice("warning", "nothing to branch from yet: walk first" if window is None
                         else f"t = {t_s:.3f} s is before the rewind window "
                         f"[{window[0]:.2f}, {window[1]:.2f}] s: no checkpoint there")
            return False
        abandoned = _abandoned_future(w, ck.ticks, ck.time_s, self.branch_count + 1)
        w.restore(ck)
        self.ring.drop_after(ck.time_s)
        try:
            w.set_params(params)
        except WalkingError as err:
            self._notice("error", f"parameters not applied to the branch: {err}")
        self.branch_count += 1
        self.branched_at_s = ck.time_s
        self.abandoned = abandoned
        self.live()
        self._notice("info", f"branch {self.branch_count} from t = {ck.time_s:.2f} s with "
                     "the parameters the sliders show; the first future is drawn faded"
                     + OUTCOME_WORDS.get(abandoned.outcome, ""))
        return True

    def forget(self) -> None:
        self.abandoned = None
        self._notice("info", "abandoned future forgotten")


def _steps_before_log(w: Walker, log: dict[str, np.ndarray]) -> int:
    """Swings completed before the log's first row (a log trimmed at its front): the
    plan's swings so far less those that ended within the log."""
    phase = np.asarray(log["phase"])
    starts = np.flatnonzero(phase[1:] != phase[:-1]) + 1
    ended_in_log = sum(1 for k in starts if str(phase[k - 1]).startswith("ssp"))
    return max(0, w.plan.steps_done - ended_in_log)


def _abandoned_future(w: Walker, from_tick: int, from_s: float, branch: int
                      ) -> AbandonedFuture:
    """The log's rows from tick `from_tick` on, subsampled (ABANDONED_EVERY_TICKS)."""
    log = w.log.arrays()
    first = max(0, from_tick - (w.ticks - len(w.log)))
    rows = np.arange(first, len(log["t"]), ABANDONED_EVERY_TICKS)
    if len(rows) and rows[-1] != len(log["t"]) - 1:
        rows = np.append(rows, len(log["t"]) - 1)
    return AbandonedFuture(branch, from_s, np.array(log["t"][rows]), np.array(log["com"][rows]),
                           {s: np.array(log[s][rows]) for s in M.SIDES}, w.outcome)

"""Pacing of the sim loop: how many control ticks are due now at the chosen speed, and
the real-time factor measured over the last RATE_WINDOW_S.

The loop runs ticks in chunks of at most CHUNK_WALL_S of wall time, paced to the speed
(sim seconds per wall second, `app.protocol.Speed.factor`; infinite: as fast as
possible), and looks for commands between chunks. Pure bookkeeping of two clocks: no
walker here, so it is tested without a simulation.
"""

from __future__ import annotations

import collections
import math

from walking.params import TIME_STEP_S

CHUNK_WALL_S = 0.02  # longest run of ticks before the sim loop looks for commands
IDLE_POLL_S = 0.02  # how long a paused sim loop waits for a command
MAX_LAG_S = 0.1  # further behind real time than this, the sim stops trying to catch up
RATE_WINDOW_S = 1.0  # window of the measured real-time factor


class Pacer:
    """Sim time against wall time since the last anchor (a start, a new speed)."""

    def __init__(self) -> None:
        self._anchor_wall_s = 0.0
        self._anchor_sim_s = 0.0
        self._samples: collections.deque[tuple[float, float]] = collections.deque()

    def reanchor(self, wall_s: float, sim_s: float) -> None:
        """Pace from (wall_s, sim_s) on, and measure the rate afresh."""
        self._anchor_wall_s, self._anchor_sim_s = wall_s, sim_s
        self._samples.clear()

    def ticks_due(self, factor: float, wall_s: float, sim_s: float) -> float:
        """Ticks to run now to keep sim time at `factor` x wall time since the anchor
        (inf at an infinite factor). More than MAX_LAG_S behind, it re-anchors instead
        of catching up."""
        if not math.isfinite(factor):
            return math.inf
        lag_s = self._anchor_sim_s + factor * (wall_s - self._anchor_wall_s) - sim_s
        if lag_s > MAX_LAG_S:  # too slow for this speed: stop trying to catch up
            self._anchor_wall_s, self._anchor_sim_s = wall_s, sim_s
            lag_s = 0.0
        return float(int(lag_s / TIME_STEP_S))

    @staticmethod
    def wait_s(factor: float) -> float:
        """How long to sleep when no tick is due yet."""
        return min(TIME_STEP_S / factor, IDLE_POLL_S)

    def record(self, wall_s: float, sim_s: float) -> None:
        """A sample of both clocks, after a chunk of ticks."""
        self._samples.append((wall_s, sim_s))
        while self._samples and wall_s - self._samples[0][0] > RATE_WINDOW_S:
            self._samples.popleft()

    def real_time_factor(self) -> float:
        """Sim seconds per wall second over the last RATE_WINDOW_S (0 until measured)."""
        if len(self._samples) < 2:
            return 0.0
        (wall0, sim0), (wall1, sim1) = self._samples[0], self._samples[-1]
        return (sim1 - sim0) / (wall1 - wall0) if wall1 > wall0 else 0.0

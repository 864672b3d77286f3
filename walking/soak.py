"""A long continuous walk, back and forth, for soak testing (memory, threads, falls).

Used by `benchmarks/soak.py` (30 minutes, figures in the README) and by a short test.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from walking.params import WalkParams
from walking.walker import Walker

# Timing history kept while soaking: enough for medians, bounded in memory.
SOAK_HISTORY_TICKS = 20_000


def rss_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


@dataclass
class SoakResult:
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    walks_completed: int = 0
    fell: bool = False
    fall_reason: str = ""
    rss_after_warmup_mb: float = float("nan")
    rss_end_mb: float = float("nan")
    rss_max_mb: float = float("nan")
    threads_start: int = 0
    threads_end: int = 0
    samples: list[tuple[float, float]] = field(default_factory=list)  # (sim time, RSS MB)

    @property
    def rss_growth_mb(self) -> float:
        return self.rss_end_mb - self.rss_after_warmup_mb


def soak(params: WalkParams, wall_time_s: float, warmup_walks: int = 1,
         sample_every_s: float = 10.0, max_walks: int | None = None) -> SoakResult:
    """Walk `params.distance` forward, then back, and so on, for `wall_time_s` of wall time
    (the current walk is finished first) or `max_walks` walks, whichever comes first."""
    res = SoakResult(threads_start=threading.active_count())
    walker = Walker(params, log=False, history_ticks=SOAK_HISTORY_TICKS)
    start = time.perf_counter()
    next_sample = 0.0
    direction = -1.0
    while True:
        walker.run(walker.time_s + walker.planned_duration_s())
        if walker.fell or walker.fault:
            res.fell, res.fall_reason = True, walker.fall_reason or walker.fault
            break
        res.walks_completed += 1
        elapsed = time.perf_counter() - start
        if res.walks_completed == warmup_walks:
            res.rss_after_warmup_mb = rss_mb()
        if elapsed >= next_sample:
            res.samples.append((walker.time_s, rss_mb()))
            next_sample = elapsed + sample_every_s
        if elapsed >= wall_time_s or (max_walks is not None
                                      and res.walks_completed >= max_walks):
            break
        walker.walk_again(direction)
        direction = -direction
    res.sim_time_s = walker.time_s
    res.wall_time_s = time.perf_counter() - start
    res.rss_end_mb = rss_mb()
    res.rss_max_mb = max((m for _, m in res.samples), default=res.rss_end_mb)
    res.threads_end = threading.active_count()
    return res

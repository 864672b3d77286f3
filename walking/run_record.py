"""What a walk's files are written from: a `RunRecord` of the walker (`Walker.record()`),
taken between two ticks.

walking.report builds metrics.json, trajectory.csv and joints.csv from a RunRecord, never
from a Walker: so a record taken mid-walk (the app's "Download this run") can be written
out in a thread while the walk goes on. The record holds copies of what changes (the
counters, the outcome) and the log frozen as it is (`Recorder.frozen`: views of the rows
written so far, which a Recorder never rewrites), plus a Snapshot of the walker then
(what a replay needs besides the log).
"""

from __future__ import annotations

from dataclasses import dataclass

from walking.footsteps import Footstep
from walking.fsm import PhaseSpec
from walking.model import RobotModel
from walking.params import WalkParams
from walking.recorder import Recorder, WalkStats
from walking.snapshot import Snapshot


@dataclass(frozen=True)
class RunRecord:
    """A walk as walking.report reads it (see the module docstring)."""

    log: Recorder
    stats: WalkStats
    robot: RobotModel
    params: WalkParams
    schedule: tuple[PhaseSpec, ...]
    footsteps: tuple[Footstep, ...]
    time_s: float  # sim time when the record was taken
    outcome: str  # Walker.outcome ("" while the walk goes on)
    outcome_reason: str
    outcome_time_s: float | None
    fell: bool
    fall_time_s: float | None
    fall_reason: str
    fault: str
    final: Snapshot  # the walker when the record was taken
    contact_solver_stats: dict[str, float] | None  # Walker.contact_solver_stats then

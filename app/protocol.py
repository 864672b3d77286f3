"""What the app and its sim process say to each other: the commands the GUI submits and
the state the sim process publishes (`RunnerState`, with its `PlanLesson`).

Everything here is immutable and picklable (it crosses the process boundary), and this
module imports neither viser nor the walker: the panels and the renderer import the state
they draw from here, and the sim process the commands it applies.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from walking.params import WalkParams
from walking.snapshot import Snapshot

# The page's plan check covers at most this many footsteps of the walk: its start, steps
# like all later ones and its stop (a 3 m walk of short steps would take a minute to check).
PLAN_CHECK_MAX_STEPS = 6


class Speed(enum.Enum):
    """Playback speed: sim seconds per wall second."""

    SLOW_MOTION = "0.25x (slow motion)"
    REAL_TIME = "1x (real time)"
    AS_FAST_AS_POSSIBLE = "as fast as possible"

    @property
    def factor(self) -> float:
        return {Speed.SLOW_MOTION: 0.25, Speed.REAL_TIME: 1.0,
                Speed.AS_FAST_AS_POSSIBLE: math.inf}[self]


# --------------------------------------------------------------------------- commands
@dataclass(frozen=True)
class SetParam:
    """Set one WalkParams field (the value has been validated by the caller; the sim
    process validates again, together with the other fields)."""

    name: str
    value: Any


@dataclass(frozen=True)
class LoadPreset:
    name: str


@dataclass(frozen=True)
class Walk:
    """Run (or resume). At the end of a walk, walk the distance again, forward."""


@dataclass(frozen=True)
class WalkBack:
    """At the end of a walk: walk the distance back (backwards) to where it started."""


@dataclass(frozen=True)
class Pause:
    pass


@dataclass(frozen=True)
class Reset:
    """Back to the exact initial standing state, with the current parameter store."""


@dataclass(frozen=True)
class SingleStep:
    """Advance one control tick (TIME_STEP_S) while paused."""


@dataclass(frozen=True)
class PauseAtPhaseChange:
    """Run on, and pause when the FSM next changes phase (one shot)."""


@dataclass(frozen=True)
class NextPhase:
    """Run until the FSM's next phase change, then pause."""


@dataclass(frozen=True)
class SetSpeed:
    speed: Speed


@dataclass(frozen=True)
class Push:
    """An impulse on the pelvis [N s], world frame, from the next tick on (the walker
    spreads it over a few tens of ms), or, `at_single_support`, from the first tick of
    the next single support (at once if the walk is in one). `label` names it in the
    notices ("5.0 N s forward")."""

    impulse_world_ns: tuple[float, float, float]
    at_single_support: bool = False
    label: str = ""


@dataclass(frozen=True)
class Export:
    """Send the app the run's files (`app.export.RunExport`), as request number
    `request`."""

    request: int


@dataclass(frozen=True)
class ShowMoment:
    """Pause and show the walk as it was at sim time `t_s` (drawn from the log; clamped
    into the rewind window, `Timeline`)."""

    t_s: float


@dataclass(frozen=True)
class Branch:
    """Restore the checkpoint at or before `t_s` and walk on from there with the store's
    parameters; the future that followed is kept as the abandoned one (drawn faded)."""

    t_s: float


@dataclass(frozen=True)
class ForgetBranch:
    """Stop drawing the abandoned future."""


Command = (SetParam | LoadPreset | Walk | WalkBack | Pause | Reset | SingleStep | SetSpeed
           | Push | PauseAtPhaseChange | NextPhase | Export | ShowMoment | Branch
           | ForgetBranch)


# --------------------------------------------------------------------------- state
@dataclass(frozen=True)
class PlanLesson:
    """The plan of the gait in the parameter store, for the page: its feasibility report
    (walking.feasibility) and one full swing under both mid-point rules
    (`app.plan_lesson.compute_plan_lesson`)."""

    gait: tuple[Any, ...]  # the step fields' values it was computed for
    feasible: bool
    checks: tuple[tuple[str, bool, str], ...]  # (requirement, passes, numbers)
    swing_t_s: np.ndarray  # (n,) time in the swing [s]
    # rule -> (position, velocity, acceleration), each (n, 3)
    swing: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    rule_in_use: str


@dataclass(frozen=True)
class Timeline:
    """The rewind window and the branches (app.rewind): what the Walk tab's timeline and
    status show."""

    start_s: float  # the oldest moment one can rewind to (the oldest checkpoint kept)
    end_s: float  # the walk's sim time now
    checkpoints: int  # kept, one every app.rewind.CHECKPOINT_EVERY_S
    checkpoint_bytes: int  # their memory (shared arrays counted once)
    branch: int  # 0: the first walk since the last Reset; n: the n-th branch
    branched_at_s: float | None  # where the live branch left the abandoned future
    viewing_s: float | None  # the moment shown (paused), None: the live walk
    abandoned: bool  # an abandoned future is kept (drawn faded)


@dataclass(frozen=True)
class AbandonedFuture:
    """The future a branch left, from its log, for drawing faded beside the live one:
    sim time and the CoM's and the feet's paths, subsampled (app.rewind)."""

    branch: int  # the branch that abandoned it
    from_s: float
    t_s: np.ndarray  # (n,)
    com: np.ndarray  # (n, 3)
    feet: dict[str, np.ndarray]  # side -> (n, 3)
    outcome: str  # how it ended ("fell", ...) or "" if it was still going


@dataclass(frozen=True)
class RunnerState:
    """What the sim process publishes; never mutated after publication."""

    snapshot: Snapshot
    params: WalkParams  # the validated store: what the controls must show
    running: bool
    speed: Speed
    processed_seq: int  # every command with seq <= this has been applied
    real_time_factor: float  # measured sim s per wall s (app.pacing.RATE_WINDOW_S)
    ticks: int  # control ticks since the app started
    fault: str  # why the controller stopped the walk ("" if it did not): snapshot.fault
    plan: PlanLesson | None = None  # of the store's gait; None until first computed
    plan_current: bool = False  # plan is of the gait now in the store
    pause_at_phase_change: bool = False  # armed: the walk pauses at the next phase change
    timeline: Timeline | None = None  # the rewind window and the branches
    moment: Snapshot | None = None  # the moment shown instead of the live walk (paused)
    push_armed: str = ""  # a push waiting for the next single support (its label)
    push_verdict: str = ""  # how the last push ended, or is going ("" before any)

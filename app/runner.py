"""The simulation process: the only code that touches the Walker (and so DART, Pinocchio's
controller model and proxsuite).

GUI callbacks never call the walker. They validate a value and `submit` a command; the
sim loop drains the command queue between control ticks, keeps its own validated
parameter store (`RunnerState.params`) and publishes an immutable `RunnerState` that the
renderer reads. Reading the state is a single attribute load, so no lock is needed.

The sim loop runs in a child process (`SimRunner` is the app-side proxy): with the loop
in a thread of the app's process, viser's event loop and the renderer shared its
interpreter (GIL) and cache, and the walk ran at 0.95x real time with one browser
connected and 0.5x with 30 (measured, benchmarks/app_bench.py), though the loop alone
runs faster than real time. Commands go to the child over a queue; states and notices
come back over a pipe, read by one receiver thread.

Pacing: the sim loop runs ticks in chunks of at most `CHUNK_WALL_S` of wall time, paced
to the chosen speed, and checks for commands between chunks.
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import enum
import math
import multiprocessing
import os
import queue
import signal
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from walking.errors import ParameterError, WalkingError
from walking.params import TIME_STEP_S, WalkParams, clamp_value
from walking.snapshot import Snapshot

if TYPE_CHECKING:  # the walker (DART, compiled kernels) is loaded by the sim process only
    from walking.footsteps import Footstep
    from walking.fsm import PhaseSpec
    from walking.model import RobotModel
    from walking.recorder import Recorder
    from walking.walker import Walker, WalkStats

# --- pacing ---
CHUNK_WALL_S = 0.02  # longest run of ticks before the sim loop looks for commands
IDLE_POLL_S = 0.02  # how long a paused sim loop waits for a command
# Snapshots are published at most this often while running: faster than the renderer's
# 30 Hz, so that nearly every frame it draws is a new one.
PUBLISH_PERIOD_S = 1.0 / 50.0
MAX_LAG_S = 0.1  # further behind real time than this, the sim stops trying to catch up
RATE_WINDOW_S = 1.0  # window of the measured real-time factor
# --- the child process ---
PARENT_CHECK_S = 1.0  # the sim process exits this soon after the app's process is gone
STOP_TIMEOUT_S = 5.0
# --- notices ---
NOTICE_HISTORY = 50
# Timing history the app's walker keeps (bounded: a class session runs for hours).
APP_HISTORY_TICKS = 10_000
# The app's walker logs every tick (walking.recorder) for "Download this run", bounded:
# once the log holds APP_LOG_MAX_TICKS rows (the Recorder's buffer is then full; about
# 59 MB) it keeps its last APP_LOG_KEEP_TICKS. So a download covers the last 50 to 65 s
# of sim time (or all of it since the last Reset, if that is shorter).
APP_LOG_MAX_TICKS = 65_536
APP_LOG_KEEP_TICKS = 50_000
EXPORT_TIMEOUT_S = 60.0  # longest wait for the sim process to send a run's files
# The run's files as the CLI names them (walking.cli writes them under --out).
TRAJECTORY_CSV, JOINTS_CSV, METRICS_JSON = "trajectory.csv", "joints.csv", "metrics.json"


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
    thread validates again, together with the other fields)."""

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
    spreads it over a few tens of ms)."""

    impulse_world_ns: tuple[float, float, float]


@dataclass(frozen=True)
class Export:
    """Send the app the run's files (`RunExport`), as request number `request`."""

    request: int


Command = (SetParam | LoadPreset | Walk | WalkBack | Pause | Reset | SingleStep | SetSpeed
           | Push | PauseAtPhaseChange | NextPhase | Export)


# --------------------------------------------------------------------------- notices
@dataclass(frozen=True)
class Notice:
    """A message for the user. `id` increases by one per notice."""

    id: int
    level: str  # "info", "warning" or "error"
    text: str


class NoticeBoard:
    """Thread-safe list of the latest notices (GUI callbacks post here, and the receiver
    thread posts the sim process's notices)."""

    def __init__(self, history: int = NOTICE_HISTORY) -> None:
        self._lock = threading.Lock()
        self._notices: collections.deque[Notice] = collections.deque(maxlen=history)
        self._next_id = 1

    def post(self, level: str, text: str) -> Notice:
        with self._lock:
            notice = Notice(self._next_id, level, text)
            self._next_id += 1
            self._notices.append(notice)
            return notice

    def since(self, last_id: int) -> tuple[Notice, ...]:
        """Notices with id > last_id, oldest first."""
        with self._lock:
            return tuple(n for n in self._notices if n.id > last_id)

    def latest(self, count: int) -> tuple[Notice, ...]:
        with self._lock:
            return tuple(self._notices)[-count:]


# --------------------------------------------------------------------------- state
# The plan's lesson is recomputed once the gait in the store has stayed unchanged this
# long [s] (a slider drag sends a value per frame) and the walk is paused, in a thread of
# the sim process (about a second of work: commands are applied meanwhile).
PLAN_DEBOUNCE_S = 0.3
# The page's check covers at most this many footsteps of the walk: its start, steps like
# all later ones and its stop (a 3 m walk of short steps would take a minute to check).
PLAN_CHECK_MAX_STEPS = 6
PLAN_SWING_SAMPLES = 61  # points of each swing-rule curve on the page


@dataclass(frozen=True)
class PlanLesson:
    """The plan of the gait in the parameter store, for the page: its feasibility report
    (walking.feasibility) and one full swing under both mid-point rules."""

    gait: tuple[Any, ...]  # the step fields' values it was computed for
    feasible: bool
    checks: tuple[tuple[str, bool, str], ...]  # (requirement, passes, numbers)
    swing_t_s: np.ndarray  # (n,) time in the swing [s]
    # rule -> (position, velocity, acceleration), each (n, 3)
    swing: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    rule_in_use: str


@dataclass(frozen=True)
class RunnerState:
    """What the sim process publishes; never mutated after publication."""

    snapshot: Snapshot
    params: WalkParams  # the validated store: what the controls must show
    running: bool
    speed: Speed
    processed_seq: int  # every command with seq <= this has been applied
    real_time_factor: float  # measured sim s per wall s over the last RATE_WINDOW_S
    ticks: int  # control ticks since the app started
    fault: str  # why the controller stopped the walk ("" if it did not): snapshot.fault
    plan: PlanLesson | None = None  # of the store's gait; None until first computed
    plan_current: bool = False  # plan is of the gait now in the store
    pause_at_phase_change: bool = False  # armed: the walk pauses at the next phase change


class SimThreadError(RuntimeError):
    """The simulation could not start (the walker failed to build, or its process died)."""


def build_app_walker(params: WalkParams) -> Walker:
    """The app's walker: a per-tick log (the sim loop bounds it, APP_LOG_MAX_TICKS) and
    a bounded timing history."""
    from walking.walker import Walker  # in the sim process (see TYPE_CHECKING above)

    return Walker(params, log=True, history_ticks=APP_HISTORY_TICKS)


# --------------------------------------------------------------------------- a run's files
def copy_of_log(log: Recorder, last_ticks: int | None = None,
                capacity: int | None = None) -> Recorder:
    """A new Recorder with the last `last_ticks` rows of `log` (all of them by default),
    room for `capacity` rows (at least the rows kept).

    walking.recorder has no way to drop rows, so this copies its buffers (the only code
    outside walking.recorder that knows its fields).
    """
    from walking.recorder import Recorder

    kept = log.n if last_ticks is None else min(log.n, last_ticks)
    rows = max(kept, capacity or 0, 1)
    out = Recorder(log.na)
    for name in ("_rows", "_joints"):
        source = getattr(log, name)
        buffer = np.empty((rows, source.shape[1]))  # each page written once
        buffer[:kept] = source[log.n - kept:log.n]
        buffer[kept:] = 0.0
        setattr(out, name, buffer)
    out.n = kept
    return out


def frozen_log(log: Recorder) -> Recorder:
    """A Recorder that shows the rows `log` holds now and never changes, without a copy:
    views of its buffers up to its last row. A Recorder only appends (it writes rows from
    its last on, and grows or is trimmed into new buffers), so rows already written stay
    as they are, and the walk can go on while another thread reads them."""
    from walking.recorder import Recorder

    out = Recorder(log.na)
    out._rows, out._joints = log._rows[:log.n], log._joints[:log.n]
    out.n = log.n
    return out


@dataclass(frozen=True)
class RunRecord:
    """What walking.report reads of a Walker, taken between two ticks (copies, and the
    log frozen: `frozen_log`), so that the report's own functions can build the run's
    files from it in a thread while the walk goes on (they take it in the walker's
    place). Plus what a replay needs besides the log (app.replay.ReplaySource)."""

    log: Recorder
    stats: WalkStats
    robot: RobotModel
    params: WalkParams
    schedule: tuple[PhaseSpec, ...]
    footsteps: tuple[Footstep, ...]
    time_s: float
    outcome: str
    outcome_reason: str
    outcome_time_s: float | None
    fell: bool
    fall_time_s: float | None
    fall_reason: str
    fault: str
    final: Snapshot  # the walker now
    contact_solver_stats: dict[str, float] | None  # Walker.contact_solver_stats now

    @classmethod
    def of(cls, walker: Walker) -> RunRecord:
        return cls(log=frozen_log(walker.log), stats=copy.deepcopy(walker.stats),
                   robot=walker.robot, params=walker.params,
                   schedule=tuple(walker.schedule), footsteps=tuple(walker.footsteps),
                   time_s=walker.time_s, outcome=walker.outcome,
                   outcome_reason=walker.outcome_reason,
                   outcome_time_s=walker.outcome_time_s, fell=walker.fell,
                   fall_time_s=walker.fall_time_s, fall_reason=walker.fall_reason,
                   fault=walker.fault, final=walker.snapshot(),
                   contact_solver_stats=walker.contact_solver_stats)


@dataclass(frozen=True)
class RunExport:
    """A run's files as walking.report writes them (TRAJECTORY_CSV, JOINTS_CSV and
    METRICS_JSON: name -> bytes) and what app.replay draws its replay from."""

    files: dict[str, bytes]
    log: dict[str, np.ndarray]  # Recorder.arrays() of the rows the files cover
    footsteps: tuple[Footstep, ...]
    final: Snapshot
    steps_done_before: int
    window_s: tuple[float, float]  # sim time of the first and the last row

    @property
    def ticks(self) -> int:
        return len(self.log["t"])


def build_run_export(record: RunRecord) -> RunExport:
    """The files of `record` by walking.report's functions (those of `python -m walking
    --out`), with what they cover said in metrics.json's "app_window". Sim process."""
    from walking import report

    arrays = record.log.arrays()
    t = arrays["t"]
    window = (float(t[0]), float(t[-1])) if len(t) else (record.time_s, record.time_s)
    # The app paces the walk (its speed is the user's choice), so there is no wall time
    # of the walk itself: NaN (null in metrics.json), and so is the real-time factor.
    metrics = report.compute_metrics(record, math.nan, None)  # type: ignore[arg-type]
    metrics["app_window"] = {
        "log_start_s": window[0], "log_end_s": window[1], "log_ticks": int(len(t)),
        "log_kept_at_most_ticks": APP_LOG_MAX_TICKS,
        "timing_ticks": len(record.stats.tick_us),
        "note": ("Downloaded from the app. trajectory.csv, joints.csv, replay.html and the "
                 "distance, errors and per-joint figures here cover sim time log_start_s "
                 "to log_end_s (the app keeps the last 50 to 65 s since the last Reset); "
                 "steps, missed touchdowns, QP failures and peak torques count since the "
                 "last Reset; tick and QP timings cover the last timing_ticks ticks. "
                 "wall_time_s and real_time_factor are null: the app paces the walk."),
    }
    files = {}
    with tempfile.TemporaryDirectory(prefix="icub-run-") as tmp:
        report.write_metrics(metrics, Path(tmp) / METRICS_JSON)
        report.write_csv(record, Path(tmp) / TRAJECTORY_CSV)  # type: ignore[arg-type]
        report.write_joints_csv(record, Path(tmp) / JOINTS_CSV)  # type: ignore[arg-type]
        for name in (TRAJECTORY_CSV, JOINTS_CSV, METRICS_JSON):
            files[name] = (Path(tmp) / name).read_bytes()
    # Swings completed by now (the snapshot's next footstep), less those the log shows
    # ending (an SSP followed by another phase; the last row is in the phase the walker
    # is in now): those before the log's first row.
    phases = arrays["phase"].astype(str)  # (an empty log's is a float array)
    ended = int(np.count_nonzero((phases[1:] != phases[:-1])
                                 & np.char.startswith(phases[:-1], "ssp")))
    done_before = max(0, record.final.next_footstep_index - ended)
    replay_log = {k: v for k, v in arrays.items() if k != "dq_joints"}  # not drawn
    return RunExport(files, replay_log, record.footsteps, record.final, done_before, window)


class SimRunner:
    """The app's handle on the simulation, which runs in a child process.

    Args:
        params: the initial parameter store.
        presets: named parameter sets that `LoadPreset` can load.
        notices: where notices go (shared with the GUI).
        walker_factory: builds the walker in the sim process (a picklable callable).
    """

    def __init__(self, params: WalkParams, presets: Mapping[str, WalkParams],
                 notices: NoticeBoard | None = None,
                 walker_factory: Callable[[WalkParams], Walker] | None = None) -> None:
        self._params = params
        self._presets = dict(presets)
        self.notices = notices or NoticeBoard()
        self._factory = walker_factory or build_app_walker
        context = multiprocessing.get_context("spawn")  # never fork viser's threads
        self._commands: Any = context.Queue()
        self._stop = context.Event()
        self._receive_end, self._send_end = context.Pipe(duplex=False)
        # The run's files come on a pipe of their own: tens of MB on the states' pipe
        # would hold the next state back while they pass.
        self._export_receive_end, self._export_send_end = context.Pipe(duplex=False)
        self._process = context.Process(
            target=run_sim_process, name="sim",
            args=(params, self._presets, self._factory, self._commands, self._send_end,
                  self._stop, os.getpid(), self._export_send_end),
            daemon=True)
        self._receiver = threading.Thread(target=self._receive, name="sim-receiver",
                                          daemon=True)
        self._export_receiver = threading.Thread(target=self._receive_exports,
                                                 name="sim-export-receiver", daemon=True)
        self._seq_lock = threading.Lock()
        self._next_seq = 1
        self._ready = threading.Event()
        self._state: RunnerState | None = None
        self._startup_error: str | None = None
        # Export requests waiting for the sim process: number -> (done, [its reply]).
        self._exports: dict[int, tuple[threading.Event, list[Any]]] = {}
        self._exports_lock = threading.Lock()
        self._next_export = 1

    # ------------------------------------------------------------ any thread
    def start(self) -> None:
        self._process.start()
        self._send_end.close()  # the child holds its own copy
        self._export_send_end.close()
        self._receiver.start()
        self._export_receiver.start()

    def wait_ready(self, timeout_s: float = 30.0) -> RunnerState:
        """Block until the walker is built and a first state is published."""
        if not self._ready.wait(timeout_s):
            raise SimThreadError(f"the simulation did not start within {timeout_s} s")
        if self._startup_error is not None:
            raise SimThreadError(f"the walker could not be built: {self._startup_error}")
        assert self._state is not None  # set before _ready
        return self._state

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        self._stop.set()
        if self._process.is_alive():
            self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout_s)
        for receiver in (self._receiver, self._export_receiver):
            if receiver.is_alive():
                receiver.join(timeout_s)
        self._commands.close()
        self._commands.join_thread()

    def submit(self, command: Command) -> int:
        """Queue a command for the sim loop; returns its sequence number."""
        with self._seq_lock:
            seq = self._next_seq
            self._next_seq += 1
            self._commands.put((seq, command))
        return seq

    def state(self) -> RunnerState | None:
        """The latest published state (None before the walker is built)."""
        return self._state

    def export(self, timeout_s: float = EXPORT_TIMEOUT_S) -> RunExport:
        """The run's files, built in the sim process from a copy of its walker taken
        between two ticks (the walk goes on meanwhile). Blocks the calling thread.

        Raises:
            SimThreadError: no answer within `timeout_s`, or the sim process failed.
        """
        with self._exports_lock:
            request = self._next_export
            self._next_export += 1
            done: threading.Event = threading.Event()
            self._exports[request] = (done, [])
        self.submit(Export(request))
        try:
            if not done.wait(timeout_s):
                raise SimThreadError(f"the simulation sent no run within {timeout_s} s")
            reply = self._exports[request][1][0]
        finally:
            with self._exports_lock:
                del self._exports[request]
        if isinstance(reply, str):
            raise SimThreadError(f"the run's files could not be built: {reply}")
        return reply

    @property
    def preset_names(self) -> tuple[str, ...]:
        return tuple(self._presets)

    # ------------------------------------------------------------ receiver thread
    def _receive(self) -> None:
        """States and notices from the sim process, until it ends."""
        while True:
            try:
                kind, payload = self._receive_end.recv()
            except (EOFError, OSError):
                break
            if kind == "state":
                self._state = payload
                self._ready.set()
            elif kind == "notice":
                self.notices.post(*payload)
            elif kind == "startup_error":
                self._startup_error = payload
                self._ready.set()
        if not self._ready.is_set():
            self._startup_error = "the simulation process ended before it was ready"
            self._ready.set()
        elif not self._stop.is_set():
            self.notices.post("error", "the simulation process stopped unexpectedly")

    def _receive_exports(self) -> None:
        """Replies to `export`, until the sim process ends."""
        while True:
            try:
                request, reply = self._export_receive_end.recv()
            except (EOFError, OSError):
                break
            with self._exports_lock:
                waiting = self._exports.get(request)
            if waiting is not None:  # else its caller gave up waiting
                waiting[1].append(reply)
                waiting[0].set()
        with self._exports_lock:  # nobody waits for an answer that cannot come
            for done, reply in self._exports.values():
                reply.append("the simulation process ended")
                done.set()


class _ForwardedNotices:
    """The sim process's notice board: each notice goes to the app over the pipe."""

    def __init__(self, send: Callable[[tuple[str, Any]], None]) -> None:
        self._send = send

    def post(self, level: str, text: str) -> None:
        self._send(("notice", (level, text)))


def run_sim_process(params: WalkParams, presets: Mapping[str, WalkParams],
                    factory: Callable[[WalkParams], Walker], commands: Any, conn: Any,
                    stop: Any, parent_pid: int, export_conn: Any) -> None:
    """Entry point of the sim process."""
    # Ctrl+C in the terminal reaches the whole process group: the app stops this process
    # itself (stop event, then terminate), so the interrupt is not ours to handle.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _SimLoop(params, presets, factory, commands, conn, stop, parent_pid, export_conn).main()


class _SimLoop:
    """Owns the Walker (in the sim process) and applies queued commands between ticks."""

    def __init__(self, params: WalkParams, presets: Mapping[str, WalkParams],
                 factory: Callable[[WalkParams], Walker], commands: Any, conn: Any,
                 stop: Any, parent_pid: int, export_conn: Any) -> None:
        self._store = params
        self._presets = dict(presets)
        self._factory = factory
        self._queue = commands
        self._conn = conn
        self._stop = stop
        self._parent_pid = parent_pid
        self._last_parent_check_s = time.perf_counter()
        self.notices = _ForwardedNotices(self._send)
        self._walker: Walker | None = None
        self._running = False
        self._speed = Speed.REAL_TIME
        self._processed_seq = 0
        self._ticks = 0
        self._anchor_wall_s = 0.0
        self._anchor_sim_s = 0.0
        self._rate_samples: collections.deque[tuple[float, float]] = collections.deque()
        self._last_publish_s = -math.inf
        self._dirty = True  # something changed since the last publication
        self._plan: PlanLesson | None = None
        self._plan_due_s = 0.0  # recompute the plan from this time on (perf_counter)
        self._plan_thread: threading.Thread | None = None
        self._plan_result: PlanLesson | None = None  # set by the plan thread
        self._pause_at_phase_change = False
        self._export_conn = export_conn  # replies to Export (export threads only)
        self._export_lock = threading.Lock()  # one export thread sends at a time

    def _send(self, message: tuple[str, Any]) -> None:
        try:
            self._conn.send(message)
        except (BrokenPipeError, OSError):
            self._stop.set()  # the app is gone

    def _parent_alive(self) -> bool:
        now = time.perf_counter()
        if now - self._last_parent_check_s < PARENT_CHECK_S:
            return True
        self._last_parent_check_s = now
        return os.getppid() == self._parent_pid

    def main(self) -> None:
        try:
            self._walker = self._factory(self._store)
        except Exception as err:  # noqa: BLE001 -- handed to wait_ready's caller
            self._send(("startup_error", repr(err)))
            return
        self._publish(force=True)
        while not self._stop.is_set() and self._parent_alive():
            try:
                self._drain(block_s=None if self._running else IDLE_POLL_S)
                self._update_plan()
                self._publish()  # at once if a command was applied
                if self._running:
                    self._advance()
                    self._publish()
            except Exception as err:  # noqa: BLE001 -- a backend bug must not kill the app
                self._running = False
                self.notices.post("error", f"simulation error, paused: {err!r}")
                traceback.print_exc()
                self._publish(force=True)
                time.sleep(IDLE_POLL_S)

    def _drain(self, block_s: float | None) -> None:
        """Apply every queued command (waiting up to block_s for the first one)."""
        store_changed = False
        while True:
            try:
                if block_s is not None:
                    seq, command = self._queue.get(timeout=block_s)
                    block_s = None
                else:
                    seq, command = self._queue.get_nowait()
            except queue.Empty:
                break
            store_changed |= self._apply(command)
            self._processed_seq = seq
            self._dirty = True
            self._last_publish_s = -math.inf  # publish the effect at once
        if store_changed:
            self._adopt_store()
            self._plan_due_s = time.perf_counter() + PLAN_DEBOUNCE_S

    def _apply(self, command: Command) -> bool:
        """Apply one command; True if the parameter store changed."""
        w = self._walker
        match command:
            case SetParam(name=name, value=value):
                return self._set_param(name, value)
            case LoadPreset(name=name):
                if name not in self._presets:
                    self.notices.post("warning", f"unknown preset {name!r}; available: "
                                      f"{sorted(self._presets)}")
                    return False
                changed = self._presets[name] != self._store
                self._store = self._presets[name]
                self.notices.post("info", f"preset {name!r} loaded")
                return changed
            case Walk():
                self._start_walk(direction=1.0)
            case WalkBack():
                self._start_walk(direction=-1.0)
            case Pause():
                self._running = False
            case Reset():
                w.reset(self._store)
                self._running = False
                self.notices.post("info", "reset to the initial standing state")
            case SingleStep():
                self._running = False
                if w.fell or w.fault:
                    self.notices.post("warning", "the walk is over: press Reset first")
                else:
                    self._tick()
            case SetSpeed(speed=speed):
                self._speed = speed
                self._reanchor()
            case PauseAtPhaseChange():
                self._pause_at_phase_change = True
            case NextPhase():
                self._pause_at_phase_change = True
                self._start_walk(direction=1.0)
            case Export(request=request):
                self._start_export(request)
            case Push(impulse_world_ns=impulse):
                impulse_array = np.asarray(impulse, dtype=float)
                if impulse_array.shape != (3,) or not np.isfinite(impulse_array).all():
                    self.notices.post("warning", f"push {impulse!r} rejected: expected 3 "
                                      "finite numbers [N s]")
                else:
                    w.push(impulse_array)
                    self.notices.post("info", f"push of {np.linalg.norm(impulse_array):.2f}"
                                      " N s on the pelvis" +
                                      ("" if self._running else " (applies at the next tick)"))
            case _:
                self.notices.post("warning", f"unknown command {command!r} ignored")
        return False

    def _start_export(self, request: int) -> None:
        """Take what the run's files need now (between ticks; a few ms, the log is not
        copied) and build them in a thread: the walk goes on meanwhile."""
        record = RunRecord.of(self._walker)

        def work() -> None:
            try:
                reply: RunExport | str = build_run_export(record)
            except Exception as err:  # noqa: BLE001 -- told to the app, which says so
                traceback.print_exc()
                reply = repr(err)
            try:
                with self._export_lock:
                    self._export_conn.send((request, reply))
            except (BrokenPipeError, OSError):
                pass  # the app is gone (the loop notices)

        threading.Thread(target=work, name="export", daemon=True).start()

    def _start_walk(self, direction: float) -> None:
        w = self._walker
        if w.fell or w.fault:
            self.notices.post("warning", "the walk is over: press Reset first")
            return
        # Standing at the end (or asked to walk back): walk the distance again.
        if (w.finished or direction < 0) and not w.walk_again(direction):
            self.notices.post("warning", "Walk back works once a walk has ended standing"
                              if direction < 0 else "cannot walk again now")
            return
        self._running = True
        self._reanchor()

    def _set_param(self, name: str, value: Any) -> bool:
        try:
            valid, clamp_notice = clamp_value(name, value)
            new_store = dataclasses.replace(self._store, **{name: valid})
        except (ParameterError, TypeError) as err:
            self.notices.post("warning", f"rejected: {err}")
            return False
        if clamp_notice:
            self.notices.post("warning", clamp_notice)
        changed = new_store != self._store
        self._store = new_store
        return changed

    def _adopt_store(self) -> None:
        """Hand the new store to the walker. At the initial state (t = 0) the walker is
        reset with it, so even gait and simulation fields show at once."""
        w = self._walker
        try:
            if w.time_s == 0.0:
                w.reset(self._store)
            else:
                w.set_params(self._store)
        except WalkingError as err:
            self.notices.post("error", f"parameters not applied: {err}")

    def _reanchor(self) -> None:
        self._anchor_wall_s = time.perf_counter()
        self._anchor_sim_s = self._walker.time_s
        self._rate_samples.clear()  # a new speed or a restart: measure afresh

    def _tick(self) -> None:
        w = self._walker
        phase_index = w.phase_index
        w.tick()
        if len(w.log) >= APP_LOG_MAX_TICKS:  # the log's buffer is full: drop its oldest
            w.log = copy_of_log(w.log, APP_LOG_KEEP_TICKS, APP_LOG_MAX_TICKS)
        self._ticks += 1
        self._dirty = True
        if self._pause_at_phase_change and w.phase_index != phase_index:
            self._pause_at_phase_change = False
            self._running = False
            self.notices.post("info", f"paused at the phase change to {w.phase.value} "
                              f"(t = {w.time_s:.3f} s)")
        if w.fell:
            self._running = False
            self.notices.post("error", f"the robot fell: {w.fall_reason or w.message}. "
                              "Paused; press Reset to start again")
        elif w.fault:
            self._running = False
            self.notices.post("error", f"the controller stopped the walk: {w.fault}. "
                              "Paused; press Reset to start again")
        elif w.finished:
            self._running = False
            self.notices.post("info", f"walk finished at t = {w.time_s:.2f} s: Walk goes on "
                              "forward, Walk back returns, Reset starts over")

    def _advance(self) -> None:
        """Run ticks for at most CHUNK_WALL_S, paced to the speed, then yield."""
        w = self._walker
        start = time.perf_counter()
        factor = self._speed.factor
        if math.isfinite(factor):
            due_sim_s = self._anchor_sim_s + factor * (start - self._anchor_wall_s)
            lag_s = due_sim_s - w.time_s
            if lag_s > MAX_LAG_S:  # too slow for this speed: stop trying to catch up
                self._anchor_wall_s, self._anchor_sim_s = start, w.time_s
                lag_s = 0.0
            ticks_due = int(lag_s / TIME_STEP_S)
            if ticks_due <= 0:
                time.sleep(min(TIME_STEP_S / factor, IDLE_POLL_S))
                return
        else:
            ticks_due = math.inf
        done = 0
        while (done < ticks_due and self._running
               and time.perf_counter() - start < CHUNK_WALL_S):
            self._tick()
            done += 1
        now = time.perf_counter()
        self._rate_samples.append((now, w.time_s))
        while self._rate_samples and now - self._rate_samples[0][0] > RATE_WINDOW_S:
            self._rate_samples.popleft()

    def _real_time_factor(self) -> float:
        if not self._running or len(self._rate_samples) < 2:
            return 0.0
        (wall0, sim0), (wall1, sim1) = self._rate_samples[0], self._rate_samples[-1]
        return (sim1 - sim0) / (wall1 - wall0) if wall1 > wall0 else 0.0

    def _publish(self, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and (not self._dirty or now - self._last_publish_s < PUBLISH_PERIOD_S):
            return
        self._last_publish_s = now
        self._dirty = False
        snapshot = self._walker.snapshot()
        self._send(("state", RunnerState(
            snapshot=snapshot, params=self._store, running=self._running,
            speed=self._speed, processed_seq=self._processed_seq,
            real_time_factor=self._real_time_factor(), ticks=self._ticks,
            fault=snapshot.fault, plan=self._plan,
            plan_current=self._plan is not None and self._plan.gait == _gait(self._store),
            pause_at_phase_change=self._pause_at_phase_change)))

    def _update_plan(self) -> None:
        """Recompute the plan's lesson in a thread when the store's gait changed, once it
        has been steady for PLAN_DEBOUNCE_S and the walk is paused; adopt its result."""
        if self._plan_thread is not None:
            if self._plan_thread.is_alive():
                return
            self._plan_thread = None
            if self._plan_result is not None:
                self._plan, self._plan_result = self._plan_result, None
                self._dirty = True
                self._last_publish_s = -math.inf
        if self._plan is not None and self._plan.gait == _gait(self._store):
            return
        if self._running or time.perf_counter() < self._plan_due_s:
            return
        params = self._store

        def work() -> None:
            try:
                self._plan_result = compute_plan_lesson(params)
            except Exception as err:  # noqa: BLE001 -- told, and the walk goes on
                self.notices.post("warning", f"the plan's check failed: {err!r}")
                self._plan_due_s = math.inf  # not again until the gait changes

        self._plan_thread = threading.Thread(target=work, name="plan", daemon=True)
        self._plan_thread.start()



def _gait(params: WalkParams) -> tuple[Any, ...]:
    """The values of the fields that shape the plan (those applying from the next step)."""
    from walking.params import step_fields

    return tuple(getattr(params, f) for f in step_fields())


def compute_plan_lesson(params: WalkParams) -> PlanLesson:
    """The feasibility report of `params`' plan and a full swing (2 x step_length forward,
    apex swing_height, T_SSP) under both mid-point rules. Runs in the sim process."""
    from walking.feasibility import check_feasibility
    from walking.params import SWING_RULES
    from walking.trajectories import mid_walk_swing

    report = check_feasibility(params, max_steps=PLAN_CHECK_MAX_STEPS)
    broken = {v.requirement: v for v in report.violations}
    swing = report.swing_pelvis_still
    checks = (
        ("centre of pressure (ZMP) inside the support polygon",
         not any(r.startswith("centre of pressure") for r in broken),
         f"worst {report.max_zmp_outside_m * 1000:.0f} mm outside (peak horizontal CoM "
         f"acceleration {report.peak_com_horizontal_acc_m_s2:.1f} m/s^2)"),
        ("friction needed within the pyramid",
         not any(r.startswith("friction") for r in broken),
         f"|F_xy| / F_z up to {report.max_friction_ratio:.2f}, allowed "
         f"{params.cone_mu:.2f}"),
        ("joint torques within the limits (single support)",
         not any(r.startswith("joint torque") for r in broken),
         f"{report.max_torque_joint} {report.max_torque_nm:.0f} N m, "
         f"{report.max_torque_ratio:.2f} of its limit"),
        ("the ground only pushes (the plan, and the swing alone with the pelvis still)",
         not any(r.startswith("unilateral") for r in broken),
         f"vertical force {swing.min_vertical_force_n:.0f} .. "
         f"{swing.max_vertical_force_n:.0f} N; {swing.worst_joint} "
         f"{swing.worst_joint_torque_nm:.0f} of {swing.worst_joint_limit_nm:.0f} N m"
         if swing is not None else
         f"plan {report.min_vertical_force_n:.0f} .. {report.max_vertical_force_n:.0f} N; "
         "the swing alone not checked (out of reach with the pelvis still)"),
    )
    curves = {}
    for rule in SWING_RULES:
        ts, position, velocity, acceleration = mid_walk_swing(
            params.step_length, params.spread, params.swing_height, params.t_ssp, rule,
            PLAN_SWING_SAMPLES)
        curves[rule] = (position, velocity, acceleration)
    return PlanLesson(_gait(params), report.feasible, checks, ts, curves, params.swing_rule)

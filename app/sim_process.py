"""The sim process: the only code that touches the Walker (and so DART, Pinocchio's
controller model and proxsuite).

GUI callbacks never call the walker. They validate a value and submit a command
(`app.protocol`) to the proxy (`app.sim_proxy.SimRunner`), which queues it to this
process. The loop here drains the queue between chunks of control ticks (paced to the
chosen speed, `app.pacing`), keeps its own validated parameter store
(`RunnerState.params`) and publishes an immutable `RunnerState` over a pipe, at most
every PUBLISH_PERIOD_S while running and at once after a command.

With the loop in a thread of the app's process, viser's event loop and the renderer
shared its interpreter (GIL) and cache, and the walk ran at 0.95x real time with one
browser connected and 0.5x with 30 (measured, benchmarks/app_bench.py), though the loop
alone runs faster than real time: hence a process of its own.
"""

from __future__ import annotations

import dataclasses
import math
import os
import queue
import signal
import threading
import time
import traceback
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from app.export import APP_LOG_KEEP_TICKS, APP_LOG_MAX_TICKS, RunExport, build_run_export
from app.pacing import CHUNK_WALL_S, IDLE_POLL_S, Pacer
from app.plan_lesson import PlanWorker
from app.protocol import (
    Branch,
    Command,
    Export,
    ForgetBranch,
    LoadPreset,
    NextPhase,
    Pause,
    PauseAtPhaseChange,
    Push,
    Reset,
    RunnerState,
    SetParam,
    SetSpeed,
    ShowMoment,
    SingleStep,
    Speed,
    Walk,
    WalkBack,
)
from app.push_verdict import CHECK_EVERY_TICKS, PushWatch, horizontal_error_m
from app.rewind import Rewind
from walking.errors import ParameterError, WalkingError
from walking.params import WalkParams, clamp_value

if TYPE_CHECKING:  # the walker (DART, compiled kernels) is loaded by this process only
    from walking.walker import Walker

# Snapshots are published at most this often while running: faster than the renderer's
# 30 Hz, so that nearly every frame it draws is a new one.
PUBLISH_PERIOD_S = 1.0 / 50.0
PARENT_CHECK_S = 1.0  # the sim process exits this soon after the app's process is gone
# Timing history the app's walker keeps (bounded: a class session runs for hours).
APP_HISTORY_TICKS = 10_000


def build_app_walker(params: WalkParams) -> Walker:
    """The app's walker: a per-tick log (the sim loop bounds it, APP_LOG_MAX_TICKS) and
    a bounded timing history."""
    from walking.walker import Walker  # in the sim process (see TYPE_CHECKING above)

    return Walker(params, log=True, history_ticks=APP_HISTORY_TICKS)


class _ForwardedNotices:
    """The sim process's notice board: each notice goes to the app over the pipe."""

    def __init__(self, send: Callable[[tuple[str, Any]], None]) -> None:
        self._send = send

    def post(self, level: str, text: str) -> None:
        self._send(("notice", (level, text)))


def run_sim_process(params: WalkParams, presets: Mapping[str, WalkParams],
                    factory: Callable[[WalkParams], Walker], commands: Any, conn: Any,
                    stop: Any, parent_pid: int, export_conn: Any) -> None:
    """Entry point of the sim process.

    Args:
        params: the initial parameter store.
        presets: the parameter sets LoadPreset may name.
        factory: builds the walker.
        commands: the queue of (seq, Command) from the app.
        conn: where states, notices and a startup error go to the app.
        stop: set by the app to end the loop.
        parent_pid: the app's process (the loop ends once it is gone).
        export_conn: where the replies to Export go.
    """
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
        self._pacer = Pacer()
        self._last_publish_s = -math.inf
        self._dirty = True  # something changed since the last publication
        self._plan = PlanWorker(lambda text: self.notices.post("warning", text))
        self._pause_at_phase_change = False
        self._export_conn = export_conn  # replies to Export (export threads only)
        self._export_lock = threading.Lock()  # one export thread sends at a time
        self._exports_running = 0  # export threads reading the log (a branch waits)
        self._count_lock = threading.Lock()  # guards _exports_running
        self._rewind = Rewind(self.notices.post)
        self._armed_push: Push | None = None  # waits for the next single support
        self._push_watch: PushWatch | None = None  # the last push, until its verdict
        self._push_verdict = ""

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
                if self._plan.poll(self._store, self._running):
                    self._publish_soon()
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

    # ------------------------------------------------------------------ commands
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
            self._publish_soon()  # the effect of a command is published at once
        if store_changed:
            self._adopt_store()
            self._plan.gait_changed()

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
                self._rewind.live()
                self._start_walk(direction=1.0)
            case WalkBack():
                self._rewind.live()
                self._start_walk(direction=-1.0)
            case Pause():
                self._running = False
            case Reset():
                w.reset(self._store)
                self._running = False
                self._rewind.reset()
                self._send(("abandoned", None))
                self._armed_push = self._push_watch = None
                self._push_verdict = ""
                self.notices.post("info", "reset to the initial standing state")
            case SingleStep():
                self._running = False
                self._rewind.live()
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
                self._rewind.live()
                self._pause_at_phase_change = True
                self._start_walk(direction=1.0)
            case Export(request=request):
                self._start_export(request)
            case Push():
                self._push(command)
            case ShowMoment(t_s=t_s):
                self._running = False
                self._rewind.show(w, float(t_s))
            case Branch(t_s=t_s):
                self._branch(float(t_s))
            case ForgetBranch():
                self._rewind.forget()
                self._send(("abandoned", None))
            case _:
                self.notices.post("warning", f"unknown command {command!r} ignored")
        return False

    def _push(self, push: Push) -> None:
        impulse_array = np.asarray(push.impulse_world_ns, dtype=float)
        if impulse_array.shape != (3,) or not np.isfinite(impulse_array).all():
            self.notices.post("warning", f"push {push.impulse_world_ns!r} rejected: "
                              "expected 3 finite numbers [N s]")
            return
        w = self._walker
        if w.fell or w.fault:
            self.notices.post("warning", "the walk is over: press Reset first")
            return
        if push.at_single_support and w.phase.swing_side is None:
            self._armed_push = push
            self.notices.post("info", f"{self._push_name(push)} armed: it comes at the "
                              "next single support" + ("" if self._running else
                                                       " (press Walk)"))
            return
        self._armed_push = None
        w.push(impulse_array)
        com, com_des = w.sim.com_world_m(), w.references_now()[0].position
        what = f"{self._push_name(push)} at t = {w.time_s:.2f} s ({w.phase.value})"
        self._push_watch = PushWatch(w.time_s, what, horizontal_error_m(com, com_des))
        self._push_verdict = what + ": watching..."
        self.notices.post("info", what + ("" if self._running else
                                          " (applies at the next tick)"))

    @staticmethod
    def _push_name(push: Push) -> str:
        norm = float(np.linalg.norm(np.asarray(push.impulse_world_ns, float)))
        return f"push of {push.label or f'{norm:.2f} N s'}"

    def _watch_push(self) -> None:
        """Between ticks: arm's push at a single support's start, the last push's verdict."""
        w = self._walker
        if self._armed_push is not None and w.phase.swing_side is not None:
            self._push(self._armed_push)
        watch = self._push_watch
        if watch is None or (self._ticks % CHECK_EVERY_TICKS and not (w.fell or w.fault)):
            return
        verdict = watch.observe(
            w.time_s, horizontal_error_m(w.sim.com_world_m(), w.references_now()[0].position),
            fell=w.fell, fall_reason=w.fall_reason or w.message, fault=w.fault)
        if verdict is not None:
            self._push_watch = None
            self._push_verdict = verdict
            self.notices.post("error" if w.fell or w.fault else "info", verdict)

    def _branch(self, t_s: float) -> None:
        with self._count_lock:
            exporting = self._exports_running > 0
        if self._rewind.branch(self._walker, t_s, self._store, exporting):
            self._send(("abandoned", self._rewind.abandoned))
            # A push armed or watched belonged to the abandoned future.
            self._armed_push = self._push_watch = None
            self._push_verdict = ""
            self._running = True
            self._reanchor()

    def _start_export(self, request: int) -> None:
        """Take what the run's files need now (between ticks; a few ms, the log is not
        copied) and build them in a thread: the walk goes on meanwhile."""
        record = self._walker.record()
        with self._count_lock:
            self._exports_running += 1

        def work() -> None:
            try:
                reply: RunExport | str = build_run_export(record)
            except Exception as err:  # noqa: BLE001 -- told to the app, which says so
                traceback.print_exc()
                reply = repr(err)
            with self._count_lock:
                self._exports_running -= 1  # the log is no longer read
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

    # ------------------------------------------------------------------ ticks
    def _reanchor(self) -> None:
        self._pacer.reanchor(time.perf_counter(), self._walker.time_s)

    def _tick(self) -> None:
        w = self._walker
        phase_index = w.phase_index
        self._rewind.before_tick(w)
        w.tick()
        if len(w.log) >= APP_LOG_MAX_TICKS:  # the log's buffer is full: drop its oldest
            w.log = w.log.tail(APP_LOG_KEEP_TICKS, APP_LOG_MAX_TICKS)
        self._ticks += 1
        self._dirty = True
        if self._armed_push is not None or self._push_watch is not None:
            self._watch_push()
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
        """Run the ticks due (app.pacing) for at most CHUNK_WALL_S, then yield."""
        w = self._walker
        start = time.perf_counter()
        factor = self._speed.factor
        due = self._pacer.ticks_due(factor, start, w.time_s)
        if due <= 0:
            time.sleep(self._pacer.wait_s(factor))
            return
        done = 0
        while done < due and self._running and time.perf_counter() - start < CHUNK_WALL_S:
            self._tick()
            done += 1
        self._pacer.record(time.perf_counter(), w.time_s)

    # ------------------------------------------------------------------ publishing
    def _publish_soon(self) -> None:
        """Publish at the next `_publish`, however recent the last one."""
        self._dirty = True
        self._last_publish_s = -math.inf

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
            real_time_factor=self._pacer.real_time_factor() if self._running else 0.0,
            ticks=self._ticks, fault=snapshot.fault, plan=self._plan.lesson,
            plan_current=self._plan.is_current(self._store),
            pause_at_phase_change=self._pause_at_phase_change,
            timeline=self._rewind.timeline(self._walker), moment=self._rewind.moment,
            push_armed=self._push_name(self._armed_push) if self._armed_push else "",
            push_verdict=self._push_verdict)))

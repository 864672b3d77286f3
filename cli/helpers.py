"""The CLI's work beside the walk, in two helper processes on the machine's other cores.

The walk loop is one Python thread; the feasibility check, the figures and replay.html do
not need to wait for it, or need only its log. So `python -m walking` starts, once its
Walker is built:

- the checker, which runs the feasibility check (walking.feasibility) and draws the swing
  figures (they need the parameters only) while the robot walks, and the tracking
  figures from the log when the walk is over;
- the recorder, which loads what a replay is drawn with (view.replay: viser and the
  robot's meshes) and draws the replay's frames
  phase by phase as the CLI sends the log on (`Helpers.send_log`, after each phase),
  then the rest when the walk is over.

Both are forked when the CLI is its process's only thread (`python -m walking`), and
spawned otherwise (a fork copies the state of other threads' locks; a test calling
`cli.walk.main` may have threads). The log goes to the recorder through a
multiprocessing queue, whose feeder thread writes it while the walk goes on: the walk
never waits for a helper. On a machine (or an affinity) of one CPU there is no other core:
the helpers, niced or not, would take their share of the walk's, so they start once the
walk is over and the recorder gets the whole log at once. Whatever a helper cannot do is
one warning line, and the CLI then runs the feasibility check itself (its report is part
of metrics.json); a replay or figures a helper could not write are not written.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
import traceback
from pathlib import Path
from typing import TYPE_CHECKING, Any

from walking.params import WalkParams

if TYPE_CHECKING:
    from walking.feasibility import FeasibilityReport
    from walking.walker import Walker

# The helpers' niceness (os.nice): the walk keeps its core; they get what is left.
HELPER_NICENESS = 10
# How often the CLI looks whether a helper it waits for is still alive [s], and how long
# it waits for one at most (then the helper is ended and what it had to do is reported
# missing): far above what a walk's helpers take (seconds).
POLL_S = 0.05
HELPER_WAIT_MAX_S = 600.0
# The log columns the tracking figures draw (walking.figures.write_tracking_plots).
TRACKING_COLUMNS = ("t", "com_des", "com", "left_des", "left", "right_des", "right")


def _context() -> Any:
    """multiprocessing's fork context when this is the process's only thread, else spawn
    (a multiprocessing context)."""
    method = "fork" if threading.active_count() == 1 and \
        "fork" in multiprocessing.get_all_start_methods() else "spawn"
    return multiprocessing.get_context(method)


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # no affinity here (macOS, Windows)
        return os.cpu_count() or 1


def _be_nice() -> None:
    """A helper's start: at HELPER_NICENESS, and deaf to Ctrl+C (the terminal sends it to
    the whole process group; the CLI ends its helpers itself)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        os.nice(HELPER_NICENESS)
    except (AttributeError, OSError):
        pass  # no os.nice here (Windows): the helpers share the cores evenly


def _failure(what: str, err: BaseException) -> str:
    detail = traceback.format_exception_only(type(err), err)[-1].strip()
    return f"{what}: {detail}"


def _checker_main(params: WalkParams, feasibility: bool, out: Path | None, plots: bool,
                  inbox: Any, outbox: Any) -> None:
    """The checker (see the module's docstring). Sends ("feasibility", report | None,
    error) as soon as the check is done, then ("done", seconds by stage, warnings)."""
    _be_nice()
    seconds: dict[str, float] = {}
    warnings: list[str] = []
    start = time.perf_counter()
    if feasibility:
        from walking.feasibility import check_feasibility
        try:
            outbox.put(("feasibility", check_feasibility(params), ""))
        except Exception as err:  # noqa: BLE001 -- the CLI runs the check again itself
            outbox.put(("feasibility", None, _failure("feasibility check", err)))
        seconds["feasibility"] = time.perf_counter() - start
    if plots and out is not None:
        from walking import figures
        start = time.perf_counter()
        try:
            figures.write_swing_plots(params, out)
        except Exception as err:  # noqa: BLE001 -- reported, the walk's files stand
            warnings.append(_failure("no swing figures written", err))
            plots = False
        seconds["swing_figures"] = time.perf_counter() - start
        arrays = inbox.get()
        start = time.perf_counter()
        if plots:
            try:
                figures.write_tracking_plots(arrays, out)
            except Exception as err:  # noqa: BLE001
                warnings.append(_failure("no tracking figures written", err))
        seconds["tracking_figures"] = time.perf_counter() - start
    outbox.put(("done", seconds, warnings))


def _recorder_main(footsteps: tuple, start_snapshot: Any, n_joints: int, path: Path,
                   inbox: Any, outbox: Any) -> None:
    """The recorder (see the module's docstring). Takes ("log", rows, joints) pieces, then
    ("end", rows, joints, final snapshot); sends ("done", seconds by stage, warnings)."""
    from walking.recorder import Recorder

    _be_nice()
    seconds = {"replay_load": 0.0, "replay_frames": 0.0, "replay_write": 0.0}
    warnings: list[str] = []
    log = Recorder(n_joints)
    recorder = None
    start = time.perf_counter()
    try:
        from view.replay import ReplayRecorder, ReplaySource

        recorder = ReplayRecorder(footsteps, start_snapshot)
    except Exception as err:  # noqa: BLE001 -- the replay is an extra, the run is not
        warnings.append(_failure("no replay written", err))
    seconds["replay_load"] = time.perf_counter() - start
    html = None
    kind = "log"
    while kind != "end":  # every piece is read, drawn or not (the CLI's queue drains)
        kind, rows, joints, *final = inbox.get()
        log.extend(rows, joints)
        if recorder is None:
            continue
        start = time.perf_counter()
        try:
            if kind == "log":
                recorder.add(log.arrays())
            else:  # finish stops the recording's server, also when it fails
                html = recorder.finish(ReplaySource(log.arrays(), footsteps, *final))
        except Exception as err:  # noqa: BLE001
            warnings.append(_failure("no replay written", err))
            if kind == "log":
                recorder.close()
            recorder = None
        seconds["replay_frames"] += time.perf_counter() - start
    if html is not None:
        start = time.perf_counter()
        try:
            path.write_text(html, encoding="utf-8")
        except OSError as err:
            warnings.append(_failure("no replay written", err))
        seconds["replay_write"] = time.perf_counter() - start
    outbox.put(("done", seconds, warnings))


class _Helper:
    """One helper process and its two queues: the CLI's messages in, the helper's out."""

    def __init__(self, ctx: Any, target: Any, args: tuple) -> None:
        self.inbox = ctx.Queue()
        self.outbox = ctx.Queue()
        self.process = ctx.Process(target=target, args=(*args, self.inbox, self.outbox),
                                   daemon=True)

    def forget_unread(self) -> None:
        """Once the helper has ended: drop what it did not read. A queue's feeder thread
        blocks writing to a pipe nobody reads, and the process's exit would wait for it
        (seen: a walk interrupted with Ctrl+C never exited)."""
        self.inbox.cancel_join_thread()
        self.inbox.close()

    def receive(self, kind: str) -> tuple | None:
        """The next message, which must be of `kind`; None if the helper died first (or
        took longer than HELPER_WAIT_MAX_S, and was ended)."""
        deadline = time.perf_counter() + HELPER_WAIT_MAX_S
        while True:
            try:
                message = self.outbox.get(timeout=POLL_S)
            except queue.Empty:
                if time.perf_counter() > deadline:
                    self.process.terminate()
                    return None
                if not self.process.is_alive():
                    try:  # its last message may have arrived as it ended
                        message = self.outbox.get_nowait()
                    except queue.Empty:
                        return None
                else:
                    continue
            return message if message[0] == kind else None


class Helpers:
    """The checker and the recorder of one CLI run (see the module's docstring)."""

    def __init__(self, walker: Walker, *, feasibility: bool, out: Path | None,
                 replay_file: str | None, plots: bool, cpus: int | None = None) -> None:
        """`cpus`: the CPUs this process may run on (default: its affinity). With one, the
        helpers start only once the walk is over (`feasibility` or `finish`): beside the
        walk they could only take their share of its one core."""
        self.warnings: list[str] = []
        self._params = walker.params
        self._feasibility_asked = feasibility
        self._sent = 0  # log rows sent to the recorder
        self._checker: _Helper | None = None
        self._recorder: _Helper | None = None
        self._plots = plots and out is not None
        self._out = out
        self._replay_path = out / replay_file if replay_file is not None and out is not None \
            else None
        self._start = (tuple(walker.footsteps), walker.snapshot(), walker.robot.na)
        self.beside_walk = (cpus if cpus is not None else available_cpus()) > 1
        if self.beside_walk:
            self._start_helpers()

    def _start_helpers(self) -> None:
        if self._checker is not None or self._recorder is not None:
            return  # started already
        ctx = _context()
        if self._feasibility_asked or self._plots:
            self._checker = _Helper(ctx, _checker_main, (self._params, self._feasibility_asked,
                                                         self._out, self._plots))
        if self._replay_path is not None:
            self._recorder = _Helper(ctx, _recorder_main, (*self._start, self._replay_path))
        # A forked child flushes what it inherited in the streams' buffers: empty them.
        sys.stdout.flush()
        sys.stderr.flush()
        for helper in (self._checker, self._recorder):
            if helper is not None:
                helper.process.start()

    def send_log(self, walker: Walker) -> None:
        """Send the recorder the log rows it has not had (Walker.run's `each_phase`);
        nothing while the helpers wait for the walk to end (one CPU): `finish` sends the
        whole log then."""
        if self._recorder is not None:
            n = len(walker.log)
            self._recorder.inbox.put(("log", *walker.log.raw(self._sent, n)))
            self._sent = n

    def feasibility(self) -> FeasibilityReport | None:
        """The checker's feasibility report (waiting for it if needed), or the CLI's own
        when the checker could not give one; None when no check was asked for."""
        if not self._feasibility_asked:
            return None
        self._start_helpers()
        message = self._checker.receive("feasibility") if self._checker else None
        report = message[1] if message else None
        if report is None:
            self.warnings.append((message[2] if message else "the checker process ended")
                                 + "; the feasibility check ran after the walk")
            from walking.feasibility import check_feasibility
            report = check_feasibility(self._params)
        return report

    def finish(self, walker: Walker) -> None:
        """Send the helpers what they draw from the whole walk."""
        self._start_helpers()
        if self._recorder is not None:
            self._recorder.inbox.put(("end", *walker.log.raw(self._sent, len(walker.log)),
                                      walker.snapshot()))
            self._sent = len(walker.log)
        if self._checker is not None and self._plots:
            arrays = walker.log.arrays()
            self._checker.inbox.put({k: arrays[k] for k in TRACKING_COLUMNS})

    def wait(self) -> dict[str, float]:
        """Wait for both helpers to be done; their seconds by stage. Their warnings are in
        `warnings`."""
        seconds: dict[str, float] = {}
        # What is lost when a helper ends early (the feasibility check has its own line).
        lost = ((self._checker, "no figures written" if self._plots else ""),
                (self._recorder, "no replay written"))
        for helper, what in lost:
            if helper is None:
                continue
            message = helper.receive("done")
            if message is None:
                if what:
                    self.warnings.append(f"{what}: its helper process ended first")
            else:
                seconds.update(message[1])
                self.warnings.extend(message[2])
            helper.process.join()
            helper.forget_unread()
        return seconds

    def stop(self) -> None:
        """End the helpers now (the walk did not get to its end)."""
        for helper in (self._checker, self._recorder):
            if helper is not None:
                if helper.process.is_alive():
                    helper.process.terminate()
                    helper.process.join()
                helper.forget_unread()


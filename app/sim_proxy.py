"""The app's handle on the simulation (`SimRunner`), which runs in a child process
(`app.sim_process`).

Commands (`app.protocol`) go to the child over a queue, numbered in the order they were
submitted; states and notices come back over a pipe, read by one receiver thread, and
the run's files for a download (`app.export.RunExport`) over a pipe of their own.
Reading the latest state is a single attribute load, so no lock is needed.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING, Any

from app.export import RunExport
from app.notices import NoticeBoard
from app.protocol import Command, Export, RunnerState
from app.sim_process import build_app_walker, run_sim_process
from walking.params import WalkParams

if TYPE_CHECKING:  # the walker (DART, compiled kernels) is loaded by the sim process only
    from walking.walker import Walker

STOP_TIMEOUT_S = 5.0
READY_POLL_S = 0.1  # wait_ready looks at the sim process this often [s]
EXPORT_TIMEOUT_S = 60.0  # longest wait for the sim process to send a run's files


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Ctrl+C and SIGTERM (which `python -m app` turns into KeyboardInterrupt) wait until
    the block has run, in the main thread; elsewhere signals never interrupt."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {signum: signal.signal(signum, lambda number, _frame: caught.append(number))
                for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if caught:
            signal.raise_signal(caught[0])  # to the handler of before


class SimProcessError(RuntimeError):
    """The simulation could not start (the walker failed to build, or its process died),
    or did not answer."""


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
        with _interrupts_deferred():  # a half-started child would fail to unpickle its args
            self._process.start()
        self._send_end.close()  # the child holds its own copy
        self._export_send_end.close()
        self._receiver.start()
        self._export_receiver.start()

    def wait_ready(self, timeout_s: float) -> RunnerState:
        """Block until the walker is built and a first state is published. Fails as soon
        as the sim process has ended without that, or after `timeout_s` (a runaway guard:
        on a busy machine building the walker takes a minute or more)."""
        end = time.monotonic() + timeout_s
        while not self._ready.wait(READY_POLL_S):
            # An ended process may still have its error on the way to the receiver thread.
            if not self._process.is_alive() and not self._ready.wait(STOP_TIMEOUT_S):
                raise SimProcessError("the simulation process ended before it started "
                                      f"(exit code {self._process.exitcode})")
            if not self._ready.is_set() and time.monotonic() > end:
                raise SimProcessError(f"the simulation did not start within {timeout_s} s")
        if self._startup_error is not None:
            raise SimProcessError(f"the walker could not be built: {self._startup_error}")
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
            SimProcessError: no answer within `timeout_s`, or the sim process failed.
        """
        with self._exports_lock:
            request = self._next_export
            self._next_export += 1
            done: threading.Event = threading.Event()
            self._exports[request] = (done, [])
        self.submit(Export(request))
        try:
            if not done.wait(timeout_s):
                raise SimProcessError(f"the simulation sent no run within {timeout_s} s")
            reply = self._exports[request][1][0]
        finally:
            with self._exports_lock:
                del self._exports[request]
        if isinstance(reply, str):
            raise SimProcessError(f"the run's files could not be built: {reply}")
        return reply

    @property
    def preset_names(self) -> tuple[str, ...]:
        return tuple(self._presets)

    @property
    def alive(self) -> bool:
        """The sim process runs (False before start and once it has ended)."""
        return self._process.is_alive()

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

"""The Exercises tab's checks, run off the GUI thread and outside the app's process.

A check walks a robot in DART or runs the feasibility check: seconds to a minute of
work that must not hold up the page, the callbacks or the class's walk. `ExerciseChecks`
queues the pages' requests and runs them one at a time, each in a child process
(`python -m walking.exercises check ID ... --json`, at a lower priority than the sim
process), reading its progress and result lines as they come; each page is told through
the callbacks it gave. One at a time: on two cores a class pressing Check together must
not starve the shared walk.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

CHECK_NICENESS = 10  # the check's child process runs this much below the app
STOP_JOIN_S = 5.0
MAX_LINE_CHARS = 100_000  # a result line is a few kB; anything longer is not ours


@dataclass(frozen=True)
class CheckRequest:
    """One page's request: check `words` (the command line's answer) for `exercise_id`."""

    client_id: int
    exercise_id: str
    words: tuple[str, ...]
    on_progress: Callable[[str], None]
    on_done: Callable[[dict[str, Any]], None]  # the result (or {"bad_answer": ...})


def check_command(exercise_id: str, words: tuple[str, ...]) -> list[str]:
    return [sys.executable, "-m", "walking.exercises", "check", exercise_id, *words, "--json"]


class ExerciseChecks:
    """A queue of checks and the one thread that runs them (see the module docstring)."""

    def __init__(self) -> None:
        self._queue: queue.Queue[CheckRequest | None] = queue.Queue()
        self._lock = threading.Lock()
        self._pending: set[int] = set()  # pages with a check queued or running
        self._process: subprocess.Popen[str] | None = None
        self._running = False  # a check is running now
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._run, name="exercise-checks", daemon=True)
        self._thread.start()
        self.checks_run = 0

    def submit(self, request: CheckRequest) -> int | None:
        """Queue `request`; returns how many checks are ahead of it, or None if this page
        has one queued or running already (one at a time per page)."""
        with self._lock:
            if request.client_id in self._pending or self._stopped.is_set():
                return None
            self._pending.add(request.client_id)
            ahead = self._queue.qsize() + int(self._running)
        self._queue.put(request)
        return ahead

    def pending(self, client_id: int) -> bool:
        with self._lock:
            return client_id in self._pending

    def stop(self) -> None:
        self._stopped.set()
        self._queue.put(None)
        with self._lock:
            process = self._process
        if process is not None and process.poll() is None:
            process.kill()
        self._thread.join(STOP_JOIN_S)

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        while not self._stopped.is_set():
            request = self._queue.get()
            if request is None:
                return
            with self._lock:
                self._running = True
            try:
                result = self._check(request)
            except Exception as err:  # noqa: BLE001 -- a page must hear of it
                result = {"exercise": request.exercise_id, "error": f"{err!r}"}
            with self._lock:
                self._pending.discard(request.client_id)
                self._running = False
                self.checks_run += 1
            if not self._stopped.is_set():
                _tell(request.on_done, result)

    def _check(self, request: CheckRequest) -> dict[str, Any]:
        process = subprocess.Popen(check_command(request.exercise_id, request.words),
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        with self._lock:
            self._process = process
        try:
            os.setpriority(os.PRIO_PROCESS, process.pid, CHECK_NICENESS)
        except (AttributeError, OSError):  # not on this system, or already ended
            pass
        result: dict[str, Any] | None = None
        last_text = ""  # the last line that was not ours (an error's, or a print's)
        assert process.stdout is not None
        for line in process.stdout:
            if len(line) > MAX_LINE_CHARS:
                continue
            try:
                message = json.loads(line)
            except json.JSONDecodeError:
                message = None
            if not isinstance(message, dict):
                last_text = line.strip() or last_text
                continue
            if "progress" in message and len(message) == 1:
                _tell(request.on_progress, str(message["progress"]))
            else:
                result = message
        process.wait()
        with self._lock:
            self._process = None
        if result is None:
            result = {"exercise": request.exercise_id,
                      "error": last_text or f"exit code {process.returncode}"}
        return result


def _tell(callback: Callable[[Any], None], value: Any) -> None:
    """Call a page's callback; a page gone meanwhile (its controls removed) is no reason
    to stop the checks of the others."""
    try:
        callback(value)
    except Exception:  # noqa: BLE001 -- the page is gone; the next check goes on
        pass

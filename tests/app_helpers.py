"""Helpers shared by the app tests.

Waits follow events and the simulation's progress, never a wall-clock budget: on a
loaded 2-core machine the sim may run at a tenth of real time and a page take many
seconds to draw. A wait fails when what it waits for can no longer come (the sim
process died; the sim ran `within_sim_s` past the start without it), or after RUNAWAY_S
(a hang, not a slow machine; the tests' pytest timeouts are runaway guards as well).
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from tests.conftest import RUNAWAY_S  # a wait this long is a hang

POLL_S = 0.02
READ_WINDOW_S = 0.1  # read_until looks at what arrived this often
APP_TEST_TIMEOUT_S = 900  # pytest's limit for a test that runs the app (a runaway guard)
HOG_CODE = "while True:\n    pass\n"


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition: Callable[[], bool], timeout_s: float,
             what: str = "condition", poll_s: float = POLL_S) -> None:
    """Poll `condition` until it holds; AssertionError after `timeout_s`."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if condition():
            return
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def wait_event(condition: Callable[[], bool], what: str, poll_s: float = POLL_S) -> None:
    """Wait until `condition` holds: an event in the app's process (a callback ran, the
    renderer drew, the gate counted), or what a page shows. Runaway guard only."""
    wait_for(condition, RUNAWAY_S, what, poll_s)


def wait_sim(app: Any, condition: Callable[[Any], bool], what: str,
             within_sim_s: float | None = None) -> Any:
    """Wait until `condition(state)` holds for the sim's published state; the state.

    Fails at once if the sim process is gone, and if `within_sim_s` is given, once the
    sim has run that far past the first state looked at without the condition holding.
    """
    runner = app.runner
    start_t = runner.state().snapshot.t
    end = time.monotonic() + RUNAWAY_S
    while time.monotonic() < end:
        state = runner.state()
        if condition(state):
            return state
        if not runner.alive:
            raise AssertionError(f"the sim process ended while waiting for {what}")
        if within_sim_s is not None and state.snapshot.t > start_t + within_sim_s:
            raise AssertionError(f"the sim ran {within_sim_s} s (t = {start_t:.3f} to "
                                 f"{state.snapshot.t:.3f} s) without {what}")
        time.sleep(POLL_S)
    raise AssertionError(f"no {what} after {RUNAWAY_S} s (runaway guard)")


def wait_processed(app: Any, seq: int, what: str = "the command") -> Any:
    """Wait until the sim process has applied every command up to `seq`; the state."""
    return wait_sim(app, lambda s: s.processed_seq >= seq, f"{what} applied (seq {seq})")


def wait_applied(app: Any, key: str, before_seq: int, what: str | None = None) -> Any:
    """Wait until the callback of control `key` has submitted a command after
    `before_seq` (its `pending_seq` then), and the sim process has applied it; the state."""
    what = what or f"the change of {key}"
    controls = app.controls
    wait_event(lambda: controls.pending_seq(key) > before_seq, f"the callback of {what}")
    return wait_processed(app, controls.pending_seq(key), what)


@contextlib.contextmanager
def cpu_hogs(count: int | None = None) -> Iterator[None]:
    """`count` processes that keep a core busy each while the block runs, as other work
    on a shared machine does (default: one per core but one, at least one: the other
    core of a 2-core machine)."""
    count = count if count is not None else max(1, (os.cpu_count() or 1) - 1)
    hogs = [subprocess.Popen([sys.executable, "-c", HOG_CODE]) for _ in range(count)]
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
        for hog in hogs:
            hog.wait()


def read_until(client: Any, done: Callable[[list[dict]], bool], what: str) -> list[dict]:
    """Every message a raw client (app.wire_client.RawClient) receives until
    `done(messages so far)` holds; AssertionError after RUNAWAY_S."""
    messages: list[dict] = []
    end = time.monotonic() + RUNAWAY_S
    while not done(messages):
        assert time.monotonic() < end, f"no {what} after {RUNAWAY_S} s (runaway guard)"
        messages += client.read(READ_WINDOW_S)
    return messages

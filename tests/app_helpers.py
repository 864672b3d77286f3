"""Helpers shared by the app tests."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator

POLL_S = 0.02


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition: Callable[[], bool], timeout_s: float,
             what: str = "condition") -> None:
    """Poll `condition` until it holds; AssertionError after `timeout_s`."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if condition():
            return
        time.sleep(POLL_S)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


HOG_CODE = "while True:\n    pass\n"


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

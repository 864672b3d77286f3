"""What went wrong anywhere in the app's server side (GUI callbacks, viser's event loop,
the websocket library's connection handler), counted by kind, so that tests and the
status can check it instead of scraping stderr; and `guarded`, the wrapper that makes a
GUI callback record its exception instead of letting viser's pool print it."""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable
from typing import Any

from app.notices import NoticeBoard

ERROR_HISTORY = 200
# The websocket library's server side: its connection handler and the connections it
# serves log here. Not its parent "websockets": a client of the library in the same
# process (a test's raw client) logs to "websockets.client", and its errors are not ours.
WEBSOCKET_LOGGER = "websockets.server"


class ErrorLog:
    """Thread-safe counts and latest texts of server-side errors, by kind."""

    def __init__(self, history: int = ERROR_HISTORY) -> None:
        self._lock = threading.Lock()
        self._latest: collections.deque[tuple[str, str]] = collections.deque(maxlen=history)
        self.counts: collections.Counter[str] = collections.Counter()

    def record(self, kind: str, text: str) -> None:
        with self._lock:
            self.counts[kind] += 1
            self._latest.append((kind, text))

    def latest(self, kind: str | None = None) -> list[str]:
        with self._lock:
            return [t for k, t in self._latest if kind is None or k == kind]

    def total(self, kind: str | None = None) -> int:
        with self._lock:
            return sum(self.counts.values()) if kind is None else self.counts[kind]


class WebsocketErrors(logging.Handler):
    """Feeds ERROR records of the websocket library (a connection handler that raised,
    e.g. on a frame that is not msgpack) into the ErrorLog, as kind "connection"."""

    def __init__(self, errors: ErrorLog) -> None:
        super().__init__(level=logging.ERROR)
        self._errors = errors

    def emit(self, record: logging.LogRecord) -> None:
        detail = f": {record.exc_info[1]!r}" if record.exc_info else ""
        self._errors.record("connection", f"{record.getMessage()}{detail}")

    def attach(self) -> None:
        logging.getLogger(WEBSOCKET_LOGGER).addHandler(self)

    def detach(self) -> None:
        logging.getLogger(WEBSOCKET_LOGGER).removeHandler(self)


def guarded(errors: ErrorLog, notices: NoticeBoard, name: str,
            fn: Callable[..., Any]) -> Callable[..., None]:
    """`fn` as a GUI callback that never raises: an exception is recorded, counted and
    posted as an error notice (viser's pool would only print it).

    Events without a client (client_id None) are ignored: viser runs the callbacks
    synchronously when the app itself assigns `.value` (its write-back of the
    authoritative value), and that is not a request. (Re-running the preset callback on
    a write-back would reload the preset over every change made since.)
    """

    def callback(*args: Any) -> None:
        if args and hasattr(args[0], "client_id") and args[0].client_id is None:
            return
        try:
            fn(*args)
        except Exception as err:  # noqa: BLE001 -- recorded, and the user is told
            errors.record("callback", f"{name}: {err!r}")
            notices.post("error", f"internal error in {name}: {err!r}")

    return callback

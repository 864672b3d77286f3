"""Messages for the user: GUI callbacks, the gate and the renderer post them here, and
so does the sim process (its notices come over the pipe, `app.sim_proxy`); the renderer
shows the latest in the panel and as toasts."""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass

NOTICE_HISTORY = 50


@dataclass(frozen=True)
class Notice:
    """A message for the user. `id` increases by one per notice."""

    id: int
    level: str  # "info", "warning" or "error"
    text: str


class NoticeBoard:
    """Thread-safe list of the latest notices."""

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

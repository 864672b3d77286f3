"""The boundary between viser's websocket and the app.

Every client message that could change something passes `ClientGate` first, on viser's
event-loop thread, before viser applies it to a control's state or echoes it to the
other clients:

- a GuiUpdateMessage must name a known control, carry only a "value", and that value
  must be of the control's type and of bounded size (viser would otherwise cast it with
  ``type(old)(new)``: a 400-digit integer raises inside viser's task, ``bool("false")``
  is True, and a megabyte string would be stored and broadcast). What passes is still
  only a request: the app's callbacks validate its meaning and the sim process keeps its
  own store.
- teacher mode: only the teacher's clients may change anything. A watcher's update is
  dropped here (so nobody else ever sees it), the watcher is sent the control's current
  value back and a notice.
- share-tunnel requests (which would open a public URL to this machine) are refused for
  every client; the share button is hidden as well.

The gate reaches viser's handlers through `app.viser_adapter` alone, which works with
the pinned viser version only: with another one, `install` returns False and says why
(`problem`), and viser runs unguarded (the callbacks and the sim process still validate
every value). What goes wrong on the way is recorded in the `app.error_log.ErrorLog`.
"""

from __future__ import annotations

import asyncio
import enum
import hmac
import math
import threading
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser

from app.error_log import ErrorLog, WebsocketErrors
from app.notices import NoticeBoard
from app.viser_adapter import (
    ClientConnection,
    GuiUpdateMessage,
    InputView,
    ServerInternals,
    ShareUrlDisconnect,
    ShareUrlRequest,
    ViserMismatch,
)

# --- limits on what a client may send ---
MAX_UUID_CHARS = 64  # viser's uuids are 32 hex digits
MAX_TEXT_CHARS = 200  # longest string accepted for a dropdown (ours are < 40)
SHOWN_VALUE_CHARS = 32  # a rejected value is quoted up to this many characters
# --- flood control: a token bucket per client for GUI updates. viser's web client sends
# one update per animation frame while a slider is dragged (<= 60 per s); beyond the
# bucket, updates are dropped before any work is done on them, so that one flooding
# client cannot starve the simulation of the GIL.
UPDATES_PER_S = 120.0
UPDATE_BURST = 120.0
# --- teacher mode ---
TOKEN_QUERY_KEY = "token"  # ws://host:port/?token=... on the websocket URL
REFUSAL_NOTICE_PERIOD_S = 1.0  # at most one "you are watching" toast per client per second
REFUSAL_TOAST_S = 4.0


class Role(enum.Enum):
    CONTROLLER = "controller"  # teacher mode off: every client controls
    TEACHER = "teacher"
    WATCHER = "watcher"


@dataclass
class GateCounters:
    """What the gate dropped (read by tests and benchmarks; written on the event loop)."""

    malformed: int = 0  # not a {"value": ...} update of a known control
    bad_value: int = 0  # wrong type or size for the control
    refused_watcher: int = 0  # teacher mode: a watcher tried to control
    rate_limited: int = 0  # over the client's update budget
    share_refused: int = 0


class ClientGate:
    """Wraps viser's handlers for client messages; see the module docstring.

    Args:
        server: the viser server (its handlers are wrapped, through app.viser_adapter).
        notices: the app's notice board (rejections are posted there).
        errors: where server-side errors are recorded.
        teacher_token: None: every client controls. Otherwise teacher mode: a client
            whose websocket URL carries ``?token=<teacher_token>`` is a teacher, and so
            is the first client to connect while no client holds the "first seat".
    """

    def __init__(self, server: viser.ViserServer, notices: NoticeBoard, errors: ErrorLog,
                 teacher_token: str | None = None) -> None:
        self._server = server
        self._notices = notices
        self._errors = errors
        self._token = teacher_token
        self._lock = threading.Lock()
        self._roles: dict[int, Role] = {}
        self._connections: dict[int, ClientConnection] = {}  # by client id
        self._seat: int | None = None  # the client holding the first-connected seat
        self._last_refusal_s: dict[int, float] = {}
        self._buckets: dict[int, tuple[float, float]] = {}  # id -> (tokens, at time)
        self.counters = GateCounters()
        self._watchers_may_use: set[str] = set()  # uuids of inputs a watcher may use
        self.installed = False
        self.problem = ""  # why the gate is not installed
        self._log_handler = WebsocketErrors(errors)

    @property
    def teacher_mode(self) -> bool:
        return self._token is not None

    # ------------------------------------------------------------------ install
    def install(self) -> bool:
        """Wrap viser's handlers. Returns False (viser unchanged; `problem` says why)
        unless the installed viser is the pinned one (app.viser_adapter)."""
        try:
            internals = ServerInternals(self._server)
        except ViserMismatch as err:
            self.problem = str(err)
            return False
        self._internals = internals
        originals = internals.handlers_of(GuiUpdateMessage)
        internals.replace_handlers(GuiUpdateMessage, self._gated(originals))
        internals.remove_handlers(ShareUrlDisconnect)
        internals.replace_handlers(ShareUrlRequest, self._refuse_share)
        internals.on_connect(self._on_connect)
        internals.on_disconnect(self._on_disconnect)
        internals.on_loop_error(self._on_loop_error)
        self._log_handler.attach()
        internals.wrap_uuid_handlers(self._uuid_checked)
        self.installed = True
        return True

    def _gated(self, handlers: list[Callable[..., Any]]) -> Callable[..., Any]:
        """viser's GUI-update `handlers`, run only for what `_admit` admits."""

        async def gated(client_id: int, message: GuiUpdateMessage) -> None:
            if not self._admit(client_id, message):
                return
            await _run_handlers(handlers, client_id, message)

        return gated

    def _own_page_gated(self, client_id: int, handlers: list[Callable[..., Any]]
                        ) -> Callable[..., Any]:
        """viser's handlers of a client's own GUI updates (the page's own controls, such
        as the Exercises tab's), run only for a value of the control's type and size
        and within the client's budget. A watcher may use its own page's controls."""

        async def gated(sender: int, message: GuiUpdateMessage) -> None:
            uuid, updates = getattr(message, "uuid", None), getattr(message, "updates", None)
            control = None  # a malformed message is the wrapped handlers' to drop
            if isinstance(uuid, str) and len(uuid) <= MAX_UUID_CHARS \
                    and isinstance(updates, dict):
                control = self._internals.client_input_view(client_id, uuid)
            if control is not None:
                if not self._within_budget(client_id):
                    self.counters.rate_limited += 1
                    return
                if set(updates) != {"value"} or value_problem(
                        control.value, updates["value"], control.options):
                    self.counters.bad_value += 1
                    return
            await _run_handlers(handlers, sender, message)

        return gated

    def uninstall_logging(self) -> None:
        self._log_handler.detach()

    def _on_loop_error(self, loop: asyncio.AbstractEventLoop, context: dict) -> None:
        err = context.get("exception")
        self._errors.record("event_loop", f"{context.get('message', '')}: {err!r}")

    def _uuid_checked(self, callback: Callable[..., Any]) -> Callable[..., Any]:
        """`callback`, a handler of a message naming a `uuid` (GUI updates, button holds,
        form submits, commands...), run only if that is a short string: viser looks it
        up in a dict, and a list there raises inside viser's task."""

        async def checked(client_id: int, message: Any) -> None:
            uuid = getattr(message, "uuid", None)
            if not isinstance(uuid, str) or len(uuid) > MAX_UUID_CHARS:
                self.counters.malformed += 1
                return
            if isinstance(message, GuiUpdateMessage) and not (
                    isinstance(message.updates, dict) and set(message.updates) == {"value"}):
                self.counters.malformed += 1
                return
            result = callback(client_id, message)
            if asyncio.iscoroutine(result):
                await result

        return checked

    # ------------------------------------------------------------------ roles
    def _on_connect(self, connection: ClientConnection) -> None:
        client_id = connection.client_id
        with self._lock:
            self._connections[client_id] = connection
        # The client's own handlers (viser's per-client GUI and scene) were registered
        # just before this callback runs, and before any message of this client.
        connection.wrap_uuid_handlers(self._uuid_checked)
        connection.wrap_gui_updates(lambda handlers: self._own_page_gated(client_id,
                                                                          handlers))
        self.role(client_id)

    def _on_disconnect(self, client_id: int) -> None:
        with self._lock:
            self._connections.pop(client_id, None)
            self._roles.pop(client_id, None)
            self._last_refusal_s.pop(client_id, None)
            self._buckets.pop(client_id, None)
            if self._seat == client_id:
                self._seat = None

    def role(self, client_id: int) -> Role:
        """The client's role, decided once, when it connects."""
        with self._lock:
            role = self._roles.get(client_id)
            if role is not None:
                return role
            if self._token is None:
                role = Role.CONTROLLER
            elif self._presented_token(client_id):
                role = Role.TEACHER
            elif self._seat is None and client_id in self._connections:
                self._seat = client_id
                role = Role.TEACHER
            else:
                role = Role.WATCHER
            self._roles[client_id] = role
            return role

    def may_control(self, client_id: int) -> bool:
        return self.role(client_id) is not Role.WATCHER

    def _presented_token(self, client_id: int) -> bool:
        """True if the client's websocket URL carries the teacher token (lock held)."""
        path = self._internals.websocket_path(client_id)
        query = urllib.parse.parse_qs(urllib.parse.urlsplit(path).query)
        presented = query.get(TOKEN_QUERY_KEY, [""])[0]
        return bool(presented) and hmac.compare_digest(presented.encode(),
                                                       str(self._token).encode())

    # ------------------------------------------------------------------ messages
    def _within_budget(self, client_id: int) -> bool:
        now = time.monotonic()
        tokens, then = self._buckets.get(client_id, (UPDATE_BURST, now))
        tokens = min(UPDATE_BURST, tokens + (now - then) * UPDATES_PER_S)
        if tokens < 1.0:
            self._buckets[client_id] = (tokens, now)
            return False
        self._buckets[client_id] = (tokens - 1.0, now)
        return True

    def _admit(self, client_id: int, message: GuiUpdateMessage) -> bool:
        if (isinstance(message.uuid, str) and self._internals.input_view(message.uuid) is None
                and self._internals.client_input_view(client_id, message.uuid) is not None):
            return False  # the page's own control: its connection's handler applies it
        if not self._within_budget(client_id):
            self.counters.rate_limited += 1
            return False
        uuid, updates = message.uuid, message.updates
        if (not isinstance(uuid, str) or len(uuid) > MAX_UUID_CHARS
                or not isinstance(updates, dict) or set(updates) != {"value"}):
            self.counters.malformed += 1
            return False
        control = self._internals.input_view(uuid)
        if control is None:
            self.counters.malformed += 1
            return False
        if not self.may_control(client_id) and uuid not in self._watchers_may_use:
            self.counters.refused_watcher += 1
            self._resync_client(client_id, uuid, control)
            self._tell_watcher(client_id)
            return False
        problem = value_problem(control.value, updates["value"], control.options)
        if problem:
            self.counters.bad_value += 1
            self._notices.post("warning", f"rejected: {control.label}: {problem}")
            self._resync_client(client_id, uuid, control)
            return False
        return True

    def let_watchers_use(self, handles: list[Any]) -> None:
        """Teacher mode: these inputs only act for the client using them (a download,
        its own camera), so watchers may use them too."""
        if self.installed:
            self._watchers_may_use = {self._internals.uuid_of(h) for h in handles}

    def show_watcher_disabled(self, client_id: int) -> int:
        """Send a watcher its page's inputs disabled, but those it may use. Returns how
        many (0 without the gate, whose viser internals it needs)."""
        if not self.installed:
            return 0
        with self._lock:
            connection = self._connections.get(client_id)
        if connection is None:
            return 0
        uuids = [u for u in self._internals.input_uuids() if u not in self._watchers_may_use]
        for uuid in uuids:
            connection.send_disabled(uuid)
        return len(uuids)

    def _resync_client(self, client_id: int, uuid: str, control: InputView) -> None:
        """Send one client the control's current value (its browser shows its own)."""
        with self._lock:
            connection = self._connections.get(client_id)
        if connection is not None and not control.is_button:
            connection.send_value(uuid, control.value)

    def _tell_watcher(self, client_id: int) -> None:
        now = time.monotonic()
        with self._lock:
            if now - self._last_refusal_s.get(client_id, -math.inf) < REFUSAL_NOTICE_PERIOD_S:
                return
            self._last_refusal_s[client_id] = now
        client = self._server.get_clients().get(client_id)
        if client is not None:
            client.add_notification(
                "Watching only", "Teacher mode: only the teacher can change the "
                "simulation. Your change was not applied.", auto_close_seconds=REFUSAL_TOAST_S,
                color="yellow")

    def _refuse_share(self, client_id: int, message: ShareUrlRequest) -> None:
        self.counters.share_refused += 1
        self._notices.post("warning", "a public share link was requested and refused: this "
                           "app never opens a tunnel")


def value_problem(current: Any, value: Any, options: tuple[str, ...] | None = None) -> str:
    """Why `value` cannot replace a control value of `current`'s type ("" if it can).

    Type, size and, for a dropdown, its `options`: the meaning (ranges) is checked by
    the app's callbacks and again by the sim process.
    """
    shown = repr(value)
    shown = shown if len(shown) <= SHOWN_VALUE_CHARS else shown[:SHOWN_VALUE_CHARS] + "..."
    if isinstance(current, bool):
        return "" if isinstance(value, bool) else f"{shown} is not true or false"
    if isinstance(current, float):
        # viser's web client sends numbers as numbers; viser itself would cast a text
        # ("1_000", "1e999") or a bool with float().
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"{shown} is not a number"
        try:
            number = float(value)
        except OverflowError:
            return f"{shown} is too large"
        return "" if math.isfinite(number) else f"{shown} is not finite"
    if isinstance(current, str):
        if not isinstance(value, str):
            return f"{shown} is not a text"
        if len(value) > MAX_TEXT_CHARS:
            return f"a {len(value)}-character text (at most {MAX_TEXT_CHARS})"
        if options is not None and value not in options:
            return f"{shown} is not one of {list(options)}"
        return ""
    return f"{type(current).__name__} controls accept no client updates"


async def _run_handlers(handlers: list[Callable[..., Any]], client_id: int,
                        message: GuiUpdateMessage) -> None:
    """viser's GUI-update handlers for an admitted message, each awaited if it is async."""
    for handler in handlers:
        result = handler(client_id, message)
        if asyncio.iscoroutine(result):
            await result

"""The only module of the app that touches viser's private parts, for the guard
(`app.guard.ClientGate`), and only with the viser version it was written against.

viser has no public hook that runs before it applies a client's message: the gate wraps
the message handlers of its websocket server (`_websock_server._incoming_handlers`, and
each client connection's own), looks controls up by uuid
(`gui._gui_input_handle_from_uuid`, then the handle's `_impl` state), reads the
websocket URL a client connected with (`_live_connections`) and hears of errors on
viser's event loop (`_background_event_loop`). Those names are viser 1.1.1's
(PINNED_VISER_VERSION, pinned in pyproject.toml). With another version installed,
`ServerInternals` refuses to start (`ViserMismatch`, naming both versions) and the app
runs with the guard off, rather than with a guard that misreads viser.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser
from viser._messages import GuiUpdateMessage, ShareUrlDisconnect, ShareUrlRequest

__all__ = ["PINNED_VISER_VERSION", "ClientConnection", "GuiUpdateMessage", "InputView",
           "ServerInternals", "ShareUrlDisconnect", "ShareUrlRequest", "ViserMismatch",
           "version_problem"]

# The viser of pyproject.toml's `viser==` pin (tests/test_guard.py checks they agree).
PINNED_VISER_VERSION = "1.1.1"

Handler = Callable[[int, Any], Any]  # (client id, message) -> None or a coroutine


class ViserMismatch(RuntimeError):
    """The installed viser is not the one the adapter was written for."""


def version_problem(installed: str | None = None) -> str | None:
    """Why the adapter cannot be used with viser `installed` (default: the installed
    one), or None if it is the pinned version."""
    installed = viser.__version__ if installed is None else installed
    if installed == PINNED_VISER_VERSION:
        return None
    return (f"viser {installed} is installed, but the app's guard reads the internals of "
            f"viser {PINNED_VISER_VERSION} (pyproject.toml pins viser=="
            f"{PINNED_VISER_VERSION}); the guard stays off (the callbacks and the sim "
            f"process still validate every value). Install viser=={PINNED_VISER_VERSION}")


def names_uuid(message_type: type) -> bool:
    """True for message types that carry a control's `uuid` (GUI updates, button holds,
    form submits, commands...)."""
    return "uuid" in getattr(message_type, "__dataclass_fields__", {})


def wrap_uuid_handlers(handlers: dict, wrap: Callable[[Handler], Handler]) -> None:
    """Replace each handler of a message type naming a uuid by `wrap(handler)`."""
    for kind, callbacks in list(handlers.items()):
        if names_uuid(kind):
            handlers[kind] = [wrap(cb) for cb in callbacks]


@dataclass(frozen=True)
class InputView:
    """What the gate reads of a GUI input, at one moment."""

    value: Any
    label: str
    options: tuple[str, ...] | None  # a dropdown's choices (None for other inputs)
    is_button: bool


class ClientConnection:
    """One client's connection, as the gate uses it."""

    def __init__(self, connection: Any) -> None:
        self._connection = connection
        self.client_id: int = connection.client_id

    def send_value(self, uuid: str, value: Any) -> None:
        """Show this client `value` in control `uuid` (nobody else is sent it)."""
        self._connection.queue_message(GuiUpdateMessage(uuid, {"value": value}))

    def send_disabled(self, uuid: str) -> None:
        """Show this client control `uuid` disabled (greyed out; nobody else's changes).
        viser's updates carry only the fields they change, so the later value updates
        every client is sent leave it disabled."""
        self._connection.queue_message(GuiUpdateMessage(uuid, {"disabled": True}))

    def wrap_uuid_handlers(self, wrap: Callable[[Handler], Handler]) -> None:
        """As `ServerInternals.wrap_uuid_handlers`, for this client's own handlers
        (viser's per-client GUI and scene)."""
        handlers = getattr(self._connection, "_incoming_handlers", None)
        if isinstance(handlers, dict):
            wrap_uuid_handlers(handlers, wrap)

    def wrap_gui_updates(self, wrap: Callable[[list[Handler]], Handler]) -> None:
        """Make `wrap(handlers)` the only handler of this client's own GUI updates (its
        per-client controls), `handlers` being viser's."""
        handlers = getattr(self._connection, "_incoming_handlers", None)
        if isinstance(handlers, dict) and handlers.get(GuiUpdateMessage):
            handlers[GuiUpdateMessage] = [wrap(list(handlers[GuiUpdateMessage]))]


class ServerInternals:
    """The private parts of one ViserServer the gate uses.

    Raises:
        ViserMismatch: another viser version, or its internals are not where viser
            1.1.1 keeps them.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        problem = version_problem()
        if problem is not None:
            raise ViserMismatch(problem)
        interface = getattr(server, "_websock_server", None)
        handlers = getattr(interface, "_incoming_handlers", None)
        inputs = getattr(server.gui, "_gui_input_handle_from_uuid", None)
        if not isinstance(handlers, dict) or not handlers.get(GuiUpdateMessage) \
                or not isinstance(inputs, dict):
            raise ViserMismatch(f"viser {viser.__version__}'s message handlers or GUI inputs "
                                "are not where the app's guard looks for them; the guard "
                                "stays off")
        self._server = server
        self._interface = interface
        self._handlers: dict = handlers
        self._inputs: dict = inputs

    # ------------------------------------------------------------------ handlers
    def handlers_of(self, message_type: type) -> list[Handler]:
        """viser's handlers of `message_type` now (a copy)."""
        return list(self._handlers.get(message_type, []))

    def replace_handlers(self, message_type: type, handler: Handler) -> None:
        """Make `handler` the only handler of `message_type`."""
        self.remove_handlers(message_type)
        self._interface.register_handler(message_type, handler)

    def remove_handlers(self, message_type: type) -> None:
        """Handle no message of `message_type` (viser drops it)."""
        if message_type in self._handlers:
            self._interface.unregister_handler(message_type)

    def wrap_uuid_handlers(self, wrap: Callable[[Handler], Handler]) -> None:
        """Replace each server-level handler of a message naming a uuid by
        `wrap(handler)`."""
        wrap_uuid_handlers(self._handlers, wrap)

    def on_connect(self, callback: Callable[[ClientConnection], None]) -> None:
        """`callback` runs for each new connection, after viser registered the client's
        own handlers and before any message of the client is handled."""
        self._interface.on_client_connect(lambda conn: callback(ClientConnection(conn)))

    def on_disconnect(self, callback: Callable[[int], None]) -> None:
        """`callback(client_id)` runs when a connection ends."""
        self._interface.on_client_disconnect(lambda conn: callback(conn.client_id))

    def on_loop_error(self, handler: Callable[[Any, dict], None]) -> None:
        """`handler(loop, context)` hears of exceptions nobody caught on viser's event
        loop (asyncio's exception handler)."""
        loop = getattr(self._interface, "_background_event_loop", None)
        if loop is not None:
            loop.call_soon_threadsafe(loop.set_exception_handler, handler)

    # ------------------------------------------------------------------ state
    def websocket_path(self, client_id: int) -> str:
        """The path and query of the websocket URL the client connected with ("" if it
        is gone)."""
        connection = getattr(self._interface, "_live_connections", {}).get(client_id)
        request = getattr(connection, "request", None)
        return getattr(request, "path", "") or ""

    def input_uuids(self) -> list[str]:
        """The uuids of the shared GUI's inputs (buttons, sliders, ...) now."""
        return [uuid for uuid, handle in list(self._inputs.items())
                if not handle._impl.removed]

    @staticmethod
    def uuid_of(handle: Any) -> str:
        """The uuid of a GUI handle (what its client messages name)."""
        return str(handle._impl.uuid)

    def input_view(self, uuid: str) -> InputView | None:
        """The GUI input `uuid` of the server's shared GUI (None: no such input, or it
        was removed)."""
        return _view(self._inputs.get(uuid))

    def client_input_view(self, client_id: int, uuid: str) -> InputView | None:
        """The GUI input `uuid` of client `client_id`'s own GUI (None: no such input)."""
        client = self._server.get_clients().get(client_id)
        inputs = getattr(getattr(client, "gui", None), "_gui_input_handle_from_uuid", None)
        return _view(inputs.get(uuid)) if isinstance(inputs, dict) else None


def _view(handle: Any) -> InputView | None:
    """What the gate reads of a GUI input's handle (None: none, or removed)."""
    if handle is None or handle._impl.removed:
        return None
    state = handle._impl
    options = getattr(state.props, "options", None)
    return InputView(state.value, getattr(state.props, "label", state.uuid),
                     tuple(options) if options is not None else None, state.is_button)


"""The teaching app's lifecycle: `TeachingApp` builds the viser server, its guard, the
side panel and the sim process's proxy, starts them, and stops them.

Threads and processes, and the module each one's code lives in:
- viser's event loop: the guard (`app.guard`) judges every client message first;
- viser's callback pool: the side panel's callbacks (`app.controls`) validate a value
  and submit a command;
- the sim process (`app.sim_process`, behind `app.sim_proxy.SimRunner`): the only code
  that touches the Walker;
- the renderer thread (`app.render_loop`): draws the latest published state, shows
  notices, and writes the authoritative values back into the controls;
- a thread per download (`app.download`).
"""

from __future__ import annotations

import secrets
import socket
import sys

import viser

from app.controls import Controls, show_role
from app.download import RunDownloads
from app.error_log import ErrorLog, guarded
from app.guard import ClientGate
from app.notices import NoticeBoard
from app.render_loop import RenderLoop
from app.sim_proxy import SimRunner
from view.meshes import RobotMeshes
from view.scene import SceneRenderer
from walking.errors import ParameterError
from walking.presets import PRESETS

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
DEFAULT_PRESET = "classroom"
TEACHER_TOKEN_BYTES = 16
# Longest wait for the sim process's first state [s]: a runaway guard (building the walker
# takes seconds on a quiet machine, minutes on a very busy one); a sim process that ends
# before it is ready fails the start at once.
START_TIMEOUT_S = 600.0


class PortInUseError(OSError):
    """The requested port is taken (viser would silently move to another one)."""


def port_is_free(host: str, port: int) -> bool:
    """True if a listening socket could bind (host, port) now.

    Raises:
        socket.gaierror: `host` is not an address or a name that resolves.
    """
    family, kind, proto, _name, address = socket.getaddrinfo(
        host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)[0]
    with socket.socket(family, kind, proto) as probe:
        # Like the server's own socket: a port left in TIME_WAIT counts as free.
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError:
            return False
    return True


class TeachingApp:
    """The whole app: viser server, guard, sim runner, side panel and renderer.

    Args:
        host, port: where to serve. The port must be free (PortInUseError otherwise).
        preset: the parameter set the walk starts with.
        verbose: let viser print its own banner.
        teacher: teacher mode: only the teacher controls, the other clients watch. The
            teacher is whoever opens `teacher_url` (it carries a secret token) and, while
            nobody holds it, the first client to connect (see `app.guard.ClientGate`).
        teacher_token: the secret (default: a random one; only meaningful with teacher).
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 preset: str = DEFAULT_PRESET, verbose: bool = False,
                 teacher: bool = False, teacher_token: str | None = None) -> None:
        if preset not in PRESETS:
            raise ParameterError(f"unknown preset {preset!r}; available: {sorted(PRESETS)}")
        if not port_is_free(host, port):
            raise PortInUseError(f"port {port} on {host} is already in use")
        self.server = viser.ViserServer(host=host, port=port, label="iCub walking",
                                        verbose=verbose)
        if self.server.get_port() != port:  # taken between the probe and the bind
            self.server.stop()
            raise PortInUseError(f"port {port} on {host} is already in use")
        self.host, self.port = host, port
        self.server.gui.configure_theme(show_share_button=False, control_width="large",
                                        brand_color=(40, 110, 230))
        self.notices = NoticeBoard()
        self.errors = ErrorLog()
        self.teacher_token = (teacher_token or secrets.token_urlsafe(TEACHER_TOKEN_BYTES)) \
            if teacher else None
        self.gate = ClientGate(self.server, self.notices, self.errors, self.teacher_token)
        self.update_filter_installed = self.gate.install()
        if not self.update_filter_installed:  # another viser: said on the console and page
            print(f"warning: {self.gate.problem}", file=sys.stderr, flush=True)
            self.notices.post("warning", self.gate.problem)
        if teacher:
            self.server.on_client_connect(guarded(
                self.errors, self.notices, "role panel",
                lambda client: show_role(self.gate, client)))
        self.runner = SimRunner(PRESETS[preset], PRESETS, self.notices)
        self.downloads = RunDownloads(self.runner, self.notices)
        self.controls = Controls(self.server, self.runner, self.notices, self.errors,
                                 PRESETS[preset], dict(PRESETS), preset, self.downloads)
        self.qp_panel = self.controls.qp_panel
        self.plots_panel = self.controls.plots_panel
        self.plan_panel = self.controls.plan_panel
        self.meshes = RobotMeshes()
        self.renderer = RenderLoop(self.server, self.runner, self.controls, self.notices,
                                   self.meshes)

    @property
    def url(self) -> str:
        return f"http://{self._shown_host}:{self.port}/"

    @property
    def _shown_host(self) -> str:
        return "127.0.0.1" if self.host in ("0.0.0.0", "", "::") else self.host

    @property
    def teacher_url(self) -> str | None:
        """The page address that makes its browser a teacher (teacher mode only). viser's
        web client takes its websocket address from the `websocket` query parameter, and
        the token rides on that websocket URL, where the gate reads it."""
        if self.teacher_token is None:
            return None
        websocket = f"ws://{self._shown_host}:{self.port}/?token={self.teacher_token}"
        return f"{self.url}?websocket={websocket}"

    @property
    def scene(self) -> SceneRenderer | None:
        """The 3D scene (None until started)."""
        return self.renderer.scene

    @property
    def frames_drawn(self) -> int:
        return self.renderer.frames_drawn

    def start(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Build the walker (in the sim process) and start drawing."""
        self.runner.start()
        self.renderer.start(self.runner.wait_ready(timeout_s))

    def stop(self) -> None:
        self.renderer.stop()
        self.runner.stop()
        self.server.stop()
        self.gate.uninstall_logging()

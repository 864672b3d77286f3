"""The teaching app: a viser server, the side panel, and the renderer thread.

Threads:
- viser's event loop and its callback pool: callbacks only validate a value (with
  `walking.params.clamp_value`) and submit a command to the `SimRunner`.
- the sim process (`app.sim_process`, behind `app.sim_proxy.SimRunner`): the only code
  that touches the Walker.
- the renderer thread (`TeachingApp._render_loop`): about 30 times a second it draws the
  latest published state, shows notices, and writes the authoritative values back into
  the controls (so a value a client sent that was clamped, rejected, or slipped past
  the callbacks never stays on screen).
"""

from __future__ import annotations

import dataclasses
import math
import secrets
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from app.download import run_archive
from app.export import JOINTS_CSV, METRICS_JSON, TRAJECTORY_CSV
from app.guard import ClientGate, ErrorLog, Role, guarded
from app.notices import Notice, NoticeBoard
from app.panels.explain import ExplainPanel
from app.panels.plan import PlanPanel
from app.panels.plots import PlotsPanel
from app.panels.qp import QPPanel
from app.protocol import (
    LoadPreset,
    NextPhase,
    Pause,
    PauseAtPhaseChange,
    Push,
    Reset,
    RunnerState,
    SetParam,
    SetSpeed,
    SingleStep,
    Speed,
    Walk,
    WalkBack,
)
from app.sim_proxy import SimRunner
from view import REPLAY_FILE
from view.meshes import RobotMeshes
from view.scene import SceneRenderer
from walking.errors import ParameterError
from walking.params import (
    PUSH_DURATION_S,
    WalkParams,
    clamp_value,
    fields_applying,
    param_fields,
)
from walking.presets import PRESETS

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
DEFAULT_PRESET = "classroom"
RENDER_RATE_HZ = 30.0
STATUS_PERIOD_S = 0.1  # the status text is rewritten at most this often
# A control whose value differs from the authoritative one is written back once no
# command for it is pending and no client has touched it for this long.
RESYNC_GRACE_S = 0.5
NOTICES_SHOWN = 6
NOTICE_TOAST_S = 6.0
DOWNLOAD_NOTICE_S = 8.0  # how long "a run is being packed already" stays up
# --- push ---
PUSH_DEFAULT_NS = 3.0
PUSH_MAX_NS = 15.0
PUSH_STEP_NS = 0.1
PUSH_DIRECTIONS = {
    "forward (+x)": (1.0, 0.0, 0.0),
    "backward (-x)": (-1.0, 0.0, 0.0),
    "left (+y)": (0.0, 1.0, 0.0),
    "right (-y)": (0.0, -1.0, 0.0),
}
# --- display ---
ROBOT_OPACITY_DEFAULT = 1.0  # opaque: it reads on a projector (lower it to see the CoM)
ROBOT_OPACITY_MIN = 0.1
ROBOT_OPACITY_STEP = 0.05
# --- tabs: (label, parameter groups shown in it) ---
TABS = (("Walk", ()), ("Gait", ("gait", "planner", "contact")),
        ("Controller", ("weights", "gains", "sim")),
        ("QP", ()), ("Plots", ()), ("Plan", ()), ("Explain", ()))
GROUPS_EXPANDED = ("gait", "contact", "weights")  # the others start folded
# --- parameter controls ---
GROUP_TITLES = {"gait": "Gait", "planner": "CoM planner", "contact": "Contact and friction",
                "weights": "Task weights",
                "gains": "Task gains", "sim": "Simulation model"}
SLIDER_GROUPS = ("gait", "planner", "contact", "sim")  # other float groups get number boxes
SLIDER_DIVISIONS = 100  # a slider's step is about (hi - lo) / this, rounded down to 10^k
NUMBER_STEP = 0.001
APPLIES_TEXT = {"tick": "next tick", "step": "next step", "reset": "on Reset"}
NOTICE_TOASTS_PER_FRAME = 2  # newest warnings/errors shown as toasts per frame (a flood of
# rejected values must not become a flood of toasts on every client)
TEACHER_TOKEN_BYTES = 16
WATCHER_BANNER_ORDER = -1.0  # above everything else in a client's panel
PHASE_TEXT = {
    "stand": "STAND (standing on both feet)",
    "dsp": "DSP (double support: CoM shifts)",
    "ssp_left": "SSP (left foot swinging)",
    "ssp_right": "SSP (right foot swinging)",
    "fallen": "FALLEN",
}


def _names(when: str) -> str:
    return ", ".join(name.replace("_", " ") for name in fields_applying(when))


# Generated from walking.params's "applies" metadata (the single source of truth).
APPLY_NOTE = (
    "**When changes apply.** At the next 1 ms control tick: " + _names("tick") + ". "
    "From the next step (the remaining footsteps are re-planned at the next double "
    "support): " + _names("step") + ". On Reset (they change the simulated world): "
    + _names("reset") + ". Before the walk starts (t = 0) every change applies at once.")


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


def applies_when(f: dataclasses.Field) -> str:
    """"tick", "step" or "reset": when a change of field `f` reaches the walk."""
    return str(f.metadata["applies"])


def slider_step(lo: float, hi: float) -> float:
    """10^k just below (hi - lo) / SLIDER_DIVISIONS."""
    return 10.0 ** math.floor(math.log10((hi - lo) / SLIDER_DIVISIONS))


def uses_slider(f: dataclasses.Field) -> bool:
    """Floats of the slider groups get sliders (their range is drawn under them); the
    others get number boxes (weights and gains span decades)."""
    return f.metadata["kind"] == "float" and f.metadata["group"] in SLIDER_GROUPS


def control_label(f: dataclasses.Field) -> str:
    """The field's name with its unit, and its range for number boxes."""
    meta = f.metadata
    unit = meta.get("unit", "")
    label = f.name.replace("_", " ") + (f" [{unit}]" if unit else "")
    if meta["kind"] == "float" and not uses_slider(f):
        label += f" ({meta['lo']:g} to {meta['hi']:g})"
    return label


def control_hint(f: dataclasses.Field) -> str:
    meta = f.metadata
    parts = [meta.get("help", "")]
    if meta["kind"] == "float":
        unit = f" {meta['unit']}" if meta.get("unit") else ""
        parts.append(f"range {meta['lo']:g} to {meta['hi']:g}{unit}")
    parts.append(f"applies: {APPLIES_TEXT[applies_when(f)]}")
    return "; ".join(p for p in parts if p)


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


@dataclass
class _Control:
    """A GUI input and where its authoritative value comes from."""

    handle: Any
    authoritative: Callable[[RunnerState], Any]
    pending_seq: int = 0  # last command submitted for it (0: none)


class TeachingApp:
    """The whole app: viser server, sim runner, panel and renderer.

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
        if teacher:
            self.server.on_client_connect(self._guard("role panel", self._show_role))
        self.runner = SimRunner(PRESETS[preset], PRESETS, self.notices)
        self._preset = preset
        self._speed = Speed.REAL_TIME
        self._push_impulse_ns = PUSH_DEFAULT_NS
        self._push_direction = next(iter(PUSH_DIRECTIONS))
        self._robot_opacity = ROBOT_OPACITY_DEFAULT
        self._robot_opacity_shown = 1.0  # what the scene shows (renderer thread only)
        self._camera_follow = True
        self._camera_targets: dict[int, Any] = {}  # per client: where its camera followed to
        self._lock = threading.Lock()  # guards the GUI-side values above and _controls
        self._controls: dict[str, _Control] = {}
        self._last_notice_id = 0
        self._stop = threading.Event()
        self._render_thread = threading.Thread(target=self._render_loop, name="render",
                                               daemon=True)
        self.frames_drawn = 0
        self.draw_times_s: list[float] = []  # wall time of each scene draw (last 1000)
        self.scene: SceneRenderer | None = None
        # "Download this run": one zip at a time, built in a thread with meshes of its
        # own (RobotMeshes' Pinocchio data is not to be shared with the renderer).
        self._download_busy = False  # guarded by _lock
        self._download_meshes: RobotMeshes | None = None
        self.downloads_sent = 0
        self._build_panel(PRESETS[preset])
        self._meshes = RobotMeshes()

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

    def _guard(self, name: str, fn: Callable[..., Any]) -> Callable[..., None]:
        return guarded(self.errors, self.notices, name, fn)

    def _show_role(self, client: viser.ClientHandle) -> None:
        """Teacher mode: tell each client, in its own panel, whether it controls."""
        if self.gate.role(client.client_id) is Role.WATCHER:
            text = ("### You are watching (teacher mode)\nThe teacher controls the simulation: the "
                    "buttons and sliders here are the teacher's, and what you change is not "
                    "applied. The tabs, the plots and the camera are yours.")
        else:
            text = "**Teacher mode: you control the simulation;** the other clients watch."
        client.gui.add_markdown(text, order=WATCHER_BANNER_ORDER)

    def start(self, timeout_s: float = 60.0) -> None:
        """Build the walker (in the sim process) and start drawing."""
        self.runner.start()
        state = self.runner.wait_ready(timeout_s)
        self.scene = SceneRenderer(self.server, self._meshes)
        self.scene.draw(state.snapshot)
        self._render_thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._render_thread.is_alive():
            self._render_thread.join(5.0)
        self.runner.stop()
        self.server.stop()
        self.gate.uninstall_logging()

    # ------------------------------------------------------------------ panel
    def _build_panel(self, params: WalkParams) -> None:
        gui = self.server.gui
        gui.add_markdown("**iCub walking under a whole-body QP.** Live from the simulation; "
                         "the Explain tab says what each thing drawn means.")
        tabs = gui.add_tab_group()
        fields = param_fields()
        for label, groups in TABS:
            with tabs.add_tab(label):
                if label == "Walk":
                    self._build_walk_tab()
                for group in groups:
                    group_fields = [f for f in fields if f.metadata["group"] == group]
                    with gui.add_folder(GROUP_TITLES.get(group, group),
                                        expand_by_default=group in GROUPS_EXPANDED):
                        gui.add_markdown(_applies_summary(group_fields))
                        for f in group_fields:
                            self._add_param_control(f, getattr(params, f.name))
                if label == "QP":
                    self.qp_panel = QPPanel(gui)
                elif label == "Plots":
                    self.plots_panel = PlotsPanel(gui)
                elif label == "Plan":
                    self.plan_panel = PlanPanel(gui)
                elif label == "Explain":
                    ExplainPanel(gui)
                    gui.add_markdown(APPLY_NOTE)
        self._panels = (self.qp_panel, self.plots_panel, self.plan_panel)

    def _build_walk_tab(self) -> None:
        gui = self.server.gui
        self._status = gui.add_markdown("starting...")
        walk = gui.add_button("Walk", icon=viser.Icon.PLAYER_PLAY, color="green",
                              hint="run; at the end of a walk, walk the distance again")
        walk_back = gui.add_button("Walk back", icon=viser.Icon.PLAYER_TRACK_PREV,
                                   hint="at the end of a walk: walk the distance back")
        pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        step = gui.add_button("Single step (1 ms)", icon=viser.Icon.PLAYER_SKIP_FORWARD)
        next_phase = gui.add_button("Next phase", icon=viser.Icon.PLAYER_TRACK_NEXT,
                                    hint="run until the state machine changes phase, then "
                                    "pause")
        pause_at = gui.add_button("Pause at the next phase change",
                                  icon=viser.Icon.PLAYER_STOP,
                                  hint="keep walking; pause when the phase changes")
        reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, color="red")
        for button, command in ((walk, Walk()), (walk_back, WalkBack()), (pause, Pause()),
                                (step, SingleStep()), (next_phase, NextPhase()),
                                (pause_at, PauseAtPhaseChange()), (reset, Reset())):
            button.on_click(self._guard(
                f"button {button.label}", lambda _event, c=command: self.runner.submit(c)))
        speed = gui.add_dropdown("speed", [s.value for s in Speed],
                                 initial_value=self._speed.value,
                                 hint="sim seconds per wall second")
        speed.on_update(self._guard("speed", lambda _e: self._on_speed(speed)))
        self._add_gui_control("__speed", speed, lambda _s: self._speed.value)
        preset = gui.add_dropdown("preset", list(PRESETS), initial_value=self._preset,
                                  hint="load a named parameter set (applies like any "
                                  "other change; Reset to start from it)")
        preset.on_update(self._guard("preset", lambda _e: self._on_preset(preset)))
        self._add_gui_control("__preset", preset, lambda _s: self._preset)
        download = gui.add_button(
            "Download this run", icon=viser.Icon.DOWNLOAD,
            hint=f"one zip: {TRAJECTORY_CSV}, {JOINTS_CSV}, {METRICS_JSON} (as python -m "
            f"walking writes them) and {REPLAY_FILE} (plays in any browser, offline) of "
            "the walk since the last Reset (at most its last 50 to 65 s)")
        download.on_click(self._guard("download", lambda event: self._on_download(event.client)))
        with gui.add_folder("Push the robot", expand_by_default=False):
            impulse = gui.add_slider("impulse [N s]", 0.0, PUSH_MAX_NS, PUSH_STEP_NS,
                                     PUSH_DEFAULT_NS,
                                     hint=f"range 0 to {PUSH_MAX_NS:g} N s, on the pelvis, "
                                     f"spread over {PUSH_DURATION_S * 1000:g} ms")
            impulse.on_update(self._guard("push impulse",
                                         lambda _e: self._on_push_impulse(impulse)))
            self._add_gui_control("__push_impulse", impulse,
                                  lambda _s: self._push_impulse_ns)
            direction = gui.add_dropdown("direction", list(PUSH_DIRECTIONS),
                                         initial_value=self._push_direction)
            direction.on_update(self._guard("push direction",
                                           lambda _e: self._on_push_direction(direction)))
            self._add_gui_control("__push_direction", direction,
                                  lambda _s: self._push_direction)
            push = gui.add_button("Push", icon=viser.Icon.HAND_STOP)
            push.on_click(self._guard("push", lambda _e: self._on_push()))
        with gui.add_folder("Display", expand_by_default=False):
            follow = gui.add_checkbox("camera follows the robot", self._camera_follow,
                                      hint="move every camera with the robot (your orbit "
                                      "and zoom are kept)")
            follow.on_update(self._guard("camera follow", lambda _e: self._on_follow(follow)))
            self._add_gui_control("__camera_follow", follow, lambda _s: self._camera_follow)
            opacity = gui.add_slider("robot opacity", ROBOT_OPACITY_MIN, 1.0,
                                     ROBOT_OPACITY_STEP, self._robot_opacity,
                                     hint="lower it to see the CoM through the robot")
            opacity.on_update(self._guard("robot opacity",
                                         lambda _e: self._on_robot_opacity(opacity)))
            self._add_gui_control("__robot_opacity", opacity, lambda _s: self._robot_opacity)
        self._notice_box = gui.add_markdown("**Notices:** none")

    def _add_gui_control(self, key: str, handle: Any,
                         authoritative: Callable[[RunnerState], Any]) -> None:
        self._controls[key] = _Control(handle, authoritative)

    def _add_param_control(self, f: dataclasses.Field, value: Any) -> None:
        gui = self.server.gui
        meta = f.metadata
        label, hint = control_label(f), control_hint(f)
        if meta["kind"] == "float":
            lo, hi = float(meta["lo"]), float(meta["hi"])
            if uses_slider(f):
                handle = gui.add_slider(label, lo, hi, slider_step(lo, hi), float(value),
                                        hint=hint)
            else:
                step = lo if lo > 0 else NUMBER_STEP
                handle = gui.add_number(label, float(value), min=lo, max=hi, step=step,
                                        hint=hint)
        elif meta["kind"] == "choice":
            handle = gui.add_dropdown(label, list(meta["choices"]), initial_value=value,
                                      hint=hint)
        else:
            handle = gui.add_checkbox(label, bool(value), hint=hint)
        name = f.name
        handle.on_update(self._guard(name, lambda _event: self._on_param(name, handle)))
        self._controls[name] = _Control(handle, lambda s: getattr(s.params, name))

    # ------------------------------------------------------------------ callbacks
    def _on_param(self, name: str, handle: Any) -> None:
        """Validate a client's value and queue it; never touches the walker."""
        raw = handle.value
        try:
            value, notice = clamp_value(name, raw)
        except ParameterError as err:
            self.notices.post("warning", f"rejected: {err}")
            return  # the renderer writes the authoritative value back
        if notice:
            self.notices.post("warning", notice)
        seq = self.runner.submit(SetParam(name, value))
        with self._lock:
            self._controls[name].pending_seq = seq

    def _on_preset(self, handle: Any) -> None:
        name = handle.value
        if name not in PRESETS:
            self.notices.post("warning", f"rejected preset {name!r}; available: "
                              f"{sorted(PRESETS)}")
            return
        with self._lock:
            self._preset = name
        seq = self.runner.submit(LoadPreset(name))
        with self._lock:  # every parameter control waits for the preset to land
            for key, control in self._controls.items():
                if not key.startswith("__"):
                    control.pending_seq = seq

    def _on_speed(self, handle: Any) -> None:
        try:
            speed = Speed(handle.value)
        except ValueError:
            self.notices.post("warning", f"rejected speed {handle.value!r}; choose one of "
                              f"{[s.value for s in Speed]}")
            return
        with self._lock:
            self._speed = speed
        self.runner.submit(SetSpeed(speed))

    def _on_push_impulse(self, handle: Any) -> None:
        raw = handle.value
        value = _finite_clamped(raw, 0.0, PUSH_MAX_NS)
        if value is None:
            self.notices.post("warning", f"rejected push impulse {raw!r}: expected a finite "
                              "number of N s")
            return
        if value != raw:
            self.notices.post("warning", f"push impulse {raw:g} clamped to {value:g} N s "
                              f"(range [0, {PUSH_MAX_NS:g}])")
        with self._lock:
            self._push_impulse_ns = value

    def _on_robot_opacity(self, handle: Any) -> None:
        value = _finite_clamped(handle.value, ROBOT_OPACITY_MIN, 1.0)
        if value is None:
            self.notices.post("warning", f"rejected robot opacity {handle.value!r}")
            return
        with self._lock:
            self._robot_opacity = value

    def _on_follow(self, handle: Any) -> None:
        if not isinstance(handle.value, bool):
            self.notices.post("warning", f"rejected camera follow {handle.value!r}")
            return
        with self._lock:
            self._camera_follow = handle.value
            self._camera_targets.clear()  # follow from where each camera is now

    def _on_push_direction(self, handle: Any) -> None:
        if handle.value not in PUSH_DIRECTIONS:
            self.notices.post("warning", f"rejected push direction {handle.value!r}")
            return
        with self._lock:
            self._push_direction = handle.value

    def _on_download(self, client: viser.ClientHandle | None) -> None:
        """Pack the run on screen and send it to `client`, in a thread (the sim process
        builds the files from a copy of its walker, this process the replay). One at a
        time: a click while a zip is being packed gets a notice."""
        if client is None:
            return
        with self._lock:
            busy, self._download_busy = self._download_busy, True
        if busy:
            client.add_notification(
                "Download", "A run is being packed already: its zip comes in a few "
                "seconds; click again once it has.", auto_close_seconds=DOWNLOAD_NOTICE_S,
                color="yellow")
            return
        threading.Thread(target=self._send_download, args=(client,), name="download",
                         daemon=True).start()

    def _send_download(self, client: viser.ClientHandle) -> None:
        packing = client.add_notification("Download", "Packing the run...", loading=True,
                                          with_close_button=False)
        try:
            export = self.runner.export()
            if export.ticks == 0:
                client.add_notification("Download", "Nothing to download yet: press Walk "
                                        "first.", auto_close_seconds=DOWNLOAD_NOTICE_S,
                                        color="yellow")
                return
            if self._download_meshes is None:
                self._download_meshes = RobotMeshes()
            data = run_archive(export, self._download_meshes)
            start, end = export.window_s
            client.send_file_download(f"icub-walk_{start:.2f}-{end:.2f}s.zip", data,
                                      save_immediately=True)
            self.downloads_sent += 1
        except Exception as err:  # noqa: BLE001 -- said on the page; the app goes on
            self.notices.post("error", f"download failed: {err!r}")
        finally:
            packing.remove()
            with self._lock:
                self._download_busy = False

    def _on_push(self) -> None:
        with self._lock:
            magnitude, direction = self._push_impulse_ns, PUSH_DIRECTIONS[self._push_direction]
        self.runner.submit(Push(tuple(magnitude * d for d in direction)))

    # ------------------------------------------------------------------ renderer
    def _render_loop(self) -> None:
        period = 1.0 / RENDER_RATE_HZ
        last_snapshot = None
        last_status = -1.0
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            state = self.runner.state()
            try:
                with self._lock:
                    opacity = self._robot_opacity
                    follow = self._camera_follow
                if opacity != self._robot_opacity_shown:
                    self.scene.set_robot_opacity(opacity)
                    self._robot_opacity_shown = opacity
                if state is not None and state.snapshot is not last_snapshot:
                    start = time.perf_counter()
                    self.scene.draw(state.snapshot)
                    self.draw_times_s.append(time.perf_counter() - start)
                    del self.draw_times_s[:-1000]
                    self.frames_drawn += 1
                    last_snapshot = state.snapshot
                    if follow:
                        self.scene.follow(list(self.server.get_clients().values()),
                                          np.asarray(state.snapshot.q[:3], float),
                                          self._camera_targets)
                if state is not None:
                    for panel in self._panels:
                        panel.update(state)
                now = time.perf_counter()
                if state is not None and now - last_status >= STATUS_PERIOD_S:
                    self._status.content = _status_text(state)
                    last_status = now
                    self._resync_controls(state)
                self._show_notices()
            except Exception as err:  # noqa: BLE001 -- keep drawing, and say so
                self.notices.post("error", f"renderer error: {err!r}")
                time.sleep(period)
            next_frame += period
            delay = next_frame - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_frame = time.perf_counter()

    def _resync_controls(self, state: RunnerState) -> None:
        """Write the authoritative value into every control that shows another one."""
        now = time.time()
        with self._lock:
            items = [(c.handle, c.authoritative(state), c.pending_seq)
                     for c in self._controls.values()]
        for handle, value, pending_seq in items:
            if pending_seq > state.processed_seq or _same(handle.value, value):
                continue
            if now - handle.update_timestamp < RESYNC_GRACE_S:
                continue
            handle.value = value

    def _show_notices(self) -> None:
        new = self.notices.since(self._last_notice_id)
        if not new:
            return
        self._last_notice_id = new[-1].id
        shown = self.notices.latest(NOTICES_SHOWN)
        self._notice_box.content = "**Notices** (newest last):\n\n" + "\n".join(
            f"- {_notice_line(n)}" for n in shown)
        for notice in [n for n in new if n.level != "info"][-NOTICE_TOASTS_PER_FRAME:]:
            for client in self.server.get_clients().values():
                client.add_notification(
                    notice.level.capitalize(), notice.text, auto_close_seconds=NOTICE_TOAST_S,
                    color="red" if notice.level == "error" else "yellow")


def _finite_clamped(raw: Any, lo: float, hi: float) -> float | None:
    """`raw` clamped to [lo, hi], or None if it is not a finite number."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
        return None
    return min(max(float(raw), lo), hi)


def _notice_line(notice: Notice) -> str:
    marker = {"info": "", "warning": "⚠ ", "error": "⛔ "}.get(notice.level, "")
    return f"{marker}{notice.text}"


def _applies_summary(fields: list[dataclasses.Field]) -> str:
    whens = {applies_when(f) for f in fields}
    if len(whens) == 1:
        return f"*Changes here apply {APPLIES_TEXT[whens.pop()]}.*"
    parts = [f"{f.name.replace('_', ' ')}: {APPLIES_TEXT[applies_when(f)]}" for f in fields]
    return "*Changes apply:* " + "; ".join(parts) + "."


def _status_text(state: RunnerState) -> str:
    snap = state.snapshot
    phase = PHASE_TEXT.get(snap.phase, snap.phase)
    # The outcome as the headless run reports it (metrics.json's "outcome").
    if snap.outcome == "fell":
        mode = f"**Outcome: fell.** {snap.fall_reason or snap.message}. Press Reset."
    elif snap.outcome == "fault" or state.fault:
        mode = (f"**Outcome: fault** (the controller stopped the walk): "
                f"{snap.fault or state.fault}. Press Reset.")
    elif snap.outcome == "walked":
        mode = ("**Outcome: walked** (standing at the end). Walk goes on, Walk back returns, "
                "Reset starts over.")
    elif state.running:
        mode = (f"**walking** at {state.speed.value}, measured "
                f"{state.real_time_factor:.2f}x real time")
    else:
        mode = "**paused**" + (" at the initial state" if snap.t == 0.0 else "")
    done = min(snap.next_footstep_index, len(snap.footsteps))
    contact = ", ".join(snap.feet_in_contact) or "none"
    missed = f" ({snap.missed_touchdowns} swings timed out in the air)" \
        if snap.missed_touchdowns else ""
    return (f"**Phase:** {phase}  \n**Sim time:** {snap.t:.3f} s  \n{mode}  \n"
            f"**Footsteps done:** {done} of {len(snap.footsteps)}, {snap.steps_landed} landed"
            f"{missed}; **feet in contact:** {contact}")

"""The side panel: its tabs, every widget, and the callbacks of those that take input.

A callback runs on viser's thread pool. It validates the value a client sent
(`walking.params.clamp_value` for the parameters), submits a command to the sim process
(`app.sim_proxy.SimRunner.submit`) or keeps an app-side value (`PanelValues`), and never
touches the walker. A value it had to change (clamped, or refused) it writes back into
the control at once, so every client shows the corrected value without waiting for the
sim process (which, on a loaded machine, may take seconds to answer). The renderer's
periodic write-back (`app.render_loop`) remains for what no callback saw: a client
that skips the callbacks, a value the sim process refused.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import viser

from app.download import RunDownloads
from app.error_log import ErrorLog, guarded
from app.exercise_checks import ExerciseChecks
from app.export import JOINTS_CSV, METRICS_JSON, TRAJECTORY_CSV
from app.guard import ClientGate, Role
from app.notices import NoticeBoard
from app.panels.exercises import ExercisesPanel
from app.panels.explain import ExplainPanel
from app.panels.plan import PlanPanel
from app.panels.plots import PlotsPanel
from app.panels.qp import QPPanel
from app.panels.rewind import RewindPanel
from app.param_widgets import (
    APPLY_NOTE,
    GROUP_TITLES,
    GROUPS_EXPANDED,
    add_param_widget,
    applies_summary,
)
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
from view import REPLAY_FILE, camera
from walking.errors import ParameterError
from walking.params import PUSH_DURATION_S, WalkParams, clamp_value, param_fields

# --- tabs: (label, parameter groups shown in it) ---
TABS = (("Walk", ("balance",)), ("Gait", ("gait", "planner", "contact")),
        ("Controller", ("weights", "gains", "sim")),
        ("QP", ()), ("Plots", ()), ("Plan", ()), ("Exercises", ()), ("Explain", ()))
# --- push ---
PUSH_DEFAULT_NS = 3.0
PUSH_MAX_NS = 15.0
PUSH_STEP_NS = 0.1
PUSH_WHEN = ("now", "at the next single support")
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
WATCHER_BANNER_ORDER = -1.0  # above everything else in a client's panel
# Keys of the controls that are not WalkParams fields (those are keyed by field name).
SPEED, PRESET = "__speed", "__preset"
PUSH_IMPULSE, PUSH_DIRECTION, PUSH_WHEN_KEY = "__push_impulse", "__push_direction", "__push_when"
CAMERA_FOLLOW, ROBOT_OPACITY = "__camera_follow", "__robot_opacity"
LIGHT_DISPLAY = "__light_display"


@dataclass
class PanelValues:
    """The values of the controls that live in the app's process, not in the sim's
    store (guarded by `lock`; the renderer reads the display ones)."""

    speed: Speed = Speed.REAL_TIME
    preset: str = ""
    push_impulse_ns: float = PUSH_DEFAULT_NS
    push_direction: str = next(iter(PUSH_DIRECTIONS))
    push_when: str = PUSH_WHEN[0]
    robot_opacity: float = ROBOT_OPACITY_DEFAULT
    camera_follow: bool = True
    light_display: bool = False  # app.render_loop: fewer frames, no shadows
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)


@dataclass
class Control:
    """A GUI input and where its authoritative value comes from."""

    handle: Any
    authoritative: Callable[[RunnerState], Any]
    pending_seq: int = 0  # last command submitted for it (0: none)


def same(a: Any, b: Any) -> bool:
    """a == b, False where they cannot be compared."""
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def finite_clamped(raw: Any, lo: float, hi: float) -> float | None:
    """`raw` clamped to [lo, hi], or None if it is not a finite number."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
        return None
    return min(max(float(raw), lo), hi)


def write_back(handle: Any, raw: Any, value: Any) -> None:
    """Show `value` in `handle` (for every client) if it still shows the `raw` value a
    callback judged (a newer value from a client is its own callback's to judge).
    viser runs the callbacks at once, with no client: `guarded` ignores that."""
    if same(handle.value, raw) and not same(raw, value):
        handle.value = value


class Controls:
    """Builds the side panel on `server` and answers its callbacks.

    Args:
        server: the viser server (its shared GUI).
        runner: where commands go.
        notices, errors: where the callbacks' notices and exceptions go.
        params: the parameter store the controls start with.
        presets: the parameter sets of the preset dropdown; `preset` is the one loaded.
        downloads: what the download button asks for a zip.
        checks: where the Exercises tab's checks run.
    """

    def __init__(self, server: viser.ViserServer, runner: SimRunner, notices: NoticeBoard,
                 errors: ErrorLog, params: WalkParams, presets: dict[str, WalkParams],
                 preset: str, downloads: RunDownloads, checks: ExerciseChecks) -> None:
        self._server = server
        self._checks = checks
        self._gui = server.gui
        self._runner = runner
        self._notices = notices
        self._errors = errors
        self._presets = presets
        self._downloads = downloads
        self.values = PanelValues(preset=preset)
        self._lock = threading.Lock()  # guards `controls` and their pending_seq
        self.controls: dict[str, Control] = {}
        self._build(params)

    # ------------------------------------------------------------------ reading
    def handle(self, key: str) -> Any:
        """The widget of a WalkParams field (by name) or of another control (by key)."""
        return self.controls[key].handle

    def pending_seq(self, key: str) -> int:
        """The sequence number of the last command a callback of `key` submitted."""
        with self._lock:
            return self.controls[key].pending_seq

    def targets(self, state: RunnerState) -> list[tuple[Any, Any, int]]:
        """(handle, authoritative value, pending command) of every control."""
        with self._lock:
            return [(c.handle, c.authoritative(state), c.pending_seq)
                    for c in self.controls.values()]

    def _guard(self, name: str, fn: Callable[..., Any]) -> Callable[..., None]:
        return guarded(self._errors, self._notices, name, fn)

    # ------------------------------------------------------------------ building
    def _build(self, params: WalkParams) -> None:
        gui = self._gui
        gui.add_markdown("**iCub walking under a whole-body QP.** Live from the simulation; "
                         "the Explain tab says what each thing drawn means.")
        tabs = gui.add_tab_group()
        fields = param_fields()
        for label, groups in TABS:
            tab = tabs.add_tab(label)
            with tab:
                if label == "Walk":
                    self._build_walk_tab()
                for group in groups:
                    group_fields = [f for f in fields if f.metadata["group"] == group]
                    with gui.add_folder(GROUP_TITLES.get(group, group),
                                        expand_by_default=group in GROUPS_EXPANDED):
                        gui.add_markdown(applies_summary(group_fields))
                        for f in group_fields:
                            self._add_param_control(f.name, add_param_widget(
                                gui, f, getattr(params, f.name)))
                if label == "QP":
                    self.qp_panel = QPPanel(gui)
                elif label == "Plots":
                    self.plots_panel = PlotsPanel(gui)
                elif label == "Plan":
                    self.plan_panel = PlanPanel(gui)
                elif label == "Exercises":
                    self.exercises_panel = ExercisesPanel(self._server, tab,
                                                          self._runner.state, self._checks,
                                                          self._errors, self._notices)
                elif label == "Explain":
                    ExplainPanel(gui)
                    gui.add_markdown(APPLY_NOTE)
        self.panels = (self.qp_panel, self.plots_panel, self.plan_panel, self.rewind_panel)

    def _build_walk_tab(self) -> None:
        gui = self._gui
        values = self.values
        self.status = gui.add_markdown("starting...")
        # Right under the status, where it shows without scrolling.
        self.notice_box = gui.add_markdown("**Notices:** none")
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
                f"button {button.label}", lambda _event, c=command: self._runner.submit(c)))
        speed = gui.add_dropdown("speed", [s.value for s in Speed],
                                 initial_value=values.speed.value,
                                 hint="sim seconds per wall second")
        self._add_app_control(SPEED, speed, "speed", self._on_speed,
                              lambda: self.values.speed.value)
        preset = gui.add_dropdown("preset", list(self._presets), initial_value=values.preset,
                                  hint="load a named parameter set (applies like any "
                                  "other change; Reset to start from it)")
        self._add_app_control(PRESET, preset, "preset", self._on_preset,
                              lambda: self.values.preset)
        download = gui.add_button(
            "Download this run", icon=viser.Icon.DOWNLOAD,
            hint=f"one zip: {TRAJECTORY_CSV}, {JOINTS_CSV}, {METRICS_JSON} (as python -m "
            f"walking writes them) and {REPLAY_FILE} (plays in any browser, offline) of "
            "the walk since the last Reset (at most its last 50 to 65 s)")
        download.on_click(self._guard("download",
                                      lambda event: self._downloads.request(event.client)))
        self.for_every_client = [download]  # inputs that act for their own client only
        with gui.add_folder("Push the robot", expand_by_default=False):
            impulse = gui.add_slider("impulse [N s]", 0.0, PUSH_MAX_NS, PUSH_STEP_NS,
                                     PUSH_DEFAULT_NS,
                                     hint=f"range 0 to {PUSH_MAX_NS:g} N s, on the pelvis, "
                                     f"spread over {PUSH_DURATION_S * 1000:g} ms")
            self._add_app_control(PUSH_IMPULSE, impulse, "push impulse",
                                  self._on_push_impulse, lambda: self.values.push_impulse_ns)
            direction = gui.add_dropdown("direction", list(PUSH_DIRECTIONS),
                                         initial_value=values.push_direction)
            self._add_app_control(PUSH_DIRECTION, direction, "push direction",
                                  self._on_push_direction, lambda: self.values.push_direction)
            when = gui.add_dropdown("when", list(PUSH_WHEN), initial_value=values.push_when,
                                    hint="now, or when the next single support starts "
                                    "(one foot carries the robot: the hardest moment)")
            self._add_app_control(PUSH_WHEN_KEY, when, "push when", self._on_push_when,
                                  lambda: self.values.push_when)
            push = gui.add_button("Push", icon=viser.Icon.HAND_STOP,
                                  hint="the status and the notices then say how it ended")
            push.on_click(self._guard("push", lambda _e: self._on_push()))
        with gui.add_folder("Rewind and branch", expand_by_default=True):
            self.rewind_panel = RewindPanel(gui, self._runner.submit, self._guard)
        with gui.add_folder("Display", expand_by_default=False):
            follow = gui.add_checkbox("camera follows the robot", values.camera_follow,
                                      hint="move every camera with the robot (your orbit "
                                      "and zoom are kept)")
            self._add_app_control(CAMERA_FOLLOW, follow, "camera follow", self._on_follow,
                                  lambda: self.values.camera_follow)
            opacity = gui.add_slider("robot opacity", ROBOT_OPACITY_MIN, 1.0,
                                     ROBOT_OPACITY_STEP, values.robot_opacity,
                                     hint="lower it to see the CoM through the robot")
            self._add_app_control(ROBOT_OPACITY, opacity, "robot opacity",
                                  self._on_robot_opacity, lambda: self.values.robot_opacity)
            frame = gui.add_button("Frame the robot", icon=viser.Icon.FOCUS_CENTERED,
                                   hint="your camera back to the default view of the robot")
            frame.on_click(self._guard("frame", lambda event: self._on_frame(event.client)))
            self.for_every_client.append(frame)
            light = gui.add_checkbox(
                "light display", values.light_display,
                hint="for a weak machine or software rendering: plain lights (no "
                "environment map, no shadows), fewer scene frames, the charts less often")
            self._add_app_control(LIGHT_DISPLAY, light, "light display", self._on_light,
                                  lambda: self.values.light_display)

    def _add_app_control(self, key: str, handle: Any, name: str,
                         on_update: Callable[[Any], Any], current: Callable[[], Any]) -> None:
        """A control whose value lives in `values`: `on_update(raw)` returns the value to
        show (the accepted one, or the current one for a refused value)."""

        def callback(_event: Any) -> None:
            raw = handle.value
            write_back(handle, raw, on_update(raw))

        handle.on_update(self._guard(name, callback))
        with self._lock:
            self.controls[key] = Control(handle, lambda _state: current())

    def _add_param_control(self, name: str, handle: Any) -> None:
        handle.on_update(self._guard(name, lambda _event: self._on_param(name, handle)))
        with self._lock:
            self.controls[name] = Control(handle, lambda s: getattr(s.params, name))

    # ------------------------------------------------------------------ callbacks
    def _on_param(self, name: str, handle: Any) -> None:
        """Validate a client's value, show the valid one and queue it; never touches the
        walker."""
        raw = handle.value
        try:
            value, notice = clamp_value(name, raw)
        except ParameterError as err:
            self._notices.post("warning", f"rejected: {err}")
            state = self._runner.state()
            if state is not None and self.pending_seq(name) <= state.processed_seq:
                write_back(handle, raw, getattr(state.params, name))
            return  # else the renderer writes the value of the pending command back
        if notice:
            self._notices.post("warning", notice)
        seq = self._runner.submit(SetParam(name, value))
        with self._lock:
            self.controls[name].pending_seq = seq
        write_back(handle, raw, value)

    def _on_preset(self, name: Any) -> str:
        if name not in self._presets:
            self._notices.post("warning", f"rejected preset {name!r}; available: "
                               f"{sorted(self._presets)}")
            return self.values.preset
        with self.values.lock:
            self.values.preset = name
        seq = self._runner.submit(LoadPreset(name))
        with self._lock:  # every parameter control waits for the preset to land
            for key, control in self.controls.items():
                if not key.startswith("__"):
                    control.pending_seq = seq
        return name

    def _on_speed(self, raw: Any) -> str:
        try:
            speed = Speed(raw)
        except ValueError:
            self._notices.post("warning", f"rejected speed {raw!r}; choose one of "
                               f"{[s.value for s in Speed]}")
            return self.values.speed.value
        with self.values.lock:
            self.values.speed = speed
        self._runner.submit(SetSpeed(speed))
        return speed.value

    def _on_push_impulse(self, raw: Any) -> float:
        value = finite_clamped(raw, 0.0, PUSH_MAX_NS)
        if value is None:
            self._notices.post("warning", f"rejected push impulse {raw!r}: expected a "
                               "finite number of N s")
            return self.values.push_impulse_ns
        if value != raw:
            self._notices.post("warning", f"push impulse {raw:g} clamped to {value:g} N s "
                               f"(range [0, {PUSH_MAX_NS:g}])")
        with self.values.lock:
            self.values.push_impulse_ns = value
        return value

    def _on_robot_opacity(self, raw: Any) -> float:
        value = finite_clamped(raw, ROBOT_OPACITY_MIN, 1.0)
        if value is None:
            self._notices.post("warning", f"rejected robot opacity {raw!r}")
            return self.values.robot_opacity
        with self.values.lock:
            self.values.robot_opacity = value
        return value

    def _on_follow(self, raw: Any) -> bool:
        if not isinstance(raw, bool):
            self._notices.post("warning", f"rejected camera follow {raw!r}")
            return self.values.camera_follow
        with self.values.lock:
            self.values.camera_follow = raw
        return raw

    def _on_frame(self, client: Any) -> None:
        state = self._runner.state()
        if client is not None and state is not None:
            camera.frame([client], np.asarray(state.snapshot.q, float))

    def _on_light(self, raw: Any) -> bool:
        if not isinstance(raw, bool):
            self._notices.post("warning", f"rejected light display {raw!r}")
            return self.values.light_display
        with self.values.lock:
            self.values.light_display = raw
        return raw

    def _on_push_when(self, raw: Any) -> str:
        if raw not in PUSH_WHEN:
            self._notices.post("warning", f"rejected push time {raw!r}")
            return self.values.push_when
        with self.values.lock:
            self.values.push_when = raw
        return raw

    def _on_push_direction(self, raw: Any) -> str:
        if raw not in PUSH_DIRECTIONS:
            self._notices.post("warning", f"rejected push direction {raw!r}")
            return self.values.push_direction
        with self.values.lock:
            self.values.push_direction = raw
        return raw

    def _on_push(self) -> None:
        with self.values.lock:
            magnitude = self.values.push_impulse_ns
            name = self.values.push_direction
            later = self.values.push_when != PUSH_WHEN[0]
        direction = PUSH_DIRECTIONS[name]
        self._runner.submit(Push(tuple(magnitude * d for d in direction), later,
                                 f"{magnitude:.1f} N s {name.split(' ')[0]}"))


def show_role(gate: ClientGate, client: viser.ClientHandle) -> None:
    """Teacher mode: tell each client, in its own panel, whether it controls; a
    watcher's page shows the teacher's controls disabled."""
    if gate.role(client.client_id) is Role.WATCHER:
        gate.show_watcher_disabled(client.client_id)
        text = ("### You are watching (teacher mode)\nThe teacher controls the simulation: the "
                "greyed-out buttons and sliders show the teacher's values. The tabs, the "
                "plots, the camera (**Frame the robot**, in Display) and **Download this "
                "run** are yours.")
    else:
        text = "**Teacher mode: you control the simulation;** the other clients watch."
    client.gui.add_markdown(text, order=WATCHER_BANNER_ORDER)

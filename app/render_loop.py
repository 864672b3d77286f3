"""The renderer thread: about RENDER_RATE_HZ times a second it draws the latest state
the sim process published (the scene, the panels, the status text), shows new notices,
and writes the authoritative values back into the controls.

That write-back is the backstop: the callbacks write a value they corrected back at
once (`app.controls`), but a client that never sent a camera message gets no callbacks
run while its values still land in the controls, and the sim process may refuse what a
callback let through. A control showing another value than the authoritative one is
written back once no command for it is pending and no client has touched it for
RESYNC_GRACE_S (so a slider is not pulled from under a dragging hand).
"""

from __future__ import annotations

import threading
import time

import numpy as np
import viser

from app.controls import Controls, same
from app.notices import Notice, NoticeBoard
from app.panels.plots import PLOT_RATE_HZ
from app.protocol import RunnerState
from app.sim_proxy import SimRunner
from view import camera
from view.meshes import RobotMeshes
from view.scene import SceneRenderer
from walking.snapshot import Snapshot

RENDER_RATE_HZ = 30.0
# "light display" (a weak machine, software WebGL): plain lights (no environment map, no
# shadows: SceneRenderer.set_full_lighting), and every scene frame the page is sent is one
# the browser renders, so it is sent fewer (the sim runs on regardless).
LIGHT_RENDER_RATE_HZ = 10.0
LIGHT_PLOT_RATE_HZ = 1.0  # and the charts redrawn once a second
STATUS_PERIOD_S = 0.1  # the status text (and the write-back) at most this often
RESYNC_GRACE_S = 0.5
NOTICES_SHOWN = 6
NOTICE_TOAST_S = 6.0
NOTICE_TOASTS_PER_FRAME = 2  # newest warnings/errors shown as toasts per frame (a flood of
# rejected values must not become a flood of toasts on every client)
DRAW_TIMES_KEPT = 1000
STOP_JOIN_S = 5.0
PHASE_TEXT = {
    "stand": "STAND (standing on both feet)",
    "dsp": "DSP (double support: CoM shifts)",
    "ssp_left": "SSP (left foot swinging)",
    "ssp_right": "SSP (right foot swinging)",
    "fallen": "FALLEN",
}


class RenderLoop:
    """Draws what the sim process publishes, in a thread of its own.

    Args:
        server: the viser server (the scene and the clients' notifications).
        runner: whose latest state is drawn.
        controls: the side panel (its panels, status, notice box and controls).
        notices: the notices to show.
        meshes: the robot's meshes for the scene.
    """

    def __init__(self, server: viser.ViserServer, runner: SimRunner, controls: Controls,
                 notices: NoticeBoard, meshes: RobotMeshes) -> None:
        self._server = server
        self._runner = runner
        self._controls = controls
        self._notices = notices
        self._meshes = meshes
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="render", daemon=True)
        self._last_notice_id = 0
        self._last_snapshot: object = None  # the snapshot drawn last
        self._robot_opacity_shown = 1.0  # what the scene shows
        self._abandoned_drawn: object = None  # the abandoned future drawn (app.rewind)
        self._last_camera_t = 0.0  # sim time of the snapshot the cameras last saw
        self._framed: set[int] = set()  # clients whose camera has been framed once
        self._light_shown = False  # the light display is on
        self.scene: SceneRenderer | None = None
        self.frames_drawn = 0
        self.draw_times_s: list[float] = []  # wall time of each scene draw (the latest)

    def start(self, state: RunnerState) -> None:
        """Draw `state` (the first one published), then keep drawing in the thread."""
        self.scene = SceneRenderer(self._server, self._meshes)
        self.scene.draw(state.snapshot)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(STOP_JOIN_S)

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        last_status = -1.0
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            try:
                state = self._runner.state()
                self._draw(state)
                now = time.perf_counter()
                if state is not None and now - last_status >= STATUS_PERIOD_S:
                    self._controls.status.content = status_text(state)
                    last_status = now
                    self._write_back(state)
                self._show_notices()
            except Exception as err:  # noqa: BLE001 -- keep drawing, and say so
                self._notices.post("error", f"renderer error: {err!r}")
                time.sleep(1.0 / RENDER_RATE_HZ)
            period = 1.0 / (LIGHT_RENDER_RATE_HZ if self._light_shown else RENDER_RATE_HZ)
            next_frame += period
            delay = next_frame - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_frame = time.perf_counter()

    def _draw(self, state: RunnerState | None) -> None:
        scene, values = self.scene, self._controls.values
        assert scene is not None  # set by start, before the thread runs
        with values.lock:
            opacity, follow = values.robot_opacity, values.camera_follow
            light = values.light_display
        if opacity != self._robot_opacity_shown:
            scene.set_robot_opacity(opacity)
            self._robot_opacity_shown = opacity
        if light != self._light_shown:
            scene.set_full_lighting(not light)
            self._controls.plots_panel.rate_hz = LIGHT_PLOT_RATE_HZ if light else PLOT_RATE_HZ
            self._light_shown = light
        if state is None:
            return
        abandoned = self._runner.abandoned
        if abandoned is not self._abandoned_drawn:
            scene.draw_abandoned(None if abandoned is None else
                                 {"com": abandoned.com, **abandoned.feet})
            self._abandoned_drawn = abandoned
        shown = state.moment or state.snapshot  # a moment rewound to, or the live walk
        self._frame_new_pages(shown)
        if shown is not self._last_snapshot:
            start = time.perf_counter()
            scene.draw(shown)
            self.draw_times_s.append(time.perf_counter() - start)
            del self.draw_times_s[:-DRAW_TIMES_KEPT]
            self.frames_drawn += 1
            self._last_snapshot = shown
            self._move_cameras(shown, follow)
        for panel in self._controls.panels:
            panel.update(state)

    def _frame_new_pages(self, snap: Snapshot) -> None:
        """A page that just told its camera gets the default view of the robot, paused
        or not (viser's initial camera alone left a new page looking at the robot from
        metres away)."""
        clients = self._server.get_clients()
        new = [c for i, c in clients.items() if i not in self._framed and camera.reported(c)]
        if new:
            camera.frame(new, np.asarray(snap.q, float))
        self._framed = {i for i in clients if i in self._framed} | {c.client_id for c in new}

    def _move_cameras(self, snap: Snapshot, follow: bool) -> None:
        """Follow the robot; after a Reset (the sim time went back), frame it anew."""
        restarted = snap.t < self._last_camera_t or (snap.t == 0.0 < self._last_camera_t)
        self._last_camera_t = snap.t
        clients = list(self._server.get_clients().values())
        if restarted:
            camera.frame(clients, np.asarray(snap.q, float))
        elif follow:
            camera.follow(clients, np.asarray(snap.q, float))

    def _write_back(self, state: RunnerState) -> None:
        """Write the authoritative value into every control that shows another one."""
        now = time.time()
        for handle, value, pending_seq in self._controls.targets(state):
            if pending_seq > state.processed_seq or same(handle.value, value):
                continue
            if now - handle.update_timestamp < RESYNC_GRACE_S:
                continue
            handle.value = value

    def _show_notices(self) -> None:
        new = self._notices.since(self._last_notice_id)
        if not new:
            return
        self._last_notice_id = new[-1].id
        shown = self._notices.latest(NOTICES_SHOWN)
        self._controls.notice_box.content = "**Notices** (newest last):\n\n" + "\n".join(
            f"- {notice_line(n)}" for n in shown)
        for notice in [n for n in new if n.level != "info"][-NOTICE_TOASTS_PER_FRAME:]:
            for client in self._server.get_clients().values():
                client.add_notification(
                    notice.level.capitalize(), notice.text, auto_close_seconds=NOTICE_TOAST_S,
                    color="red" if notice.level == "error" else "yellow")


def notice_line(notice: Notice) -> str:
    # Words, not emoji: a browser without an emoji font draws those as empty boxes.
    marker = {"info": "", "warning": "**warning:** ", "error": "**error:** "}.get(
        notice.level, "")
    return f"{marker}{notice.text}"


def plural(count: int, noun: str) -> str:
    """"1 swing", "2 swings"."""
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def status_text(state: RunnerState) -> str:
    """The Walk tab's status: phase, sim time, the outcome or the mode, the steps."""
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
    timeline = timeline_text(state)
    contact = ", ".join(snap.feet_in_contact) or "none"
    missed = (f" ({plural(snap.missed_touchdowns, 'swing')} timed out in the air)"
              if snap.missed_touchdowns else "")
    if state.push_armed:
        push = f"  \n**Push:** {state.push_armed}, armed for the next single support"
    elif state.push_verdict:
        push = f"  \n**Last push:** {state.push_verdict}"
    else:
        push = ""
    return (f"**Phase:** {phase}  \n**Sim time:** {snap.t:.3f} s  \n{mode}  \n"
            f"**Footsteps done:** {done} of {len(snap.footsteps)}, {snap.steps_landed} landed"
            f"{missed}; **feet in contact:** {contact}{push}{timeline}")


def timeline_text(state: RunnerState) -> str:
    """Which branch is live, the moment shown, the rewind window (app.rewind)."""
    tl = state.timeline
    if tl is None:
        return ""
    if tl.branch == 0:
        branch = "the first walk since Reset"
    else:
        branch = f"branch {tl.branch}, from t = {tl.branched_at_s:.2f} s" + (
            " (the first future drawn faded)" if tl.abandoned else "")
    viewing = ("" if state.moment is None or tl.viewing_s is None else
               f"  \n**Rewound to t = {tl.viewing_s:.3f} s** (paused; the live walk is at "
               f"t = {tl.end_s:.3f} s; Branch from here walks on from this moment)")
    return (f"  \n**Live:** {branch}{viewing}  \n**Rewind window:** {tl.start_s:.1f} to "
            f"{tl.end_s:.1f} s, {tl.checkpoints} checkpoints, "
            f"{tl.checkpoint_bytes / 1e6:.1f} MB")

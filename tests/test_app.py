"""The teaching app, end to end over viser's websocket protocol (no browser).

One real app (viser server, sim thread, renderer) runs headless on a free port for the
whole module; a raw websocket client speaks viser's wire protocol to it, exactly as a
browser would (or as a hostile page could): it discovers the controls from the replay,
sends GuiUpdateMessages, and the tests check the backend's parameter store, the walk,
and the values written back to the controls.
"""

from __future__ import annotations

import ast
import math
import pathlib
import re
import socket
import subprocess
import sys

import numpy as np
import pytest

from app.param_widgets import applies_when, control_label, slider_step
from app.protocol import (
    LoadPreset,
    NextPhase,
    Pause,
    Reset,
    SetSpeed,
    ShowMoment,
    Speed,
    Walk,
)
from app.server import PortInUseError, TeachingApp, port_is_free
from app.wire_client import RawClient
from tests.app_helpers import (
    APP_TEST_TIMEOUT_S,
    RUNAWAY_S,
    read_until,
    wait_applied,
    wait_event,
    wait_processed,
    wait_sim,
)
from view.meshes import RobotMeshes
from view.scene import (
    AT_TORQUE_LIMIT_RGB,
    SLIP_COLORMAP,
    convex_hull_xy,
    drawn_contacts,
    friction_cone_segments,
    polyline_segments,
    slip_color,
)
from walking.params import param_field, param_fields, step_fields
from walking.presets import PRESETS

REPO = pathlib.Path(__file__).resolve().parents[1]
SETTLE_TICKS = 10  # single steps after which both feet rest on their 4 corners
# Sim time within which an effect must show once its cause is applied (the waits have no
# wall-clock budget: they follow the sim, tests/app_helpers.py).
FALL_WITHIN_SIM_S = 3.0  # a 15 N s push topples the robot within this
SHORT_WALK_WITHIN_SIM_S = 10.0  # a 0.05 m walk (2 steps) ends standing within this
PHASE_WITHIN_SIM_S = 2.0  # the FSM changes phase within this while walking
GHOST_WITHIN_SIM_S = 3.0  # the zmp-preview plan's ghost shows within this of walking
LIVE_FIELD_WITHIN_SIM_S = 0.1  # a tick field reaches the walker within this
pytestmark = pytest.mark.timeout(APP_TEST_TIMEOUT_S)  # a runaway guard only


def connect(app, **options) -> RawClient:
    """A raw client, once the server has registered it (the client list grew)."""
    before = set(app.server.get_clients())
    c = RawClient(app.port, **options)
    if options.get("send_camera", True):  # viser lists a client once it sent a camera
        wait_event(lambda: set(app.server.get_clients()) - before, "the client to register")
    return c


@pytest.fixture
def client(app):
    c = connect(app)
    yield c
    c.close()


@pytest.fixture
def fresh(app):
    """Start each test from the classroom preset at the initial state."""
    app.runner.submit(SetSpeed(Speed.REAL_TIME))
    wait_processed(app, app.runner.submit(Reset()), "the reset")
    wait_processed(app, app.runner.submit(LoadPreset("classroom")), "the preset")
    assert app.runner.state().params == PRESETS["classroom"]
    state = wait_processed(app, app.runner.submit(Reset()), "the reset")
    assert state.snapshot.t == 0.0
    return app


def label_of(name: str) -> str:
    """The label of a WalkParams field's control."""
    return control_label(param_field(name))


def set_param(app, client: RawClient, name: str, value) -> object:
    """Send a WalkParams field's value as a browser would; the state once the sim process
    has applied what its callback submitted."""
    before = app.controls.pending_seq(name)
    client.set_value(label_of(name), value)
    return wait_applied(app, name, before, f"{name} = {value!r}")


def has_notice(app, text: str) -> bool:
    return any(text in t for t in notice_texts(app))


def notice_texts(app) -> list[str]:
    return [n.text for n in app.notices.latest(50)]


# ---------------------------------------------------------------------------- pure parts
def test_app_never_imports_dartpy():
    for path in (REPO / "app").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not any(n.split(".")[0] == "dartpy" for n in names), path


def test_convex_hull_of_two_feet():
    left = np.array([[0, 0.03, 0], [0.15, 0.03, 0], [0.15, 0.09, 0], [0, 0.09, 0]])
    right = left - [0, 0.12, 0]
    hull = convex_hull_xy(np.vstack([left, right, [[0.07, 0.0, 0.0]]]))  # inner point
    assert len(hull) == 4
    area = 0.5 * abs(np.dot(hull[:, 0], np.roll(hull[:, 1], 1))
                     - np.dot(hull[:, 1], np.roll(hull[:, 0], 1)))
    assert area == pytest.approx(0.15 * 0.18)


def test_friction_without_normal_force_is_drawn_red():
    """A contact that carries friction but no normal force (DART's dantzig solver makes
    them) is drawn, and its slip ratio paints it the colour of the cone's edge and beyond;
    a contact with almost no force is not drawn."""
    from walking.observe import slip_ratios

    forces = np.array([[8.0, -3.0, 0.0], [2.0, 0.0, 100.0], [0.1, 0.0, 0.2]])
    assert drawn_contacts(forces).tolist() == [True, True, False]
    ratio = slip_ratios(forces, 0.7)
    assert slip_color(ratio[0]) == SLIP_COLORMAP[-1][1]
    assert slip_color(ratio[1]) != SLIP_COLORMAP[-1][1]


def test_friction_pyramid_follows_mu():
    apex = np.zeros((1, 3))
    segments = friction_cone_segments(apex, mu_tilde=0.5, height_m=0.1)
    assert segments.shape == (8, 2, 3)
    rim = segments[:4, 1]
    assert np.allclose(np.abs(rim[:, :2]), 0.05) and np.allclose(rim[:, 2], 0.1)
    assert polyline_segments(np.zeros((5, 3))).shape == (4, 2, 3)


def test_controls_have_a_step_and_a_when():
    for f in param_fields():
        assert applies_when(f) in ("tick", "step", "reset")
        if f.metadata["kind"] == "float":
            step = slider_step(f.metadata["lo"], f.metadata["hi"])
            assert 0 < step <= (f.metadata["hi"] - f.metadata["lo"]) / 10


def test_meshes_are_upright_at_the_standing_pose(app):
    """With the Y-up fix the thighs and shanks are vertical and the head is on top."""
    meshes = RobotMeshes()
    q = app.runner.state().snapshot.q
    poses = meshes.poses(q)
    tops = {}
    for mesh, p, wxyz in zip(meshes.meshes, poses.positions_world_m, poses.wxyz,
                             strict=True):
        w, x, y, z = wxyz
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        world = mesh.vertices_m @ R.T + p
        extent = world.max(axis=0) - world.min(axis=0)
        if "upper_leg" in mesh.name or "lower_leg" in mesh.name:
            assert extent[2] > max(extent[0], extent[1]), mesh.name
        tops[mesh.name] = world[:, 2].max()
        if "foot" in mesh.name:
            assert world[:, 2].min() == pytest.approx(0.0, abs=0.01), mesh.name
    assert max(tops, key=tops.get) == "head_0"


# ---------------------------------------------------------------------------- port
def test_taken_port_is_refused_in_process():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert not port_is_free("127.0.0.1", port)
        with pytest.raises(PortInUseError, match=str(port)):
            TeachingApp(port=port)


def test_cli_exits_2_on_a_taken_port():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = subprocess.run([sys.executable, "-m", "app", "--port", str(port)],
                                cwd=REPO, capture_output=True, text=True, timeout=RUNAWAY_S,
                                check=False)
    assert result.returncode == 2
    assert f"port {port}" in result.stderr and "in use" in result.stderr


# ---------------------------------------------------------------------------- over the wire
def test_replay_lists_every_parameter_with_its_range(app, client):
    for f in param_fields():
        message = client.controls[label_of(f.name)]
        if f.metadata["kind"] == "float":
            assert message["props"]["min"] == f.metadata["lo"]
            assert message["props"]["max"] == f.metadata["hi"]
            assert isinstance(message["value"], float)  # float controls, never int
    assert "Walk" in client.controls and "Reset" in client.controls
    themes = [m for m in client.replay if m["type"] == "ThemeConfigurationMessage"]
    assert themes and themes[-1]["show_share_button"] is False  # no public tunnel button


def test_slider_changes_the_backend_and_the_walk_goes_on(fresh, client):
    app = fresh
    client.click("Walk")
    wait_sim(app, lambda s: s.running, "walking")
    # A live field reaches the walker's own parameters at the next tick ...
    set_param(app, client, "w_com_dsp", 20.0)
    wait_sim(app, lambda s: s.snapshot.params.w_com_dsp == 20.0, "w_com_dsp in the walker",
             within_sim_s=LIVE_FIELD_WITHIN_SIM_S)
    # ... a gait field goes into the store now and into the walker from the next step.
    state = set_param(app, client, "swing_height", 0.035)
    assert state.params.swing_height == 0.035
    t0 = app.runner.state().snapshot.t
    wait_sim(app, lambda s: s.snapshot.t > t0 + 0.3, "0.3 s of walking")
    state = app.runner.state()
    assert state.running and not state.snapshot.fell
    assert state.params.w_com_dsp == 20.0 and state.params.swing_height == 0.035
    client.click("Pause")
    wait_sim(app, lambda s: not s.running, "the pause")


def test_nan_inf_and_wrong_types_are_rejected(fresh, client):
    app = fresh
    label = label_of("step_length")
    before = app.runner.state().params.step_length
    for bad in (float("nan"), "nan", float("inf"), "1e999", -math.inf):
        client.set_value(label, bad)
        wait_event(lambda: has_notice(app, "rejected: step"),
                   f"a rejection notice for {bad!r}")
        app.notices.post("info", "--")  # separates the next case's notice
    for bad in ("abc", [1, 2], {"x": 1}):  # viser's own float() cast refuses these
        client.set_value(label, bad)
    client.set_value(label_of("cone"), "square")
    # The gate handles one client's messages in order: once the last is refused, so are
    # the ones before it (and none reached a callback or the sim).
    wait_event(lambda: has_notice(app, "rejected: cone"), "a rejection notice for cone")
    state = app.runner.state()
    assert state.params.step_length == before and state.params.cone == "inner"
    # The controls show the authoritative values again, for every client.
    wait_event(lambda: app.controls.handle("step_length").value == before,
               "the step length control re-synced")
    wait_event(lambda: app.controls.handle("cone").value == "inner",
               "the cone control re-synced")
    assert app.server.get_clients(), "the bad values must not drop the client"


def test_planner_switch_turn_and_their_bad_values(fresh, client):
    """The CoM planner and the turn are controls like any other: a switch applies from
    the next step and the zmp-preview plan's ghost and ZMP reference reach the snapshot;
    a turn that crosses the feet and an unknown planner name are refused with a notice."""
    app = fresh
    state = set_param(app, client, "com_planner", "zmp-preview")
    assert state.snapshot.params.com_planner == "zmp-preview"  # at rest: at once
    state = set_param(app, client, "turn_deg", 45.0)
    assert state.snapshot.params.turn_deg == 45.0
    client.click("Walk")
    wait_sim(app, lambda s: len(s.snapshot.com_ghost) > 0, "the LIPM ghost",
             within_sim_s=GHOST_WITHIN_SIM_S)
    snap = app.runner.state().snapshot
    assert snap.zmp_reference.shape == snap.com_ghost.shape
    assert abs(snap.footsteps[-1].yaw_rad - math.radians(45.0)) < 1e-9
    client.click("Pause")
    app.notices.post("info", "--")
    set_param(app, client, "distance", 0.05)  # 45 deg over 0.05 m: the feet would cross
    # The sim process's notice comes over the pipe before the state that applied it.
    assert has_notice(app, "feet would cross"), "the crossing turn refused"
    client.set_value(label_of("com_planner"), "dcm")
    wait_event(lambda: any("rejected: com planner" in t and "dcm" in t
                           for t in notice_texts(app)), "the unknown planner refused")
    state = app.runner.state()
    assert state.params.distance == PRESETS["classroom"].distance
    assert state.params.com_planner == "zmp-preview"
    assert app.server.get_clients(), "the bad values must not drop the client"


def test_out_of_range_is_clamped_and_resynced(fresh, client):
    app = fresh
    hi = param_field("t_ssp").metadata["hi"]
    state = set_param(app, client, "t_ssp", 1e9)
    assert state.params.t_ssp == hi
    assert any("t_ssp: 1e+09 clamped to" in t for t in notice_texts(app))
    wait_event(lambda: app.controls.handle("t_ssp").value == hi, "the control re-synced")
    messages = client.read(1.0)  # the write-back reaches the client that sent 1e9 too
    uuid = client.controls[label_of("t_ssp")]["uuid"]
    echoed = [m["updates"]["value"] for m in messages
              if m["type"] == "GuiUpdateMessage" and m["uuid"] == uuid]
    assert echoed == [] or echoed[-1] == hi


def test_a_client_that_skips_the_callbacks_cannot_change_the_walk(fresh):
    """No camera message: viser stores the value but runs no callback. The sim reads only
    its own store, and the renderer writes the authoritative value back."""
    app = fresh
    rogue = connect(app, send_camera=False)
    try:
        before = app.runner.state().params.spread
        rogue.set_value(label_of("spread"), 0.09)
        wait_event(lambda: app.controls.handle("spread").value == 0.09,
                   "viser to store the rogue value")
        wait_event(lambda: app.controls.handle("spread").value == before,
                   "the control re-synced")
        assert app.runner.state().params.spread == before
    finally:
        rogue.close()


def test_updates_naming_internal_fields_are_dropped(fresh, client):
    """viser would assign any named field of a handle's state (its callback list too)."""
    app = fresh
    assert app.update_filter_installed
    uuid = client.controls[label_of("w_chest")]["uuid"]
    malformed = app.gate.counters.malformed
    client.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"update_cb": []}})
    client.send({"type": "GuiUpdateMessage", "uuid": uuid,
                 "updates": {"value": 500.0, "extra": 1}})
    wait_event(lambda: app.gate.counters.malformed >= malformed + 2, "both dropped")
    assert app.controls.handle("w_chest").value == PRESETS["classroom"].w_chest
    state = set_param(app, client, "w_chest", 2.5)  # the callbacks are still there
    assert state.params.w_chest == 2.5, "w_chest via callback"


def test_preset_dropdown_loads_every_field(fresh, client):
    app = fresh
    before = app.controls.pending_seq("t_dsp")  # a preset is pending for every field
    client.set_value("preset", "seed-feasible")
    state = wait_applied(app, "t_dsp", before, "the preset")
    assert state.params == PRESETS["seed-feasible"]
    wait_event(lambda: app.controls.handle("t_dsp").value == PRESETS["seed-feasible"].t_dsp,
               "the t_dsp control showing the preset")
    client.set_value("preset", "no-such-preset")
    wait_event(lambda: has_notice(app, "rejected: preset"), "the preset refused")
    assert app.runner.state().params == PRESETS["seed-feasible"]


def test_single_step_and_reset_restore_the_initial_state(fresh, client):
    app = fresh
    q0 = app.runner.state().snapshot.q.copy()
    for _ in range(3):
        client.click("Single step (1 ms)")
    wait_sim(app, lambda s: s.snapshot.t >= 0.003 - 1e-9, "three ticks")
    assert not app.runner.state().running
    client.click("Reset")
    wait_sim(app, lambda s: s.snapshot.t == 0.0, "the reset")
    assert np.array_equal(app.runner.state().snapshot.q, q0)


def test_a_hard_push_makes_it_fall_pause_and_say_why(fresh, client):
    app = fresh
    client.set_value("speed", Speed.AS_FAST_AS_POSSIBLE.value)
    client.set_value("impulse [N s]", 1e6)  # clamped to the slider's maximum
    client.set_value("direction", "backward (-x)")
    wait_event(lambda: app.controls.values.push_direction == "backward (-x)", "the direction")
    client.click("Walk")
    wait_sim(app, lambda s: s.running, "walking")
    client.click("Push")
    wait_sim(app, lambda s: s.snapshot.fell, "the fall", within_sim_s=FALL_WITHIN_SIM_S)
    state = app.runner.state()
    assert not state.running and state.snapshot.fall_reason
    assert any("fell" in t for t in notice_texts(app))
    assert "FELL" in app.controls.status.content or state.snapshot.fell
    # The push's verdict, in the notices and the status.
    assert re.search(r"push of 15\.0 N s backward at t = .*: fell at t = [0-9.]+ s",
                     state.push_verdict), state.push_verdict
    assert has_notice(app, state.push_verdict)
    wait_event(lambda: "Last push:" in app.controls.status.content, "the status's verdict")
    client.click("Walk")  # refused until Reset
    wait_event(lambda: has_notice(app, "press Reset first"), "the refusal")
    client.click("Reset")
    wait_sim(app, lambda s: s.snapshot.t == 0.0 and not s.snapshot.fell, "the reset")


def test_a_push_at_the_next_single_support_is_caught(fresh, client):
    """Armed while standing, the push waits for the walk's first single support; the
    classroom gait catches 3 N s forward, and the status says so."""
    app = fresh
    client.set_value("speed", Speed.AS_FAST_AS_POSSIBLE.value)
    client.set_value("impulse [N s]", 3.0)
    client.set_value("direction", "forward (+x)")
    client.set_value("when", "at the next single support")
    wait_event(lambda: (app.controls.values.push_when != "now"
                        and app.controls.values.push_impulse_ns == 3.0
                        and app.controls.values.push_direction == "forward (+x)"),
               "the push's settings")
    client.click("Push")
    wait_sim(app, lambda s: s.push_armed != "", "the push armed")
    assert app.runner.state().snapshot.t == 0.0  # nothing pushed yet
    client.click("Walk")
    state = wait_sim(app, lambda s: "caught" in s.push_verdict or s.snapshot.fell,
                     "the push's verdict", within_sim_s=SHORT_WALK_WITHIN_SIM_S)
    assert re.search(r"push of 3\.0 N s forward at t = [0-9.]+ s \(ssp_(left|right)\): "
                     r"caught (in [0-9.]+ s|at once)", state.push_verdict), state.push_verdict
    assert state.push_armed == "" and not state.snapshot.fell
    client.set_value("when", "now")


def test_friction_pyramids_open_with_mu(fresh, client):
    app = fresh
    state = set_param(app, client, "mu", 1.0)
    assert state.snapshot.mu_tilde == pytest.approx(1 / math.sqrt(2)), "mu_tilde from mu"
    for _ in range(SETTLE_TICKS):  # DART reports all 8 corner contacts after a few steps
        client.click("Single step (1 ms)")
    wait_sim(app, lambda s: s.snapshot.t >= SETTLE_TICKS * 0.001 - 1e-9, "the single steps")
    wait_event(lambda: app.scene._cones.visible and len(app.scene._cones.points) == 8 * 8,
               "a friction pyramid at each of the 8 loaded corners")
    segments = np.asarray(app.scene._cones.points)
    edges = segments[0::8, 1] - segments[0::8, 0]  # first edge of each pyramid
    assert len(edges) == 8  # 4 corners on each foot
    assert np.allclose(np.abs(edges[:, 0]) / edges[:, 2], 1 / math.sqrt(2), atol=1e-3)


def test_a_short_walk_ends_standing_then_walks_back(fresh, client):
    app = fresh
    client.click("Walk back")  # not at the end of a walk yet
    wait_event(lambda: has_notice(app, "Walk back works once"), "the refusal")
    state = set_param(app, client, "distance", 0.05)  # at t = 0: the plan changes at once
    assert len(state.snapshot.footsteps) == 2, "a 2-step plan"
    client.set_value("speed", Speed.AS_FAST_AS_POSSIBLE.value)
    client.click("Walk")
    wait_sim(app, lambda s: s.snapshot.finished, "the end of the walk",
             within_sim_s=SHORT_WALK_WITHIN_SIM_S)
    state = app.runner.state()
    assert not state.running and not state.snapshot.fell
    x_end = np.mean([s.position_world_m[0] for s in state.snapshot.footsteps[-2:]])
    assert x_end == pytest.approx(0.05)
    client.click("Walk back")
    wait_sim(app, lambda s: s.running, "walking back")
    wait_sim(app, lambda s: s.snapshot.finished, "the end of the walk back",
             within_sim_s=SHORT_WALK_WITHIN_SIM_S)
    snap = app.runner.state().snapshot
    assert not snap.fell
    assert np.mean([s.position_world_m[0] for s in snap.footsteps[-2:]]) == pytest.approx(0.0)


def test_renderer_draws_what_the_sim_publishes(fresh):
    """While the sim walks, the renderer draws the states it publishes: every published
    sim time is drawn (or passed) soon after, frame after frame. How many frames a second
    that makes is the machine's figure, measured by benchmarks/app_bench.py."""
    app = fresh
    wait_processed(app, app.runner.submit(Walk()), "the walk")
    frames = app.frames_drawn
    for _ in range(10):  # each pass needs a frame of its own: its state is newer
        published = wait_sim(app, lambda state: state.snapshot.t > app.scene.drawn_t,
                             "a state newer than the frame drawn").snapshot.t
        wait_event(lambda t=published: app.scene.drawn_t >= t,
                   f"the renderer drawing the state of t = {published:.3f} s")
    assert app.frames_drawn >= frames + 10
    app.runner.submit(Reset())


def test_support_polygon_shows_at_the_initial_state(fresh):
    """Before the first physics step the feet stand flat on the ground: the snapshot
    reports them in contact, so the support polygon is drawn at t = 0 already."""
    app = fresh
    snap = app.runner.state().snapshot
    assert snap.t == 0.0 and set(snap.feet_in_contact) == {"left", "right"}
    wait_event(lambda: app.scene._support_line.visible, "the support polygon")
    # Contact points at t = 0 are DART's from the previous run (if any): not drawn.
    wait_event(lambda: not app.scene._forces.visible, "no stale contact forces")
    points = np.asarray(app.scene._support_line.points)
    # The hull of both feet spans both soles laterally.
    assert np.ptp(points[:, :, 1]) > 2 * PRESETS["classroom"].spread


def test_apply_note_lists_every_field_from_the_params_metadata():
    from app.param_widgets import APPLY_NOTE, display_name
    from walking.params import RESET_FIELDS, fields_applying

    for name in fields_applying("tick") + fields_applying("step") + RESET_FIELDS:
        assert display_name(name) in APPLY_NOTE  # the method's names: T_DSP, T_SSP


def test_server_process_loads_neither_dart_nor_the_kernels():
    """The app's server process draws snapshots only; DART and numba (about 150 MB) belong
    to the sim process (README, Performance: the app's memory)."""
    code = ("import sys, app.__main__, app.server, view.scene, app.sim_proxy; "
            "print(sorted(m for m in ('dartpy', 'numba', 'walking.walker', 'walking.jit') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=RUNAWAY_S, check=True, cwd=pathlib.Path(__file__).parent.parent)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------------------- the lesson
def _walk_until(app, condition, what, within_sim_s):
    """Walk at full speed until `condition(snapshot)` holds, then pause; the state."""
    app.runner.submit(SetSpeed(Speed.AS_FAST_AS_POSSIBLE))
    app.runner.submit(Walk())
    wait_sim(app, lambda s: condition(s.snapshot), what, within_sim_s=within_sim_s)
    state = wait_processed(app, app.runner.submit(Pause()), "the pause")
    assert not state.running
    wait_event(lambda: app.scene.drawn_t == state.snapshot.t, "the paused frame drawn")
    return state


def test_centre_of_pressure_zmp_and_cones_drawn_as_published(fresh):
    """The teal disc is the published centre of pressure (DART's force-weighted contact
    points, tests/test_observe.py), the orange one the plan's ZMP, and each drawn cone's
    colour is slip_color of its contact's published slip ratio."""
    app = fresh
    state = _walk_until(app, lambda s: s.phase == "ssp_right" and s.cop is not None,
                        "single support", within_sim_s=6.0)
    snap = state.snapshot
    assert np.allclose(app.scene._cop.position[:2], snap.cop[:2])
    assert app.scene._cop.visible
    assert np.allclose(app.scene._zmp_plan.position[:2], snap.zmp_plan[:2])
    loaded = np.linalg.norm(np.asarray(snap.contact_forces), axis=1) > 1.0
    expected = np.array([slip_color(r) for r in np.asarray(snap.slip_ratio)[loaded]])
    assert len(expected) > 0 and np.array_equal(app.scene.cone_colors, expected)
    colors = np.asarray(app.scene._cones.colors).reshape(-1, 8 * 2, 3)
    assert np.array_equal(colors[:, 0], expected)  # every segment of a cone, its colour
    app.runner.submit(Reset())


def test_qp_panel_shows_the_published_qp_state(fresh):
    app = fresh
    state = _walk_until(app, lambda s: s.t > 1.0 and s.qp.status == "SOLVED", "a second",
                        within_sim_s=2.0)
    app.qp_panel._last_s = -1.0
    app.qp_panel.update(state)
    qp = state.snapshot.qp
    text = app.qp_panel.text.content
    for kind, name in (("friction", "friction faces"), ("torque", "torque limits"),
                       ("joint", "joint limits")):
        assert f"| {name} | {qp.active[kind]} of {qp.rows[kind]} |" in text
    assert f"{qp.iterations} iterations" in text and qp.status in text
    assert "both feet" in text or "foot (controller" in text
    app.runner.submit(Reset())


def test_joints_at_their_limit_are_highlighted(fresh):
    """The links of the joints the snapshot names as at a limit take the highlight
    colours; the others keep theirs."""
    app = fresh
    state = wait_processed(app, app.runner.submit(LoadPreset("seed-feasible")), "preset")
    assert state.params == PRESETS["seed-feasible"]
    state = _walk_until(app, lambda s: len(s.joints_at_torque_limit) > 0,
                        "a joint at its torque limit", within_sim_s=10.0)
    snap = state.snapshot
    for joint in snap.joints_at_torque_limit:
        assert app.scene.highlighted[joint] == AT_TORQUE_LIMIT_RGB
        for i in app.meshes.meshes_of_joint(joint):
            assert tuple(app.scene._robot[i].color) == AT_TORQUE_LIMIT_RGB
    app.runner.submit(Reset())


def test_next_phase_pauses_at_the_phase_change(fresh):
    app = fresh
    phase0 = app.runner.state().snapshot.phase
    wait_processed(app, app.runner.submit(NextPhase()), "the command")
    wait_sim(app, lambda s: not s.running and s.snapshot.phase != phase0,
             "the pause at the phase change", within_sim_s=PHASE_WITHIN_SIM_S)
    snap = app.runner.state().snapshot
    assert snap.phase == "dsp" and not app.runner.state().pause_at_phase_change
    assert any("paused at the phase change" in t for t in notice_texts(app))
    app.runner.submit(Reset())


def test_the_plan_tab_shows_the_feasibility_of_the_gait_on_the_sliders(fresh, client):
    app = fresh
    client.set_value(label_of("t_dsp"), 0.1)
    client.set_value(label_of("t_ssp"), 0.1)
    t_dsp_index = step_fields().index("t_dsp")
    # The sim process computes the plan in a thread once the gait has settled (seconds of
    # work on a loaded machine): an event of the sim process, not a tick.
    state = wait_sim(app, lambda s: s.plan_current and s.plan.gait[t_dsp_index] == 0.1,
                     "the plan of the new gait")
    assert not state.plan.feasible
    wait_event(lambda: "✗" in app.plan_panel.verdict.content, "the verdict drawn")
    assert "not possible" in app.plan_panel.verdict.content
    in_use = state.params.swing_rule
    assert "(in use)" in app.plan_panel._titles[in_use].content
    app.runner.submit(LoadPreset("classroom"))
    wait_sim(app, lambda s: s.plan_current and s.plan.gait
             == tuple(getattr(PRESETS["classroom"], f) for f in step_fields()),
             "the classroom plan")


def test_camera_follow_and_plots_refuse_bad_values(fresh, client):
    app = fresh
    bad_values = app.gate.counters.bad_value
    client.set_value("camera follows the robot", "yes")
    client.set_value("camera follows the robot", 1)
    wait_event(lambda: app.gate.counters.bad_value >= bad_values + 2, "both refused")
    assert app.controls.values.camera_follow is True
    client.set_value("camera follows the robot", False)
    wait_event(lambda: app.controls.values.camera_follow is False, "follow off")
    client.set_value("camera follows the robot", True)
    wait_event(lambda: app.controls.values.camera_follow is True, "follow on")


def test_the_qp_panel_shows_darts_friction_beyond_the_model():
    """The QP panel's contact lines: the QP's mu against the ground's, a warning when the
    controller assumes more friction than the ground has, and friction at contacts that
    carry no normal force (as DART's dantzig solver applies it)."""
    import dataclasses

    from app.panels.qp import contact_lines
    from walking.presets import PRESETS
    from walking.walker import Walker

    w = Walker(PRESETS["classroom"].replace(distance=0.0), log=False)
    for _ in range(20):
        w.tick()
    snap = w.snapshot()
    text = "\n".join(contact_lines(snap))
    assert "mu = 0.70" in text and "ground has 1.00 (dantzig solver)" in text
    assert "more friction than the ground" not in text
    assert "8 loaded" in text and "without normal force: none" in text
    forces = np.vstack([snap.contact_forces, [[8.0, -3.0, 0.0]]])
    odd = dataclasses.replace(snap, contact_forces=forces,
                              params=snap.params.replace(ground_friction=0.5))
    text = "\n".join(contact_lines(odd))
    assert "more friction than the ground has" in text
    assert "without normal force: 1 contacts, 8.5 N" in text


def _last(messages: list[dict], kind: str, initial_too: bool = True) -> dict | None:
    """The last message of type `kind` (if not `initial_too`, of those not marked as
    viser's initial camera setup)."""
    found = [m for m in messages if m["type"] == kind and (initial_too or not m["initial"])]
    return found[-1] if found else None


def _full_lighting_sent(messages: list[dict], full: bool) -> bool:
    """The page's last environment map and default lights are the full lighting (the map
    and shadows) or the plain one (neither)."""
    env = _last(messages, "EnvironmentMapMessage")
    lights = _last(messages, "EnableLightsMessage")
    return (env is not None and lights is not None
            and (env["hdri_data"] is not None) == full and lights["cast_shadow"] == full)


def test_the_light_display_drops_the_environment_map_and_puts_it_back(app, client):
    """The light display (Display) draws with plain lights: the page is sent "no
    environment map" and lights without shadows; when it goes off again, the map (viser's
    own default) and the shadows come back."""
    client.set_value("light display", True)
    read_until(client, lambda ms: _full_lighting_sent(ms, full=False), "the plain lighting")
    client.set_value("light display", False)
    read_until(client, lambda ms: _full_lighting_sent(ms, full=True), "the full lighting")
    assert not app.controls.values.light_display


PAGE_FRAMED_AFTER_S = 0.2  # the page connects while the walk shows this moment
FAR_CAMERA = {"position": [5.0, -5.0, 5.0], "look_at": [0.0, 0.0, 0.0]}  # metres away


def test_a_new_page_gets_the_default_view_of_the_robot(app):
    """A page that tells a camera metres away (viser's initial one, or a stored view) is
    given the default view of the robot (view.camera.frame_offset) once, without a
    Reset, paused too: the first thing a class sees is the robot, not empty ground."""
    from app.wire_client import CAMERA_MESSAGE
    from view.camera import frame_offset, heading_rad

    # Paused on a moment of the rewind window: no new snapshot is drawn meanwhile.
    wait_processed(app, app.runner.submit(Walk()), "the walk")
    wait_sim(app, lambda s: s.snapshot.t > PAGE_FRAMED_AFTER_S, "some walking")
    wait_processed(app, app.runner.submit(ShowMoment(PAGE_FRAMED_AFTER_S)), "the rewind")
    c = connect(app, send_camera=False)
    try:
        c.send({**CAMERA_MESSAGE, **FAR_CAMERA})
        kinds = ("SetCameraPositionMessage", "SetCameraLookAtMessage")
        messages = read_until(c, lambda ms: all(_last(ms, k, initial_too=False) for k in kinds),
                              "the page's camera to be framed")
        position, look_at = (_last(messages, k, initial_too=False) for k in kinds)
        assert position is not None and look_at is not None
        state = app.runner.state()
        q = np.asarray((state.moment or state.snapshot).q, float)
        offset = np.subtract(position["position"], look_at["look_at"])
        assert np.allclose(offset, frame_offset(heading_rad(q)), atol=1e-6), offset
    finally:
        c.close()
        wait_processed(app, app.runner.submit(Reset()), "the reset")

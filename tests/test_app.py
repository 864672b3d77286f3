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
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from app.robot_meshes import RobotMeshes
from app.runner import LoadPreset, NextPhase, Pause, Reset, SetSpeed, Speed, Walk
from app.scene import (
    AT_TORQUE_LIMIT_RGB,
    SLIP_COLORMAP,
    convex_hull_xy,
    drawn_contacts,
    friction_cone_segments,
    polyline_segments,
    slip_color,
)
from app.server import (
    PortInUseError,
    TeachingApp,
    applies_when,
    control_label,
    port_is_free,
    slider_step,
)
from app.wire_client import RawClient
from tests.app_helpers import wait_for as shared_wait_for
from walking.params import param_field, param_fields, step_fields
from walking.presets import PRESETS

REPO = pathlib.Path(__file__).resolve().parents[1]
WAIT_S = 10.0  # longest wait for an effect to show (the machine is shared and slow)
POLL_S = 0.02
SETTLE_TICKS = 10  # single steps after which both feet rest on their 4 corners


def wait_for(condition, timeout_s: float = WAIT_S, what: str = "condition") -> None:
    shared_wait_for(condition, timeout_s, what)


@pytest.fixture
def client(app):
    c = RawClient(app.port)
    wait_for(lambda: len(app.server.get_clients()) >= 1, what="the client to register")
    yield c
    c.close()


@pytest.fixture
def fresh(app):
    """Start each test from the classroom preset at the initial state."""
    app.runner.submit(SetSpeed(Speed.REAL_TIME))
    seq = app.runner.submit(Reset())
    wait_for(lambda: app.runner.state().processed_seq >= seq)
    app.runner.submit(LoadPreset("classroom"))
    wait_for(lambda: app.runner.state().params == PRESETS["classroom"], what="the preset")
    seq = app.runner.submit(Reset())
    wait_for(lambda: app.runner.state().processed_seq >= seq
             and app.runner.state().snapshot.t == 0.0, what="the reset")
    return app


def label_of(name: str) -> str:
    """The label of a WalkParams field's control."""
    return control_label(param_field(name))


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
                                cwd=REPO, capture_output=True, text=True, timeout=60,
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
    wait_for(lambda: app.runner.state().running, what="walking")
    # A live field reaches the walker's own parameters at the next tick ...
    client.set_value(label_of("w_com_dsp"), 20.0)
    wait_for(lambda: app.runner.state().snapshot.params.w_com_dsp == 20.0,
             what="w_com_dsp in the walker")
    # ... a gait field goes into the store now and into the walker from the next step.
    client.set_value(label_of("swing_height"), 0.035)
    wait_for(lambda: app.runner.state().params.swing_height == 0.035,
             what="swing_height in the store")
    t0 = app.runner.state().snapshot.t
    wait_for(lambda: app.runner.state().snapshot.t > t0 + 0.3, what="0.3 s of walking")
    state = app.runner.state()
    assert state.running and not state.snapshot.fell
    assert state.params.w_com_dsp == 20.0 and state.params.swing_height == 0.035
    client.click("Pause")
    wait_for(lambda: not app.runner.state().running, what="the pause")


def test_nan_inf_and_wrong_types_are_rejected(fresh, client):
    app = fresh
    label = label_of("step_length")
    before = app.runner.state().params.step_length
    for bad in (float("nan"), "nan", float("inf"), "1e999", -math.inf):
        client.set_value(label, bad)
        wait_for(lambda: any("rejected: step" in t for t in notice_texts(app)),
                 what=f"a rejection notice for {bad!r}")
        app.notices.post("info", "--")  # separates the next case's notice
    for bad in ("abc", [1, 2], {"x": 1}):  # viser's own float() cast refuses these
        client.set_value(label, bad)
    client.set_value(label_of("cone"), "square")
    wait_for(lambda: any("rejected: cone" in t for t in notice_texts(app)),
             what="a rejection notice for cone")
    time.sleep(0.2)
    state = app.runner.state()
    assert state.params.step_length == before and state.params.cone == "inner"
    # The controls show the authoritative values again, for every client.
    wait_for(lambda: app._controls["step_length"].handle.value == before,
             what="the step length control re-synced")
    wait_for(lambda: app._controls["cone"].handle.value == "inner",
             what="the cone control re-synced")
    assert app.server.get_clients(), "the bad values must not drop the client"


# Each change re-runs the Plan tab's feasibility check in the sim process, which competes
# with the walk for the machine's cores: these waits allow for it.
PLAN_WAIT_S = 30.0


def test_planner_switch_turn_and_their_bad_values(fresh, client):
    """The CoM planner and the turn are controls like any other: a switch applies from
    the next step and the zmp-preview plan's ghost and ZMP reference reach the snapshot;
    a turn that crosses the feet and an unknown planner name are refused with a notice."""
    app = fresh
    client.set_value(label_of("com_planner"), "zmp-preview")
    wait_for(lambda: app.runner.state().snapshot.params.com_planner == "zmp-preview",
             PLAN_WAIT_S, what="the planner in the walker (at rest: at once)")
    client.set_value(label_of("turn_deg"), 45.0)
    wait_for(lambda: app.runner.state().snapshot.params.turn_deg == 45.0, PLAN_WAIT_S,
             what="the turn in the walker")
    client.click("Walk")
    wait_for(lambda: len(app.runner.state().snapshot.com_ghost) > 0, PLAN_WAIT_S,
             what="the LIPM ghost")
    snap = app.runner.state().snapshot
    assert snap.zmp_reference.shape == snap.com_ghost.shape
    assert abs(snap.footsteps[-1].yaw_rad - math.radians(45.0)) < 1e-9
    client.click("Pause")
    app.notices.post("info", "--")
    client.set_value(label_of("distance"), 0.05)  # 45 deg over 0.05 m: the feet would cross
    wait_for(lambda: any("feet would cross" in t for t in notice_texts(app)), PLAN_WAIT_S,
             what="the crossing turn refused")
    client.set_value(label_of("com_planner"), "dcm")
    wait_for(lambda: any("rejected: com planner" in t and "dcm" in t
                         for t in notice_texts(app)), PLAN_WAIT_S,
             what="the unknown planner refused")
    state = app.runner.state()
    assert state.params.distance == PRESETS["classroom"].distance
    assert state.params.com_planner == "zmp-preview"
    assert app.server.get_clients(), "the bad values must not drop the client"


def test_out_of_range_is_clamped_and_resynced(fresh, client):
    app = fresh
    hi = param_field("t_ssp").metadata["hi"]
    client.set_value(label_of("t_ssp"), 1e9)
    wait_for(lambda: app.runner.state().params.t_ssp == hi, what="t_ssp clamped")
    assert any("t_ssp: 1e+09 clamped to" in t for t in notice_texts(app))
    wait_for(lambda: app._controls["t_ssp"].handle.value == hi, what="the control re-synced")
    messages = client.read(1.0)  # the write-back reaches the client that sent 1e9 too
    uuid = client.controls[label_of("t_ssp")]["uuid"]
    echoed = [m["updates"]["value"] for m in messages
              if m["type"] == "GuiUpdateMessage" and m["uuid"] == uuid]
    assert echoed == [] or echoed[-1] == hi


def test_a_client_that_skips_the_callbacks_cannot_change_the_walk(fresh):
    """No camera message: viser stores the value but runs no callback. The sim reads only
    its own store, and the renderer writes the authoritative value back."""
    app = fresh
    rogue = RawClient(app.port, send_camera=False)
    try:
        before = app.runner.state().params.spread
        rogue.set_value(label_of("spread"), 0.09)
        wait_for(lambda: app._controls["spread"].handle.value == 0.09, timeout_s=2.0,
                 what="viser to store the rogue value")
        wait_for(lambda: app._controls["spread"].handle.value == before,
                 what="the control re-synced")
        assert app.runner.state().params.spread == before
    finally:
        rogue.close()


def test_updates_naming_internal_fields_are_dropped(fresh, client):
    """viser would assign any named field of a handle's state (its callback list too)."""
    app = fresh
    assert app.update_filter_installed
    uuid = client.controls[label_of("w_chest")]["uuid"]
    client.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"update_cb": []}})
    client.send({"type": "GuiUpdateMessage", "uuid": uuid,
                 "updates": {"value": 500.0, "extra": 1}})
    time.sleep(0.3)
    assert app._controls["w_chest"].handle.value == PRESETS["classroom"].w_chest
    client.set_value(label_of("w_chest"), 2.5)  # the callbacks are still there
    wait_for(lambda: app.runner.state().params.w_chest == 2.5, what="w_chest via callback")


def test_preset_dropdown_loads_every_field(fresh, client):
    app = fresh
    client.set_value("preset", "seed-feasible")
    wait_for(lambda: app.runner.state().params == PRESETS["seed-feasible"], what="the preset")
    wait_for(lambda: app._controls["t_dsp"].handle.value == PRESETS["seed-feasible"].t_dsp,
             what="the t_dsp control showing the preset")
    client.set_value("preset", "no-such-preset")
    wait_for(lambda: any("rejected: preset" in t for t in notice_texts(app)))
    assert app.runner.state().params == PRESETS["seed-feasible"]


def test_single_step_and_reset_restore_the_initial_state(fresh, client):
    app = fresh
    q0 = app.runner.state().snapshot.q.copy()
    for _ in range(3):
        client.click("Single step (1 ms)")
    wait_for(lambda: app.runner.state().snapshot.t >= 0.003 - 1e-9, what="three ticks")
    assert not app.runner.state().running
    client.click("Reset")
    wait_for(lambda: app.runner.state().snapshot.t == 0.0, what="the reset")
    assert np.array_equal(app.runner.state().snapshot.q, q0)


def test_a_hard_push_makes_it_fall_pause_and_say_why(fresh, client):
    app = fresh
    client.set_value("speed", Speed.AS_FAST_AS_POSSIBLE.value)
    client.set_value("impulse [N s]", 1e6)  # clamped to the slider's maximum
    client.set_value("direction", "backward (-x)")
    wait_for(lambda: app._push_direction == "backward (-x)")
    client.click("Walk")
    wait_for(lambda: app.runner.state().running, what="walking")
    client.click("Push")
    wait_for(lambda: app.runner.state().snapshot.fell, timeout_s=30.0, what="the fall")
    state = app.runner.state()
    assert not state.running and state.snapshot.fall_reason
    assert any("fell" in t for t in notice_texts(app))
    assert "FELL" in app._status.content or state.snapshot.fell
    client.click("Walk")  # refused until Reset
    wait_for(lambda: any("press Reset first" in t for t in notice_texts(app)))
    client.click("Reset")
    wait_for(lambda: app.runner.state().snapshot.t == 0.0
             and not app.runner.state().snapshot.fell, what="the reset")


def test_friction_pyramids_open_with_mu(fresh, client):
    app = fresh
    client.set_value(label_of("mu"), 1.0)
    wait_for(lambda: app.runner.state().snapshot.mu_tilde == pytest.approx(1 / math.sqrt(2)),
             what="mu_tilde from the new mu")
    for _ in range(SETTLE_TICKS):  # DART reports all 8 corner contacts after a few steps
        client.click("Single step (1 ms)")
    wait_for(lambda: app.runner.state().snapshot.t >= SETTLE_TICKS * 0.001 - 1e-9,
             what="the single steps")
    wait_for(lambda: app.scene._cones.visible and len(app.scene._cones.points) == 8 * 8,
             what="a friction pyramid at each of the 8 loaded corners")
    segments = np.asarray(app.scene._cones.points)
    edges = segments[0::8, 1] - segments[0::8, 0]  # first edge of each pyramid
    assert len(edges) == 8  # 4 corners on each foot
    assert np.allclose(np.abs(edges[:, 0]) / edges[:, 2], 1 / math.sqrt(2), atol=1e-3)


def test_a_short_walk_ends_standing_then_walks_back(fresh, client):
    app = fresh
    client.click("Walk back")  # not at the end of a walk yet
    wait_for(lambda: any("Walk back works once" in t for t in notice_texts(app)))
    client.set_value(label_of("distance"), 0.05)  # at t = 0: the plan changes at once
    wait_for(lambda: len(app.runner.state().snapshot.footsteps) == 2, what="a 2-step plan")
    client.set_value("speed", Speed.AS_FAST_AS_POSSIBLE.value)
    client.click("Walk")
    wait_for(lambda: app.runner.state().snapshot.finished, timeout_s=30.0,
             what="the end of the walk")
    state = app.runner.state()
    assert not state.running and not state.snapshot.fell
    x_end = np.mean([s.position_world_m[0] for s in state.snapshot.footsteps[-2:]])
    assert x_end == pytest.approx(0.05)
    client.click("Walk back")
    wait_for(lambda: app.runner.state().running, what="walking back")
    wait_for(lambda: app.runner.state().snapshot.finished, timeout_s=30.0,
             what="the end of the walk back")
    snap = app.runner.state().snapshot
    assert not snap.fell
    assert np.mean([s.position_world_m[0] for s in snap.footsteps[-2:]]) == pytest.approx(0.0)


def test_renderer_keeps_up(fresh):
    app = fresh
    seq = app.runner.submit(Walk())
    wait_for(lambda: app.runner.state().processed_seq >= seq)
    frames0, t0 = app.frames_drawn, time.monotonic()
    time.sleep(1.0)
    rate = (app.frames_drawn - frames0) / (time.monotonic() - t0)
    app.runner.submit(Reset())
    # 30 Hz target; the machine is shared, so only insist on clearly live updates.
    assert rate > 15.0, f"{rate:.1f} frames/s"


def test_support_polygon_shows_at_the_initial_state(fresh):
    """Before the first physics step the feet stand flat on the ground: the snapshot
    reports them in contact, so the support polygon is drawn at t = 0 already."""
    app = fresh
    snap = app.runner.state().snapshot
    assert snap.t == 0.0 and set(snap.feet_in_contact) == {"left", "right"}
    wait_for(lambda: app.scene._support_line.visible, what="the support polygon")
    # Contact points at t = 0 are DART's from the previous run (if any): not drawn.
    wait_for(lambda: not app.scene._forces.visible, what="no stale contact forces")
    points = np.asarray(app.scene._support_line.points)
    # The hull of both feet spans both soles laterally.
    assert np.ptp(points[:, :, 1]) > 2 * PRESETS["classroom"].spread


def test_apply_note_lists_every_field_from_the_params_metadata():
    from app.server import APPLY_NOTE
    from walking.params import RESET_FIELDS, fields_applying

    for name in fields_applying("tick") + fields_applying("step") + RESET_FIELDS:
        assert name.replace("_", " ") in APPLY_NOTE


def test_server_process_loads_neither_dart_nor_the_kernels():
    """The app's server process draws snapshots only; DART and numba (about 150 MB) belong
    to the sim process (README, Performance: the app's memory)."""
    code = ("import sys, app.__main__, app.server, app.scene, app.runner; "
            "print(sorted(m for m in ('dartpy', 'numba', 'walking.walker', 'walking.kernels') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True, cwd=pathlib.Path(__file__).parent.parent)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------------------- the lesson
def _walk_until(app, condition, what, timeout_s=30.0):
    """Walk at full speed until `condition(snapshot)` holds, then pause; the state."""
    app.runner.submit(SetSpeed(Speed.AS_FAST_AS_POSSIBLE))
    app.runner.submit(Walk())
    wait_for(lambda: condition(app.runner.state().snapshot), timeout_s=timeout_s, what=what)
    seq = app.runner.submit(Pause())
    wait_for(lambda: app.runner.state().processed_seq >= seq
             and not app.runner.state().running, what="the pause")
    state = app.runner.state()
    wait_for(lambda: app.scene.drawn_t == state.snapshot.t, what="the paused frame drawn")
    return state


def test_centre_of_pressure_zmp_and_cones_drawn_as_published(fresh):
    """The teal disc is the published centre of pressure (DART's force-weighted contact
    points, tests/test_observe.py), the orange one the plan's ZMP, and each drawn cone's
    colour is slip_color of its contact's published slip ratio."""
    app = fresh
    state = _walk_until(app, lambda s: s.phase == "ssp_right" and s.cop is not None,
                        "single support")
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
    state = _walk_until(app, lambda s: s.t > 1.0 and s.qp.status == "SOLVED", "a second")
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
    app.runner.submit(LoadPreset("seed-feasible"))
    wait_for(lambda: app.runner.state().params == PRESETS["seed-feasible"], what="preset")
    state = _walk_until(app, lambda s: len(s.joints_at_torque_limit) > 0,
                        "a joint at its torque limit")
    snap = state.snapshot
    for joint in snap.joints_at_torque_limit:
        assert app.scene.highlighted[joint] == AT_TORQUE_LIMIT_RGB
        for i in app._meshes.meshes_of_joint(joint):
            assert tuple(app.scene._robot[i].color) == AT_TORQUE_LIMIT_RGB
    app.runner.submit(Reset())


def test_next_phase_pauses_at_the_phase_change(fresh):
    app = fresh
    phase0 = app.runner.state().snapshot.phase
    seq = app.runner.submit(NextPhase())
    wait_for(lambda: app.runner.state().processed_seq >= seq, what="the command")
    wait_for(lambda: not app.runner.state().running
             and app.runner.state().snapshot.phase != phase0, timeout_s=20.0,
             what="the pause at the phase change")
    snap = app.runner.state().snapshot
    assert snap.phase == "dsp" and not app.runner.state().pause_at_phase_change
    assert any("paused at the phase change" in t for t in notice_texts(app))
    app.runner.submit(Reset())


def test_the_plan_tab_shows_the_feasibility_of_the_gait_on_the_sliders(fresh, client):
    app = fresh
    client.set_value(label_of("t_dsp"), 0.1)
    client.set_value(label_of("t_ssp"), 0.1)
    t_dsp_index = step_fields().index("t_dsp")
    wait_for(lambda: app.runner.state().plan_current
             and app.runner.state().plan.gait[t_dsp_index] == 0.1, timeout_s=30.0,
             what="the plan of the new gait")
    state = app.runner.state()
    assert not state.plan.feasible
    wait_for(lambda: "✗" in app.plan_panel.verdict.content, what="the verdict drawn")
    assert "not possible" in app.plan_panel.verdict.content
    in_use = state.params.swing_rule
    assert "(in use)" in app.plan_panel._titles[in_use].content
    app.runner.submit(LoadPreset("classroom"))
    wait_for(lambda: app.runner.state().plan_current and app.runner.state().plan.gait
             == tuple(getattr(PRESETS["classroom"], f) for f in step_fields()),
             timeout_s=30.0, what="the classroom plan")


def test_camera_follow_and_plots_refuse_bad_values(fresh, client):
    app = fresh
    client.set_value("camera follows the robot", "yes")
    client.set_value("camera follows the robot", 1)
    time.sleep(0.3)
    assert app._camera_follow is True
    client.set_value("camera follows the robot", False)
    wait_for(lambda: app._camera_follow is False, what="follow off")
    client.set_value("camera follows the robot", True)
    wait_for(lambda: app._camera_follow is True, what="follow on")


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

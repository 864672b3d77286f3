"""The app's guard by itself: its rejection rules (app.guard.value_problem) and the gate's
verdict on each kind of client message (ClientGate._admit), without the callbacks, the
parameter store or the sim process behind it (which would catch some of the same values
and hide a broken guard)."""

import ast
import math
import pathlib
import re
from unittest import mock

import pytest
import viser
from viser._messages import GuiUpdateMessage

from app.error_log import ErrorLog
from app.guard import (
    MAX_TEXT_CHARS,
    MAX_UUID_CHARS,
    UPDATE_BURST,
    ClientGate,
    value_problem,
)
from app.notices import NoticeBoard
from app.viser_adapter import PINNED_VISER_VERSION, version_problem
from tests.app_helpers import free_port

OPTIONS = ("inner", "outer")


@pytest.mark.parametrize("value", [
    math.nan, math.inf, -math.inf, "0.1", "1e999", "nan", True, False, None, [0.1],
    {"value": 1.0}, 10 ** 400,
])
def test_float_controls_refuse_what_is_not_a_finite_number(value):
    assert value_problem(0.5, value)


@pytest.mark.parametrize("value", [0.25, -3.0, 7, 0, 1e300])
def test_float_controls_take_finite_numbers(value):
    assert value_problem(0.5, value) == ""


@pytest.mark.parametrize("value", ["false", "true", 0, 1, None, 0.0, [True]])
def test_checkboxes_take_only_booleans(value):
    assert value_problem(True, value)
    assert value_problem(True, False) == "" and value_problem(False, True) == ""


@pytest.mark.parametrize("value", [3, None, b"inner", ["inner"], "round",
                                   "x" * (MAX_TEXT_CHARS + 1)])
def test_dropdowns_take_only_their_options(value):
    assert value_problem("inner", value, OPTIONS)
    assert value_problem("inner", "outer", OPTIONS) == ""


def test_other_control_types_accept_no_updates():
    assert value_problem(3, 4)  # integer controls are never created by the app
    assert value_problem(None, None)


def test_a_rejection_quotes_a_bounded_part_of_the_value():
    problem = value_problem(0.5, "9" * 10_000)
    assert len(problem) < 100


@pytest.fixture
def gate():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    slider = server.gui.add_slider("step", min=0.0, max=1.0, step=0.01, initial_value=0.5)
    dropdown = server.gui.add_dropdown("cone", OPTIONS, initial_value="inner")
    checkbox = server.gui.add_checkbox("limits", initial_value=True)
    notices, errors = NoticeBoard(), ErrorLog()
    g = ClientGate(server, notices, errors)
    assert g.install()
    try:
        yield g, {"slider": slider, "dropdown": dropdown, "checkbox": checkbox}
    finally:
        g.uninstall_logging()
        server.stop()


def _update(uuid, updates):
    return GuiUpdateMessage(uuid, updates)


def test_gate_admits_a_valid_update_of_each_control(gate):
    g, controls = gate
    for handle, value in ((controls["slider"], 0.7), (controls["dropdown"], "outer"),
                          (controls["checkbox"], False)):
        assert g._admit(1, _update(handle._impl.uuid, {"value": value}))
    assert g.counters.bad_value == g.counters.malformed == 0


@pytest.mark.parametrize("name, value", [
    ("slider", math.nan), ("slider", math.inf), ("slider", "0.5"), ("slider", True),
    ("dropdown", "round"), ("dropdown", 1), ("checkbox", "false"), ("checkbox", 1),
])
def test_gate_drops_a_bad_value_and_counts_it(gate, name, value):
    g, controls = gate
    assert not g._admit(1, _update(controls[name]._impl.uuid, {"value": value}))
    assert g.counters.bad_value == 1


@pytest.mark.parametrize("uuid, updates", [
    ("no-such-control", {"value": 0.5}),  # unknown control
    (None, {"value": 0.5}),
    (["a", "list"], {"value": 0.5}),
    ("x" * (MAX_UUID_CHARS + 1), {"value": 0.5}),
])
def test_gate_drops_updates_of_no_known_control(gate, uuid, updates):
    g, _ = gate
    assert not g._admit(1, _update(uuid, updates))
    assert g.counters.malformed == 1


@pytest.mark.parametrize("updates", [
    {"value": 0.5, "extra": 1},  # an extra field
    {"_impl": 0.5},  # a handle's internal field
    {},
    [0.5],
])
def test_gate_drops_updates_that_carry_anything_but_a_value(gate, updates):
    g, controls = gate
    assert not g._admit(1, _update(controls["slider"]._impl.uuid, updates))
    assert g.counters.malformed == 1


def test_gate_limits_each_clients_rate(gate):
    g, controls = gate
    uuid = controls["slider"]._impl.uuid
    admitted = sum(g._admit(7, _update(uuid, {"value": 0.5}))
                   for _ in range(int(UPDATE_BURST) + 50))
    assert admitted <= UPDATE_BURST + 2 and g.counters.rate_limited >= 48
    # another client has its own budget
    assert g._admit(8, _update(uuid, {"value": 0.5}))


# ---------------------------------------------------------------------------- the adapter
REPO = pathlib.Path(__file__).resolve().parents[1]
# viser's private names the gate needs: only app/viser_adapter.py may spell them.
VISER_PRIVATE_NAMES = ("_websock_server", "_incoming_handlers", "_gui_input_handle_from_uuid",
                       "_live_connections", "_background_event_loop", "_impl")
PRIVATE_MODULE = re.compile(r"\bviser\._(?!_)")  # viser._messages, not viser.__version__


def test_the_adapters_viser_is_the_one_pyproject_pins():
    pins = re.findall(r'"viser==([^"]+)"', (REPO / "pyproject.toml").read_text())
    assert pins == [PINNED_VISER_VERSION]
    assert version_problem() is None, "the installed viser is not the pinned one"


def test_another_viser_version_leaves_viser_unguarded_and_says_so():
    problem = version_problem("9.9.9")
    assert "viser 9.9.9" in problem and f"viser {PINNED_VISER_VERSION}" in problem
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        handlers = dict(server._websock_server._incoming_handlers)
        gate = ClientGate(server, NoticeBoard(), ErrorLog())
        with mock.patch.object(viser, "__version__", "9.9.9"):
            assert not gate.install()
        assert not gate.installed and gate.problem == problem
        assert server._websock_server._incoming_handlers == handlers  # untouched
    finally:
        server.stop()


def test_the_app_warns_when_its_guard_stays_off(capsys):
    from app.server import TeachingApp

    with mock.patch.object(viser, "__version__", "9.9.9"), \
            mock.patch("viser._client_autobuild.ensure_client_is_built"):
        app = TeachingApp(port=free_port())
    try:
        assert not app.update_filter_installed
        warning = f"warning: {version_problem('9.9.9')}"
        assert warning in capsys.readouterr().err.splitlines()
        assert any(n.text == version_problem("9.9.9") for n in app.notices.latest(5))
    finally:
        app.stop()


def test_no_module_but_the_adapter_touches_viser_privates():
    """No `x._name` on anything but self or cls, no import of a private module, and none
    of viser's private names, in app/ outside app/viser_adapter.py."""
    found = []
    for path in sorted((REPO / "app").rglob("*.py")):
        if path.name == "viser_adapter.py":
            continue
        text = path.read_text()
        found += [f"{path.name}: {name}" for name in VISER_PRIVATE_NAMES if name in text]
        found += [f"{path.name}: {m.group()}" for m in PRIVATE_MODULE.finditer(text)]
        for node in ast.walk(ast.parse(text)):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")
                    and not (isinstance(node.value, ast.Name)
                             and node.value.id in ("self", "cls"))):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
            if isinstance(node, ast.ImportFrom) and any(
                    part.startswith("_") and not part.startswith("__")
                    for part in (node.module or "").split(".")):
                found.append(f"{path.name}:{node.lineno}: from {node.module}")
    assert found == []

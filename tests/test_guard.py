"""The app's guard by itself: its rejection rules (app.guard.value_problem) and the gate's
verdict on each kind of client message (ClientGate._admit), without the callbacks, the
parameter store or the sim process behind it (which would catch some of the same values
and hide a broken guard)."""

import math

import pytest
import viser
from viser._messages import GuiUpdateMessage

from app.guard import (
    MAX_TEXT_CHARS,
    MAX_UUID_CHARS,
    UPDATE_BURST,
    ClientGate,
    ErrorLog,
    value_problem,
)
from app.notices import NoticeBoard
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

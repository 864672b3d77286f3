"""Reliability of the app's server side, over viser's real websocket protocol on loopback.

- fuzz: thousands of hostile GuiUpdateMessages (and other client messages) at every
  control while the robot walks; undecodable frames from throwaway connections;
- client churn: 30 clients connecting and leaving repeatedly, half of them by cutting
  the TCP connection;
- teacher mode: a watcher cannot change anything and is told so;
- deployment defaults: loopback bind, --lan, share tunnel refused, no free-text input.

Everything is bounded in count and in time. Errors are read from the app's `ErrorLog`
(callbacks, viser's event loop, the websocket library's connection handler), never from
stderr.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import os
import pathlib
import random
import subprocess
import sys
import threading
import time
from typing import Any
from unittest import mock

import pytest

from app.controls import PUSH_MAX_NS, ROBOT_OPACITY_MIN
from app.guard import UPDATES_PER_S
from app.protocol import LoadPreset, Pause, Reset, SetParam, SetSpeed, Speed, Walk
from app.server import TeachingApp
from app.wire_client import RawClient, decode_payload
from tests.app_helpers import (
    APP_TEST_TIMEOUT_S,
    RUNAWAY_S,
    cpu_hogs,
    free_port,
    read_until,
    wait_event,
    wait_processed,
    wait_sim,
)
from walking.params import param_fields, validate_value
from walking.presets import PRESETS

REPO = pathlib.Path(__file__).resolve().parents[1]
WAIT_S = 15.0  # longest join of a test's own client thread (it reads in short windows)
POLL_S = 0.02
SEED = 20240605
# --- fuzz ---
FUZZ_MESSAGES = 2500  # paced within the gate's per-client budget: all are validated
FUZZ_PACE_FRACTION = 0.9  # of app.guard.UPDATES_PER_S
FUZZ_MAX_S = 300.0  # a runaway guard of the paced sending (about 23 s)
FLOOD_MESSAGES = 3000  # then as fast as the socket takes them: mostly rate-limited
FUZZ_DRAIN_EVERY = 50  # the fuzzing client reads its inbox every this many messages
SAMPLE_PERIOD_S = 0.002  # the parameter checker looks at the published state this often
MIN_STATE_SAMPLES = 50  # published states checked (the sim publishes about 50 per s)
OVERSIZED_CHARS = 200_000
WALK_DISTANCE_M = 3.0  # long enough that the walk never ends during a test
# Pace is compared with the pace measured just before, in the same test, with the same
# clients connected: on this shared 2-core machine (a soak on one core, load 2.5-3) even
# the quiet sim manages only 0.74-0.79 x real time, so an absolute 1x cannot be asked.
BASELINE_S = 3.0
# Measured (sim/wall over the window divided by the baseline's), two runs: paced fuzz
# 0.89 and 0.79, flood 0.72 and 0.54, churn 0.76. The bounds leave room for the shared
# machine's noise and would still catch a sim that stalls for half the window.
MIN_PACE_FUZZ = 0.6
MIN_PACE_FLOOD = 0.35
# --- churn ---
CHURN_CLIENTS = 30
CHURN_ROUNDS = 2  # measured rounds, after one warm-up round
CHURN_STAY_S = (0.5, 2.0)  # how long each client stays connected (uniform)
CHURN_STAGGER_S = 0.2  # client i starts i times this late (a class arriving, not a storm)
POOL_THREAD_PREFIX = "ThreadPoolExecutor"  # viser's callback pool (32 workers at most)
POOL_MAX_WORKERS = 32


pytestmark = pytest.mark.timeout(APP_TEST_TIMEOUT_S)  # a runaway guard only








def make_app(**kwargs) -> TeachingApp:
    with mock.patch("viser._client_autobuild.ensure_client_is_built"):
        the_app = TeachingApp(port=free_port(), **kwargs)
    the_app.start()
    return the_app


@pytest.fixture(scope="module")
def app():
    the_app = make_app()
    yield the_app
    the_app.stop()


def start_walking(app: TeachingApp) -> None:
    """Classroom preset, a long walk, 1x real time, running."""
    runner = app.runner
    wait_processed(app, runner.submit(Reset()), "the reset")
    runner.submit(LoadPreset("classroom"))
    runner.submit(SetParam("distance", WALK_DISTANCE_M))
    runner.submit(SetSpeed(Speed.REAL_TIME))
    seq = runner.submit(Walk())
    state = wait_processed(app, seq, "the walk")
    assert state.running, "walking"


def sim_pace(app: TeachingApp, duration_s: float = BASELINE_S) -> float:
    """Sim seconds per wall second over `duration_s` now."""
    wall0, sim0 = time.perf_counter(), app.runner.state().snapshot.t
    time.sleep(duration_s)
    return (app.runner.state().snapshot.t - sim0) / (time.perf_counter() - wall0)


def error_counts(app: TeachingApp) -> dict[str, int]:
    return {k: app.errors.total(k) for k in ("callback", "event_loop", "connection")}


TEST_CLIENT_THREADS = ("recv_events", "keepalive")  # the websockets sync client's, here


def non_pool_threads() -> list[str]:
    """The app's threads (this process also runs the test's clients, whose websocket
    threads finish a moment after their close)."""
    return sorted(t.name for t in threading.enumerate()
                  if not t.name.startswith(POOL_THREAD_PREFIX)
                  and not any(k in t.name for k in TEST_CLIENT_THREADS))


class StateSampler(threading.Thread):
    """Checks every published state while a test runs: the validated store and the
    walker's own parameters are valid WalkParams (finite, in range) and equal to the
    expected store; sim time never goes back."""

    def __init__(self, app: TeachingApp, expected_params) -> None:
        super().__init__(daemon=True)
        self._app, self._expected = app, expected_params
        self.stop_event = threading.Event()
        self.problems: list[str] = []
        self.samples = 0

    def run(self) -> None:
        last, last_t = None, -math.inf
        while not self.stop_event.is_set():
            state = self._app.runner.state()
            if state is not last:
                last = state
                self.samples += 1
                for where, params in (("store", state.params),
                                      ("walker", state.snapshot.params)):
                    for f in param_fields():
                        try:
                            validate_value(f, getattr(params, f.name))
                        except Exception as err:  # noqa: BLE001 -- collected for the assert
                            self.problems.append(f"{where}: {err}")
                    if params != self._expected:
                        self.problems.append(f"{where} changed: {params}")
                if state.snapshot.t < last_t:
                    self.problems.append(f"sim time went back: {state.snapshot.t} < {last_t}")
                last_t = state.snapshot.t
            time.sleep(SAMPLE_PERIOD_S)


class Watcher(threading.Thread):
    """A well-behaved client that keeps reading; records when frames arrive."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.client = RawClient(port)
        self.stop_event = threading.Event()
        self.frame_times: list[float] = []
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            while not self.stop_event.is_set():
                self.frame_times.extend(f.arrival_s for f in self.client.frames(0.2))
        except BaseException as err:  # noqa: BLE001 -- reported by the test
            self.error = err

    def finish(self) -> None:
        self.stop_event.set()
        self.join(WAIT_S)
        self.client.close()


# ---------------------------------------------------------------------------- fuzz
NON_NUMBERS = [None, [], [1.0], [1.0, 2.0, 3.0], {}, {"value": 1.0}, True, False, b"\x00\xff",
               "nan", "1e999", "-inf", "1_000", "0x10", "", " 1 ", "1" + "0" * 400,
               "A" * OVERSIZED_CHARS]
NON_FINITE = [math.nan, math.inf, -math.inf]
# Finite numbers that are valid input once clamped: sent only to display controls.
EXTREME_NUMBERS = [1e308, -1e308, 5e-324, -0.0, 2**63 - 1, -(2**63), 2**64 - 1, 0]
NON_TEXTS = [None, 1.0, math.nan, [], {}, True, b"abc", "A" * OVERSIZED_CHARS]
BAD_CHOICES = ["square", "../../etc/passwd", "__import__('os').system('true')", "", "\x00",
               "{{7*7}}", "<script>alert(1)</script>", "1x (REAL TIME)"]
DISPLAY_LABELS = ("robot opacity", "impulse [N s]")


def hostile_updates(rng: random.Random, controls: dict[str, dict]) -> list[dict]:
    """FUZZ_MESSAGES client messages that must all be refused or be harmless."""
    uuids = {label: m["uuid"] for label, m in controls.items() if "value" in m}
    kinds = {label: type(controls[label]["value"]) for label in uuids}
    messages: list[dict] = []
    while len(messages) < FUZZ_MESSAGES:
        label = rng.choice(sorted(uuids))
        kind, uuid = kinds[label], uuids[label]
        roll = rng.random()
        if roll < 0.75:  # a hostile value for a real control
            if controls[label]["type"] == "GuiButtonMessage":
                value = rng.choice(NON_NUMBERS + NON_FINITE + [1.0, 0])  # never a bool
                if isinstance(value, bool):
                    value = None
            elif kind is float:
                pool = NON_NUMBERS + NON_FINITE
                if label in DISPLAY_LABELS:
                    pool = pool + EXTREME_NUMBERS
                value = rng.choice(pool)
            elif kind is bool:
                value = rng.choice(NON_NUMBERS + NON_FINITE + [1, 0, "true"])
                if isinstance(value, bool):
                    value = "false"
            else:  # dropdowns
                value = rng.choice(NON_TEXTS + BAD_CHOICES)
            messages.append({"type": "GuiUpdateMessage", "uuid": uuid,
                             "updates": {"value": value}})
        elif roll < 0.9:  # a well-formed frame with a hostile shape
            messages.append(rng.choice([
                {"type": "GuiUpdateMessage", "uuid": "0" * 32, "updates": {"value": 1.0}},
                {"type": "GuiUpdateMessage", "uuid": "x" * OVERSIZED_CHARS,
                 "updates": {"value": 1.0}},
                {"type": "GuiUpdateMessage", "uuid": [uuid], "updates": {"value": 1.0}},
                {"type": "GuiUpdateMessage", "uuid": None, "updates": {"value": 1.0}},
                {"type": "GuiUpdateMessage", "uuid": uuid, "updates": [1.0]},
                {"type": "GuiUpdateMessage", "uuid": uuid, "updates": None},
                {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {}},
                {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"update_cb": []}},
                {"type": "GuiUpdateMessage", "uuid": uuid,
                 "updates": {"value": 0.5, "min": -1e9}},
                {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"label": "pwned"}},
            ]))
        else:  # other client->server messages
            messages.append(rng.choice([
                {"type": "ShareUrlRequest"},
                {"type": "ShareUrlDisconnect"},
                {"type": "GuiFormSubmitMessage", "uuid": {"a": 1}},
                {"type": "GuiFormSubmitMessage", "uuid": uuid},
                {"type": "GuiFormDirtyMessage", "uuid": uuid},
                {"type": "CommandTriggerMessage", "uuid": uuid},
                {"type": "FileTransferStartUpload", "source_component_uuid": uuid,
                 "transfer_uuid": "t", "filename": "../../etc/passwd", "mime_type": "x",
                 "part_count": 10**9, "size_bytes": 10**18},
                {"type": "FileTransferPart", "source_component_uuid": uuid,
                 "transfer_uuid": "t", "part_index": 0, "content": b"\x00" * 1024},
            ]))
    return messages


# Frames viser cannot turn into a message: it closes that client's connection (and the
# websocket library logs it, which the app's ErrorLog counts as "connection").
UNDECODABLE_FRAMES: list[bytes | str] = [
    b"\xc1\xff\x00", b"\x83\xa4type", b"", b"\x05", "a text frame",
    b"\x81\xa4type\xa4Nope",  # {"type": "Nope"}: an unknown message type
    b"\x81\xa4uuid\xa1x",  # no type
    b"\x84\xa4type\xb0GuiUpdateMessage\xa4uuid\xa1x\xa7updates\x80\xa4evil\x01",  # extra key
    b"\x82\xa4type\xb0GuiUpdateMessage\xa4uuid\xa1x",  # a field missing
    b"\xdd\xff\xff\xff\xff",  # an array claiming 4 billion elements
]


def test_fuzz_every_control_while_walking(app):
    start_walking(app)
    expected = app.runner.state().params
    assert expected.distance == WALK_DISTANCE_M
    errors_before = error_counts(app)
    counters_before = dataclasses.replace(app.gate.counters)
    fuzzer = RawClient(app.port)
    watcher = Watcher(app.port)
    watcher.start()
    sampler = StateSampler(app, expected)
    sampler.start()
    rng = random.Random(SEED)
    messages = hostile_updates(rng, fuzzer.controls)
    baseline = sim_pace(app)
    wall0, sim0 = time.perf_counter(), app.runner.state().snapshot.t
    period_s = 1.0 / (FUZZ_PACE_FRACTION * UPDATES_PER_S)
    sent = 0
    with mock.patch("viser._viser.ViserTunnel") as tunnel:  # hermetic even if it leaked
        for message in messages:
            if time.perf_counter() - wall0 > FUZZ_MAX_S:
                break
            fuzzer.send(message)
            sent += 1
            if sent % FUZZ_DRAIN_EVERY == 0:
                fuzzer.frames(0.001)
            delay = wall0 + sent * period_s - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        wall1, sim1 = time.perf_counter(), app.runner.state().snapshot.t
        limited_before = app.gate.counters.rate_limited
        flood = hostile_updates(random.Random(SEED + 1), fuzzer.controls)
        for i in range(FLOOD_MESSAGES):
            fuzzer.send(flood[i % len(flood)])
            if i % FUZZ_DRAIN_EVERY == 0:
                fuzzer.frames(0.001)
        time.sleep(1.0)  # the window of the flood's pace: its messages are processed
        wall2, sim2 = time.perf_counter(), app.runner.state().snapshot.t
        # Frames that cannot be decoded, each from a throwaway connection.
        for frame in UNDECODABLE_FRAMES:
            kamikaze = RawClient(app.port, send_camera=False)
            kamikaze.send_raw(frame)
            with pytest.raises(Exception):  # noqa: B017 -- any closed-connection error
                while True:
                    kamikaze.ws.recv(timeout=RUNAWAY_S)
        wait_event(lambda: app.errors.total("connection") - errors_before["connection"]
                   >= len(UNDECODABLE_FRAMES), "the undecodable frames logged")
        assert not tunnel.called, "a share tunnel was started"
    sampler.stop_event.set()
    sampler.join(WAIT_S)
    fuzzer.frames(0.2)  # the fuzzing client is still connected and served
    watcher_frames = [t for t in watcher.frame_times if t > wall2 - 1.0]
    watcher.finish()
    state = app.runner.state()
    errors_after = error_counts(app)

    assert sent == FUZZ_MESSAGES, f"only {sent} messages in {FUZZ_MAX_S} s"
    assert limited_before == counters_before.rate_limited  # none limited while paced
    assert sampler.samples > MIN_STATE_SAMPLES and sampler.problems == [], sampler.problems[:5]
    assert errors_after["callback"] == errors_before["callback"], app.errors.latest("callback")
    assert errors_after["event_loop"] == errors_before["event_loop"], \
        app.errors.latest("event_loop")
    assert errors_after["connection"] - errors_before["connection"] == len(UNDECODABLE_FRAMES)
    assert watcher.error is None and watcher_frames, "the watching client was dropped"
    assert state.running and not state.snapshot.fell and state.params == expected
    sim_fraction = (sim1 - sim0) / (wall1 - wall0)
    flood_fraction = (sim2 - sim1) / (wall2 - wall1)
    print(f"fuzz: baseline sim/wall {baseline:.3f}; {sent} paced messages in "
          f"{wall1 - wall0:.1f} s, sim/wall {sim_fraction:.3f}; flood of {FLOOD_MESSAGES} in "
          f"{wall2 - wall1:.1f} s, sim/wall {flood_fraction:.3f}, rate-limited "
          f"{app.gate.counters.rate_limited - limited_before}")
    assert sim_fraction > MIN_PACE_FUZZ * baseline, f"paced: {sim_fraction:.2f} x wall"
    assert flood_fraction > MIN_PACE_FLOOD * baseline, f"flood: {flood_fraction:.2f} x wall"
    assert app.gate.counters.rate_limited - limited_before > FLOOD_MESSAGES / 2
    # Display controls: clamped or rejected, never outside their range.
    assert ROBOT_OPACITY_MIN <= app.controls.values.robot_opacity <= 1.0
    assert 0.0 <= app.controls.values.push_impulse_ns <= PUSH_MAX_NS
    counters = app.gate.counters
    assert counters.bad_value > counters_before.bad_value
    assert counters.malformed > counters_before.malformed
    assert counters.share_refused > counters_before.share_refused
    # The controls still work for a legitimate change after all that.
    label = next(lbl for lbl in fuzzer.controls if lbl.startswith("w chest"))
    fuzzer.set_value(label, 2.5)
    wait_sim(app, lambda s: s.params.w_chest == 2.5, "a legitimate change")
    fuzzer.close()
    app.runner.submit(Pause())


# ---------------------------------------------------------------------------- churn
def _churn(port: int, rounds: int, rng_seed: int, failures: list[str],
           start_delay_s: float) -> None:
    rng = random.Random(rng_seed)
    time.sleep(start_delay_s)
    for _ in range(rounds):
        try:
            client = RawClient(port, timeout_s=RUNAWAY_S)
            client.frames(rng.uniform(*CHURN_STAY_S))
            if rng_seed % 2:
                client.cut()
            else:
                client.close()
        except Exception as err:  # noqa: BLE001 -- collected for the assert
            failures.append(f"client {rng_seed}: {err!r}")


def churn_round(port: int, rounds: int, seed: int) -> list[str]:
    failures: list[str] = []
    threads = [threading.Thread(target=_churn, args=(port, rounds, seed * 100 + i, failures,
                                                     i * CHURN_STAGGER_S))
               for i in range(CHURN_CLIENTS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(RUNAWAY_S)
    return failures


def test_thirty_clients_come_and_go_while_walking(app):
    start_walking(app)
    baseline_clients = len(app.server.get_clients())
    assert churn_round(app.port, 1, seed=0) == []  # warm-up: viser's pool starts its workers
    wait_event(lambda: len(app.server.get_clients()) == baseline_clients, "warm-up exits")
    baseline_threads = non_pool_threads()
    baseline_gate = set(app.gate._connections)
    errors_before = error_counts(app)
    start_walking(app)
    baseline = sim_pace(app)
    wall0, sim0 = time.perf_counter(), app.runner.state().snapshot.t
    failures = churn_round(app.port, CHURN_ROUNDS, seed=1)
    wall1, sim1 = time.perf_counter(), app.runner.state().snapshot.t
    assert failures == []
    wait_event(lambda: len(app.server.get_clients()) == baseline_clients,
               f"{baseline_clients} clients again (now {len(app.server.get_clients())})")
    wait_event(lambda: non_pool_threads() == baseline_threads,
               f"the threads of before: {baseline_threads} (now {non_pool_threads()})")
    pool = [t for t in threading.enumerate() if t.name.startswith(POOL_THREAD_PREFIX)]
    assert len(pool) <= POOL_MAX_WORKERS
    assert error_counts(app) == errors_before, app.errors.latest()[-5:]
    assert set(app.gate._connections) == baseline_gate  # nothing kept per client
    assert set(app.gate._roles) <= baseline_gate
    state = app.runner.state()
    assert state.running and not state.snapshot.fell
    ratio = (sim1 - sim0) / (wall1 - wall0)
    print(f"churn: baseline sim/wall {baseline:.3f}; {CHURN_CLIENTS} clients x {CHURN_ROUNDS} "
          f"rounds in {wall1 - wall0:.1f} s, sim/wall {ratio:.3f}")
    # The pace during the churn is a speed figure, not asserted here: with other work on
    # the machine (the suite's other worker) the two windows see different loads.
    # benchmarks/app_bench.py measures the app's pace with many clients.
    app.runner.submit(Pause())


# ---------------------------------------------------------------------------- teacher
@pytest.fixture
def teacher_app():
    """A second app, in teacher mode, for the one test that needs it (not kept: its
    renderer would share this process with the tests after it)."""
    the_app = make_app(teacher=True, teacher_token="s3cret-token")
    yield the_app
    the_app.stop()


def test_teacher_mode_only_the_teacher_controls(teacher_app):
    app = teacher_app
    assert app.teacher_url.endswith(f"?websocket=ws://127.0.0.1:{app.port}/?token=s3cret-token")
    teacher = RawClient(app.port)  # first to connect: holds the seat
    wait_event(lambda: len(app.server.get_clients()) == 1, "the teacher")
    student = RawClient(app.port)
    wait_event(lambda: len(app.server.get_clients()) == 2, "the student")
    label = next(lbl for lbl in teacher.controls if lbl.startswith("w chest"))
    uuid = teacher.uuid(label)
    before = app.runner.state().params.w_chest

    # The student's change is refused: not applied, not echoed, re-synced, told why. Its
    # own download is not.
    student.set_value(label, 7.0)
    student.click("Walk")
    student.click("Download this run")

    def disabled(messages: list[dict]) -> set[str]:
        return {m["uuid"] for m in messages if m["type"] == "GuiUpdateMessage"
                and m["updates"].get("disabled") is True}

    def resynced_and_told(messages: list[dict]) -> bool:
        return (any(m["type"] == "GuiUpdateMessage" and m["uuid"] == uuid
                    and "value" in m["updates"] for m in messages)
                and uuid in disabled(student.replay + messages)
                and any(m["type"] == "NotificationShowMessage"
                        and m["props"]["title"] == "Download" for m in messages)
                and any(m["type"] == "NotificationShowMessage" for m in messages)
                and any("You are watching" in m["props"]["_markdown"]
                        for m in student.replay + messages
                        if m["type"] == "GuiMarkdownMessage")
                and app.gate.counters.refused_watcher >= 2)

    messages = read_until(student, resynced_and_told, "re-sync, toast and banner")
    assert app.runner.state().params.w_chest == before and not app.runner.state().running
    assert app.controls.handle("w_chest").value == before
    resync = [m["updates"]["value"] for m in messages
              if m["type"] == "GuiUpdateMessage" and m["uuid"] == uuid and "value" in m["updates"]]
    assert resync == [before]
    # The watcher's page shows every control disabled but the two that act for it alone.
    off = disabled(student.replay + messages)
    assert student.uuid("Walk") in off and student.uuid("Reset") in off
    assert {student.uuid("Download this run"), student.uuid("Frame the robot")}.isdisjoint(off)
    toasts = [m for m in messages if m["type"] == "NotificationShowMessage"]
    assert any("only the teacher" in m["props"]["body"] for m in toasts)
    assert app.gate.counters.refused_watcher == 2
    teachers = teacher.read(0.3)
    echoed = [m for m in teachers if m["type"] == "GuiUpdateMessage" and m["uuid"] == uuid]
    assert echoed == []  # the refused value never reached the other clients
    assert not disabled(teacher.replay + teachers)  # the teacher's controls are live
    panel = [m for m in student.replay + messages if m["type"] == "GuiMarkdownMessage"]
    assert any("You are watching" in m["props"]["_markdown"] for m in panel)

    # The teacher's change applies.
    teacher.set_value(label, 3.0)
    wait_sim(app, lambda s: s.params.w_chest == 3.0, "the teacher's change")

    # Each page checks its own answers, a watcher too: its Exercises tab's controls are
    # its own (not refused, not the walk's), and the check judges the sliders' gait.
    panel = app.controls.exercises_panel
    wait_event(lambda: len(panel.pages) == 2, "both pages' exercise controls")
    page = panel.pages[max(panel.pages)]  # the student connected second

    def own(kind: str, name: str):  # in any message the student has had so far
        return lambda ms: any(m["type"] == kind and m.get("props", {}).get("label") == name
                              for m in student.replay + messages + ms)

    seen = messages + read_until(student, own("GuiButtonMessage", "Check"), "its own Check")
    uuids = {m["props"]["label"]: m["uuid"] for m in student.replay + seen
             if m["type"] in ("GuiDropdownMessage", "GuiButtonMessage")}
    refused, checks = app.gate.counters.refused_watcher, app.checks.checks_run
    dsp_timing = next(lbl for lbl in panel.exercises if "(dsp-timing)" in lbl)
    student.send({"type": "GuiUpdateMessage", "uuid": uuids["exercise"],
                  "updates": {"value": dsp_timing}})
    wait_event(lambda: "T_DSP at most 0.5 s" in page.statement.content, "the choice")
    student.send({"type": "GuiUpdateMessage", "uuid": uuids["Check"],
                  "updates": {"value": True}})
    wait_event(lambda: "FAIL" in page.result.content, "the student's verdict")
    assert app.checks.checks_run == checks + 1
    t_dsp = f"{PRESETS['classroom'].t_dsp:g} s"
    assert f"| ✗ | T_DSP | {t_dsp} | <= 0.5 s |" in page.result.content, page.result.content
    assert app.gate.counters.refused_watcher == refused
    assert app.runner.state().params.w_chest == 3.0  # the shared walk is the teacher's

    # A client presenting the token controls too; a wrong token does not.
    with_token = RawClient(app.port, path="/?token=s3cret-token")
    wrong = RawClient(app.port, path="/?token=guess")
    refused = app.gate.counters.refused_watcher
    wrong.set_value(label, 9.0)
    with_token.set_value(label, 4.0)
    wait_sim(app, lambda s: s.params.w_chest == 4.0, "the token holder")
    wait_event(lambda: app.gate.counters.refused_watcher == refused + 1, "the wrong token")
    assert app.runner.state().params.w_chest == 4.0

    # The seat frees when the teacher leaves and goes to the next client to connect,
    # not to a watcher already there.
    teacher.close()
    wait_event(lambda: len(app.server.get_clients()) == 3, "the teacher to leave")
    student.set_value(label, 8.0)
    wait_event(lambda: app.gate.counters.refused_watcher == refused + 2, "the student refused")
    assert app.runner.state().params.w_chest == 4.0
    newcomer = RawClient(app.port)
    newcomer.set_value(label, 5.0)
    wait_sim(app, lambda s: s.params.w_chest == 5.0, "the new seat holder")
    for c in (student, with_token, wrong, newcomer):
        c.close()
    assert app.errors.total() == 0, app.errors.latest()


# ---------------------------------------------------------------------------- deployment
def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp) of sockets listening on `port`."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        path = pathlib.Path(table)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, state = fields[1], fields[3]
            host_hex, port_hex = address.rsplit(":", 1)
            if int(port_hex, 16) == port and state == "0A":  # LISTEN
                found.add(host_hex)
    return found


LOOPBACK_HEX = "0100007F"  # 127.0.0.1 in /proc/net/tcp's byte order
ANY_HEX = "00000000"


def test_default_bind_is_loopback_only(app):
    assert app.host == "127.0.0.1"
    assert listening_addresses(app.port) == {LOOPBACK_HEX}


def test_lan_needs_the_flag_and_warns():
    port = free_port()
    refused = subprocess.run([sys.executable, "-m", "app", "--host", "0.0.0.0", "--port",
                              str(port)], cwd=REPO, capture_output=True, text=True,
                             timeout=RUNAWAY_S, check=False)
    assert refused.returncode == 2 and "--lan" in refused.stderr
    assert listening_addresses(port) == set()
    process = subprocess.Popen([sys.executable, "-m", "app", "--lan", "--port", str(port)],
                               cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:
        wait_event(lambda: listening_addresses(port) or process.poll() is not None,
                   "the --lan app to listen")
        assert listening_addresses(port) == {ANY_HEX}
    finally:
        process.terminate()
        _, stderr = process.communicate(timeout=RUNAWAY_S)
    assert "WARNING: listening on 0.0.0.0" in stderr


def test_share_requests_are_refused(app):
    client = RawClient(app.port)
    before = app.gate.counters.share_refused
    with mock.patch("viser._viser.ViserTunnel") as tunnel:
        client.send({"type": "ShareUrlRequest"})
        # Refused on the event loop by the gate's handler, in viser's place.
        wait_event(lambda: app.gate.counters.share_refused == before + 1, "the refusal")
    assert not tunnel.called and app.server._share_tunnel is None
    assert not [m for m in client.read(0.3) if m["type"] == "ShareUrlUpdated"]
    themes = [m for m in client.replay if m["type"] == "ThemeConfigurationMessage"]
    assert themes[-1]["show_share_button"] is False
    client.close()


# GUI element messages that take no free text, code, path or file from the client.
CLOSED_INPUTS = {"GuiSliderMessage", "GuiNumberMessage", "GuiDropdownMessage",
                 "GuiCheckboxMessage", "GuiButtonMessage"}
# Display only: tabs switch in the browser, uPlot charts are drawn from the server's data,
# and so is the Plots tab's stability map image (viser keeps no input state for an image;
# tests/test_sweep.py checks that the gate drops an update sent to it).
DISPLAY_ONLY = {"GuiMarkdownMessage", "GuiFolderMessage", "GuiTabGroupMessage",
                "GuiUplotMessage", "GuiImageMessage"}


def test_no_control_takes_free_text_paths_or_files(app):
    client = RawClient(app.port)
    gui = {m["type"] for m in client.replay
           if m["type"].startswith("Gui") and m["type"].endswith("Message")
           and "uuid" in m and ("props" in m)}
    assert gui <= CLOSED_INPUTS | DISPLAY_ONLY, gui - CLOSED_INPUTS - DISPLAY_ONLY
    # Every dropdown's choices are fixed, and a value outside them never lands.
    dropdown = next(m for m in client.replay if m["type"] == "GuiDropdownMessage"
                    and m["props"]["label"] == "cone")
    client.set_value("cone", "../../etc/passwd")
    wait_event(lambda: any("rejected: cone" in n.text for n in app.notices.latest(50)),
               "the cone refused")
    assert app.runner.state().params.cone in dropdown["props"]["options"]
    client.close()


def test_oversized_and_mistyped_values_never_reach_viser_state(app):
    """The gate drops them before viser casts them (bool("false") would be True)."""
    client = RawClient(app.port)
    checkbox = next(lbl for lbl in client.controls if lbl.startswith("torque limits"))
    before = app.controls.handle("torque_limits").value
    bad_values = app.gate.counters.bad_value
    client.set_value(checkbox, "false")
    client.set_value("cone", "x" * OVERSIZED_CHARS)
    client.set_value(next(lbl for lbl in client.controls if lbl.startswith("mu")), "0.5")
    wait_event(lambda: app.gate.counters.bad_value >= bad_values + 3, "all three refused")
    assert app.controls.handle("torque_limits").value == before
    assert app.controls.handle("cone").value in ("inner", "outer")
    texts = [n.text for n in app.notices.latest(50)]
    assert any("is not true or false" in t for t in texts)
    assert any("200000-character text" in t for t in texts)
    assert any("'0.5' is not a number" in t for t in texts)
    client.close()


@pytest.mark.parametrize("when", ["loading", "ready"])
def test_ctrl_c_twice_stops_the_app_cleanly(when):
    """Ctrl+C stops the app and its sim process, while it loads or once it is ready; a
    second one during the shutdown does not turn it into a traceback."""
    import signal

    port = free_port()
    process = subprocess.Popen([sys.executable, "-m", "app", "--port", str(port)], cwd=REPO,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_event(lambda: listening_addresses(port) or process.poll() is not None,
                   "the app to listen")
        if when == "ready":
            assert process.stdout is not None
            while "ready" not in process.stdout.readline():
                assert process.poll() is None, "the app exited before it was ready"
        process.send_signal(signal.SIGINT)
        time.sleep(0.05)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=RUNAWAY_S)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr
    assert "stopping" in stdout and "Traceback" not in stderr
    wait_event(lambda: listening_addresses(port) == set(), "the port to be free")


def descendants(pid: int) -> set[int]:
    """The processes below `pid` (its children, theirs, ...), from /proc."""
    found: set[int] = set()
    todo = [pid]
    while todo:
        for task in pathlib.Path(f"/proc/{todo.pop()}/task").glob("*"):
            try:
                children = {int(c) for c in (task / "children").read_text().split()}
            except OSError:  # the task ended meanwhile
                continue
            todo += sorted(children - found)
            found |= children
    return found


def running(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        stat = pathlib.Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_sigterm_while_loading_stops_the_sim_process_too():
    """terminate() of `python -m app` while the walker is being built stops the app as
    Ctrl+C does, and its sim process with it (killed outright, the app would leave the sim
    process building a walker for tens of seconds)."""
    port = free_port()
    process = subprocess.Popen([sys.executable, "-m", "app", "--port", str(port)], cwd=REPO,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout is not None
        while "loading the robot" not in process.stdout.readline():
            assert process.poll() is None, "the app exited before it loaded"
        wait_event(lambda: descendants(process.pid), "the sim process to start")
        below = descendants(process.pid)
        process.terminate()
        stdout, stderr = process.communicate(timeout=RUNAWAY_S)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr
    assert "stopping" in stdout and "Traceback" not in stderr
    wait_event(lambda: not any(running(pid) for pid in below), "the sim process to end")


# ---------------------------------------------------------------------------- write-back
# The clamp's write-back under load (issue 20): a burst of WRITEBACK_BURST hostile
# messages at WRITEBACK_BURST_RATE per s while a CPU hog keeps the other core busy, then
# one out-of-range value for every number control; every client must show the clamped
# value within WRITEBACK_MAX_S of the bad one. The clients run in a process of their own,
# as browsers would: decoding the scene's stream in the app's process would delay both.
WRITEBACK_BURST = 3000
WRITEBACK_BURST_RATE = 300.0
WRITEBACK_MAX_S = 1.0
NUMBER_CONTROLS = ("GuiSliderMessage", "GuiNumberMessage")
DUE_MARKER = "/writeback_due"  # a scene node the test adds once WRITEBACK_MAX_S has passed


def out_of_range(props: dict, index: int) -> float:
    """A finite value outside the control's range (above it, or below every other time)."""
    span = props["max"] - props["min"]
    return props["max"] + 10 * span + 1.0 if index % 2 == 0 else props["min"] - 10 * span - 1.0


class ValueTracker(threading.Thread):
    """A client that keeps reading and follows the number controls' values as its page
    would show them: (arrival time, value) for each change, by uuid."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.client = RawClient(port)
        self.numbers = {m["uuid"]: m for m in self.client.replay if m["type"] in NUMBER_CONTROLS}
        self.history: dict[str, list[tuple[float, float]]] = {
            uuid: [(-math.inf, m["value"])] for uuid, m in self.numbers.items()}
        self.stop_event = threading.Event()
        self.error: str | None = None
        self.last_frame_s = -math.inf  # arrival of the latest frame

    def run(self) -> None:
        needles = [uuid.encode() for uuid in self.history]
        try:
            while not self.stop_event.is_set():
                for arrival_s, payload in self.client.payloads(0.05):
                    self.last_frame_s = arrival_s
                    if not any(needle in payload for needle in needles):
                        continue  # the scene's stream: decoding it would slow this client
                    for m in decode_payload(payload):
                        if (m["type"] == "GuiUpdateMessage" and m["uuid"] in self.history
                                and "value" in m["updates"]):
                            self.history[m["uuid"]].append((arrival_s, m["updates"]["value"]))
        except BaseException as err:  # noqa: BLE001 -- reported by the test
            self.error = repr(err)

    def finish(self) -> None:
        self.stop_event.set()
        self.join(WAIT_S)
        self.client.close()


def in_range_since(history: list[tuple[float, float]], props: dict, after_s: float) -> float:
    """When a control last came back in range after `after_s` (inf: it did not)."""
    since = math.inf
    for t, value in history:
        if t < after_s:
            continue
        if not props["min"] <= value <= props["max"]:
            since = math.inf
        elif since == math.inf:
            since = t
    return since


def follow_until_due(tracker: ValueTracker, last_bad_s: float) -> None:
    """Let `tracker` read until a frame has come WRITEBACK_MAX_S after the last bad value
    (the test sends every client DUE_MARKER then, if the scene's stream has not come
    before): all that was due by then is read."""
    due_s = last_bad_s + WRITEBACK_MAX_S
    while tracker.last_frame_s <= due_s and tracker.error is None:
        time.sleep(POLL_S)
    tracker.finish()


def send_bad_values(port: int, tell: list, results: Any) -> None:
    """A client process: a fuzzer's burst, then from another client one out-of-range
    value for every number control; when the last was sent goes on each queue of `tell`,
    and what the sending client saw, and when, on `results`."""
    sender = ValueTracker(port)
    sender.start()
    fuzzer = RawClient(port)
    flood = hostile_updates(random.Random(SEED + 2), fuzzer.controls)
    start = time.perf_counter()
    for i in range(WRITEBACK_BURST):
        fuzzer.send(flood[i % len(flood)])
        if i % FUZZ_DRAIN_EVERY == 0:
            fuzzer.frames(0.001)
        delay = start + (i + 1) / WRITEBACK_BURST_RATE - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    fuzzer.close()  # its stream would cost this process as much as a client's
    sent_at = {}
    for index, (uuid, m) in enumerate(sender.numbers.items()):
        sender.client.send({"type": "GuiUpdateMessage", "uuid": uuid,
                            "updates": {"value": out_of_range(m["props"], index)}})
        sent_at[uuid] = time.perf_counter()
    last_bad = max(sent_at.values())
    for queue in tell:
        queue.put(last_bad)
    follow_until_due(sender, last_bad)
    results.put({"numbers": sender.numbers, "sent_at": sent_at, "last_bad": last_bad,
                 "history": sender.history, "error": sender.error})


def watch_values(port: int, bad_sent: Any, results: Any) -> None:
    """A client process: a page that only watches; what it saw, and when, on `results`."""
    watcher = ValueTracker(port)
    watcher.start()
    follow_until_due(watcher, bad_sent.get(timeout=RUNAWAY_S))
    results.put({"history": watcher.history, "error": watcher.error})


def connect_late(port: int, bad_sent: Any, results: Any) -> None:
    """A client process: connect WRITEBACK_MAX_S after the last bad value; the number
    controls' values it was sent, and when it connected, on `results`."""
    last_bad = bad_sent.get(timeout=RUNAWAY_S)
    time.sleep(max(0.0, last_bad + WRITEBACK_MAX_S - time.perf_counter()))
    connecting = time.perf_counter()
    fresh = RawClient(port)
    results.put({"connecting": connecting, "connected": time.perf_counter(),
                 "values": {m["uuid"]: m["value"] for m in fresh.replay
                            if m["type"] in NUMBER_CONTROLS}})
    fresh.close()


def test_clamped_values_reach_every_client_within_a_second_under_load(app):
    """WRITEBACK_MAX_S after its bad value, every number control is back in range on the
    server (what a client connecting then is sent), and the sender and a watching client
    show it, while a CPU hog keeps the other core busy."""
    start_walking(app)
    context = multiprocessing.get_context("spawn")
    to_watcher, to_late_comer, to_test = context.Queue(), context.Queue(), context.Queue()
    results = {name: context.Queue() for name in ("sender", "watcher", "late comer")}
    processes = [  # one process per client, as browsers would be
        context.Process(target=target, args=args, name=f"writeback-{name}", daemon=True)
        for name, target, args in (
            ("watcher", watch_values, (app.port, to_watcher, results["watcher"])),
            ("late comer", connect_late, (app.port, to_late_comer, results["late comer"])),
            ("sender", send_bad_values, (app.port, [to_watcher, to_late_comer, to_test],
                                         results["sender"])))]
    numbers_here = [c.handle for c in app.controls.controls.values() if hasattr(c.handle, "max")]
    with cpu_hogs():
        for process in processes:
            process.start()
        # What the server holds WRITEBACK_MAX_S after the last bad value: what any client
        # connecting then is sent (the late comer's replay shows the same, a moment later).
        last_bad = to_test.get(timeout=RUNAWAY_S)
        time.sleep(max(0.0, last_bad + WRITEBACK_MAX_S - time.perf_counter()))
        out_on_server = sorted(h.label for h in numbers_here if not h.min <= h.value <= h.max)
        # A message every client is sent after the moment: its arrival says all that was
        # due by then has been read. The scene's stream cannot be that message: the bad
        # value on the rewind timeline shows a moment, which pauses the walk, and the
        # stream stops with it (on a fast machine before the moment).
        marker = app.server.scene.add_frame(DUE_MARKER, show_axes=False)
        seen = {name: queue.get(timeout=RUNAWAY_S)  # a runaway guard only
                for name, queue in results.items()}
        load = os.getloadavg()[0]
    for process in processes:
        process.join(WAIT_S)
    sender, late_comer = seen["sender"], seen["late comer"]
    numbers, sent_at = sender["numbers"], sender["sent_at"]
    assert len(numbers) > 20
    assert sender["error"] is None and seen["watcher"]["error"] is None
    out_fresh = sorted(numbers[u]["props"]["label"] for u, v in late_comer["values"].items()
                       if not numbers[u]["props"]["min"] <= v <= numbers[u]["props"]["max"])
    histories = {"sender": sender["history"], "watcher": seen["watcher"]["history"]}
    latencies = {f"{who}: {numbers[u]['props']['label']}":
                 in_range_since(history[u], numbers[u]["props"], t) - t
                 for who, history in histories.items() for u, t in sent_at.items()}
    late = sorted(label for label, s in latencies.items() if not s <= WRITEBACK_MAX_S)
    values = sorted(latencies.values())
    worst = {who: max(v for k, v in latencies.items() if k.startswith(who))
             for who in histories}
    print(f"write-back under load: {len(numbers)} controls x 2 clients, worst "
          f"{values[-1]:.3f} s ({', '.join(f'{k} {v:.3f}' for k, v in worst.items())}), "
          f"median {values[len(values) // 2]:.3f} s, {len(late)} later "
          f"than {WRITEBACK_MAX_S:g} s; a client connecting "
          f"{late_comer['connecting'] - sender['last_bad']:.2f} s after the last bad value (in "
          f"{late_comer['connected'] - late_comer['connecting']:.2f} s) saw {len(out_fresh)} "
          f"out of range, the server {len(out_on_server)}; load {load:.1f}")
    assert out_on_server == [], out_on_server
    assert out_fresh == [], out_fresh
    assert late == [], {label: round(latencies[label], 3) for label in late}
    marker.remove()
    app.runner.submit(Pause())

"""'Download this run': the files are walking.report's (the CLI's) of a copy of the app's
walker, its log stays bounded, and the button sends one zip (one at a time)."""

from __future__ import annotations

import csv
import io
import json
import math
import pickle
import threading
import zipfile
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from app.export import (
    APP_LOG_KEEP_TICKS,
    APP_LOG_MAX_TICKS,
    JOINTS_CSV,
    METRICS_JSON,
    TRAJECTORY_CSV,
    build_run_export,
)
from app.protocol import Pause, Reset, SetSpeed, Speed, Walk
from tests.app_helpers import (
    APP_TEST_TIMEOUT_S,
    RUNAWAY_S,
    wait_event,
    wait_processed,
    wait_sim,
)
from tests.test_replay import decode_replay, frames_of
from view import REPLAY_FILE
from view.replay import FRAME_RATE_HZ, frame_rows
from walking.presets import PRESETS

MEMBERS = {TRAJECTORY_CSV, JOINTS_CSV, METRICS_JSON, REPLAY_FILE}
WALK_S = 2.5  # sim time walked before the download [s] (past the first landing)
FROZEN_TICKS = 50


@pytest.fixture(scope="module")
def walked():
    """A walker after WALK_S of the classroom walk (its first step landed)."""
    from walking.walker import Walker

    walker = Walker(PRESETS["classroom"])
    walker.run(WALK_S)
    return walker


def test_the_tail_of_a_log_keeps_its_last_rows(walked):
    full = walked.log.arrays()
    kept = walked.log.tail(300, capacity=APP_LOG_MAX_TICKS)
    assert len(kept) == 300 and kept.capacity == APP_LOG_MAX_TICKS
    for name, values in kept.arrays().items():
        np.testing.assert_array_equal(values, full[name][-300:], err_msg=name)
    assert APP_LOG_KEEP_TICKS < APP_LOG_MAX_TICKS


@pytest.mark.slow
def test_a_frozen_log_stays_as_it_was_while_the_walk_goes_on():
    """The export reads the log in a thread while the sim loop appends to it, grows it
    and trims it."""
    from walking.recorder import INITIAL_ROWS
    from walking.walker import Walker

    walker = Walker(PRESETS["classroom"])
    for _ in range(FROZEN_TICKS):
        walker.tick()
    frozen = walker.log.frozen()
    before = {name: values.copy() for name, values in frozen.arrays().items()}
    for _ in range(INITIAL_ROWS):  # the buffer grows past its first INITIAL_ROWS rows
        walker.tick()
    walker.log = walker.log.tail(FROZEN_TICKS, 2 * FROZEN_TICKS)  # a trim
    for _ in range(FROZEN_TICKS):
        walker.tick()
    assert len(walker.log) == 2 * FROZEN_TICKS
    for name, values in frozen.arrays().items():
        np.testing.assert_array_equal(values, before[name], err_msg=name)
    assert len(frozen) == len(before["t"]) == FROZEN_TICKS


@pytest.mark.slow
def test_run_export_is_what_the_cli_writes(walked, tmp_path):
    from walking import report

    export = pickle.loads(pickle.dumps(build_run_export(walked.record())))
    report.write_csv(walked.log, tmp_path / TRAJECTORY_CSV)
    report.write_joints_csv(walked.log, walked.robot.joint_names, tmp_path / JOINTS_CSV)
    for name in (TRAJECTORY_CSV, JOINTS_CSV):
        assert export.files[name] == (tmp_path / name).read_bytes(), name
    metrics = json.loads(export.files[METRICS_JSON])
    expected = json.loads(json.dumps(report._json_safe(
        report.compute_metrics(walked.record(), math.nan, None))))
    window = metrics.pop("app_window")
    assert metrics == expected
    t = walked.log.arrays()["t"]
    assert (window["log_start_s"], window["log_end_s"], window["log_ticks"]) \
        == (t[0], t[-1], len(t))
    assert metrics["wall_time_s"] is None and metrics["real_time_factor"] is None
    assert export.steps_done_before == 0 and export.window_s == (t[0], t[-1])


def test_a_trimmed_log_knows_the_steps_before_it(walked):
    """The sim loop keeps only the log's last rows: the export still numbers the
    footprints right (swings done before its first row)."""
    full = walked.log.arrays()
    phases = full["phase"]
    ended = (phases[1:] != phases[:-1]) & np.char.startswith(phases[:-1], "ssp")
    assert ended.sum() >= 1, "the walk should have landed a step by now"
    first_landing = int(np.flatnonzero(ended)[0]) + 1
    keep = len(phases) - first_landing - 10  # from just after the first landing
    with mock.patch.object(walked, "log", walked.log.tail(keep)):
        export = build_run_export(walked.record())
    assert export.ticks == keep
    assert export.steps_done_before == 1


class FakeClient:
    """What the handler uses of a viser ClientHandle: notifications and the download."""

    def __init__(self) -> None:
        self.notices: list[tuple[str, dict]] = []
        self.files: list[tuple[str, bytes]] = []
        self.sent = threading.Event()

    def add_notification(self, title: str, body: str, **options) -> mock.Mock:
        self.notices.append((body, options))
        return mock.Mock()

    def send_file_download(self, name: str, content: bytes, **_options) -> None:
        self.files.append((name, content))
        self.sent.set()


@pytest.mark.slow
@pytest.mark.timeout(APP_TEST_TIMEOUT_S)  # a runaway guard only
def test_the_download_button_sends_one_zip_of_the_walk(app, tmp_path: Path):
    nothing = FakeClient()
    app.downloads.request(nothing)
    wait_event(lambda: any("Nothing to download" in b for b, _ in nothing.notices),
               "the 'nothing yet' notice")
    wait_event(lambda: not app.downloads.busy, "the first request to end")

    app.runner.submit(SetSpeed(Speed.AS_FAST_AS_POSSIBLE))
    app.runner.submit(Walk())
    wait_sim(app, lambda s: s.snapshot.t >= WALK_S, "the walk")
    wait_processed(app, app.runner.submit(Pause()), "the pause")
    first, second = FakeClient(), FakeClient()
    app.downloads.request(first)
    app.downloads.request(second)  # while the first is being packed
    assert any("being packed already" in body for body, _ in second.notices)
    assert first.sent.wait(RUNAWAY_S), first.notices  # a runaway guard only
    assert not second.files
    (name, content), = first.files
    assert name.endswith(".zip")
    with zipfile.ZipFile(io.BytesIO(content)) as archive:
        assert set(archive.namelist()) == MEMBERS
        trajectory = archive.read(TRAJECTORY_CSV).decode()
        metrics = json.loads(archive.read(METRICS_JSON))
        html = archive.read(REPLAY_FILE).decode()
    from walking.report import CSV_COLUMNS

    table = list(csv.reader(io.StringIO(trajectory)))
    assert table[0] == CSV_COLUMNS
    t = np.array([float(row[0]) for row in table[1:]])
    window = metrics["app_window"]
    assert len(t) == window["log_ticks"] and np.all(np.diff(t) > 0)
    assert t[0] == pytest.approx(window["log_start_s"]) and t[-1] >= WALK_S
    assert metrics["parameters"] == PRESETS["classroom"].to_dict()
    frames = frames_of(decode_replay(html))
    assert len(frames) == len(frame_rows(t, FRAME_RATE_HZ))
    assert app.downloads.sent == 1

    wait_processed(app, app.runner.submit(Reset()), "the reset")

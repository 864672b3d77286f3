"""replay.html: the CLI writes it (or skips it, or warns), and the page holds the walk:
one frame per 1 / FRAME_RATE_HZ of sim time, the robot posed as DART had it, the CoM
where the log says."""

from __future__ import annotations

import base64
import csv
import math
import re
import subprocess
import sys
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zstandard

from tests.conftest import RUNAWAY_S
from view import REPLAY_FILE
from view.meshes import RobotMeshes
from view.replay import (
    END_HOLD_S,
    FRAME_RATE_HZ,
    ReplaySource,
    frame_rows,
    frame_snapshots,
    replay_html,
)
from view.scene import POSE_TOLERANCE_M, POSE_TOLERANCE_QUAT
from walking.presets import PRESETS

REPO = Path(__file__).resolve().parents[1]
SHORT_WALK = ["--preset", "classroom", "--distance", "0.1", "--no-feasibility", "--no-plots"]
# viser skips a pose or position update within numpy's default allclose of the last one
# (relative 1e-5: 5 um at the CoM's height), and the scene skips link poses that moved
# less than its tolerance: what a frame shows is the log to within these.
COM_TOLERANCE_M = 1e-5
LINK_TOLERANCE_M = POSE_TOLERANCE_M + 1e-5
LINK_TOLERANCE_QUAT = POSE_TOLERANCE_QUAT + 1e-5
CSV_ROUNDING_M = 1e-6  # trajectory.csv's positions have 6 decimals


def decode_replay(html: str) -> dict:
    """The recording a replay page embeds (viser's serialized scene): durationSeconds
    and messages, a list of (time [s], message)."""
    found = re.search(r'window\.__VISER_EMBED_DATA__="([^"]*)"', html)
    assert found, "no embedded scene in the page"
    raw = base64.b64decode(found.group(1))
    size = int.from_bytes(raw[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[8:], max_output_size=size)
    length = int.from_bytes(inner[:8], "little")
    return msgpack.unpackb(inner[8:8 + length], raw=False, strict_map_key=False)


def frames_of(recording: dict) -> list[tuple[float, dict[str, dict]]]:
    """The scene at each frame: (time, node name -> its latest position, wxyz and text),
    with every message up to that time applied."""
    nodes: dict[str, dict] = {}
    frames = []
    messages = recording["messages"]
    for i, (t, message) in enumerate(messages):
        node = nodes.setdefault(message.get("name", ""), {})
        kind = message["type"]
        if kind == "SetPositionMessage":
            node["position"] = np.array(message["position"])
        elif kind == "SetOrientationMessage":
            node["wxyz"] = np.array(message["wxyz"])
        elif kind == "SceneNodeUpdateMessage" and "text" in message["updates"]:
            node["text"] = message["updates"]["text"]
        if i + 1 == len(messages) or messages[i + 1][0] > t:
            frames.append((t, {name: dict(state) for name, state in nodes.items()}))
    return frames


# ---------------------------------------------------------------------------- units
def test_frame_rows_one_per_frame_period():
    t = np.arange(5001) * 0.001  # 5 s of ticks
    rows = frame_rows(t, FRAME_RATE_HZ)
    assert len(rows) == math.floor(5.0 * FRAME_RATE_HZ) + 1
    np.testing.assert_allclose(t[rows], np.arange(len(rows)) / FRAME_RATE_HZ, atol=5e-4)
    assert len(frame_rows(np.zeros(0))) == 0


# ---------------------------------------------------------------------------- the walk
@pytest.mark.slow
def test_replay_shows_the_robot_as_dart_had_it():
    """A walk ticked by hand, DART's configuration kept before every tick (the state the
    tick logs): the page's link poses at every frame are the meshes posed at DART's
    configuration of that frame's tick."""
    from walking.walker import Walker

    walker = Walker(PRESETS["classroom"].replace(distance=0.1))
    states, steps_done = [], []
    limit_s = walker.planned_duration_s() + 3.0
    while not walker.finished and walker.time_s < limit_s:
        states.append(walker.sim.state()[0].copy())
        walker.tick()
        steps_done.append(sum(1 for s in walker.schedule[: walker.phase_index]
                              if s.phase.swing_side))
    assert walker.outcome == "walked"
    log = walker.log.arrays()
    assert len(states) == len(log["t"])
    truth = np.array(states)
    rows = frame_rows(log["t"])

    source = ReplaySource.from_walker(walker)
    snaps = list(frame_snapshots(source, rows))
    assert [s.next_footstep_index for s in snaps] == [steps_done[r] for r in rows]

    meshes = RobotMeshes()
    recording = decode_replay(replay_html(source, meshes))
    frames = frames_of(recording)
    assert len(frames) == len(rows) == math.floor(
        (log["t"][-1] - log["t"][0]) * FRAME_RATE_HZ + 1e-9) + 1
    assert recording["durationSeconds"] == pytest.approx((len(rows) - 1) / FRAME_RATE_HZ
                                                         + END_HOLD_S)
    names = [f"/robot/{mesh.name}" for mesh in meshes.meshes]
    for k, ((t_s, scene), row) in enumerate(zip(frames, rows, strict=True)):
        assert t_s == pytest.approx(k / FRAME_RATE_HZ)
        poses = meshes.poses(truth[row])
        for i, name in enumerate(names):
            np.testing.assert_allclose(scene[name]["position"], poses.positions_world_m[i],
                                       atol=LINK_TOLERANCE_M, err_msg=name)
            wxyz = scene[name]["wxyz"] * np.sign(scene[name]["wxyz"] @ poses.wxyz[i])
            np.testing.assert_allclose(wxyz, poses.wxyz[i], atol=LINK_TOLERANCE_QUAT,
                                       err_msg=name)
        np.testing.assert_allclose(scene["/com/actual"]["position"], log["com"][row],
                                   atol=COM_TOLERANCE_M)
        assert scene["/replay/clock"]["text"].startswith(f"t = {log['t'][row]:.2f} s")
    assert frames[-1][1]["/replay/clock"]["text"].endswith("walked: standing at the end")


def test_a_replay_drawn_while_the_walk_goes_is_the_one_drawn_at_the_end():
    """The CLI's recorder (cli.helpers) draws a replay phase by phase as the walk
    goes: the page is the one drawn from the whole log at the end, byte for byte, and
    frames were drawn before the walk ended."""
    from view.replay import ReplayRecorder
    from walking.recorder import Recorder
    from walking.walker import Walker

    walker = Walker(PRESETS["classroom"].replace(distance=0.1))
    meshes = RobotMeshes()
    footsteps = tuple(walker.footsteps)
    recorder = ReplayRecorder(footsteps, walker.snapshot(), meshes)
    copy = Recorder(walker.robot.na)
    drawn_before_the_end = []

    def each_phase():
        copy.extend(*walker.log.raw(len(copy), len(walker.log)))
        recorder.add(copy.arrays())
        drawn_before_the_end.append(recorder._drawn)

    walker.run(each_phase=each_phase)
    assert walker.outcome == "walked"
    copy.extend(*walker.log.raw(len(copy), len(walker.log)))
    page = recorder.finish(ReplaySource(copy.arrays(), footsteps, walker.snapshot()))
    assert 0 < drawn_before_the_end[-1] < len(frame_rows(copy.arrays()["t"]))
    assert drawn_before_the_end == sorted(drawn_before_the_end)
    assert page == replay_html(ReplaySource.from_walker(walker), meshes)


def run_cli(*args: str, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "walking", *args, "--out", str(out)],
                          capture_output=True, text=True, timeout=RUNAWAY_S, cwd=REPO)


@pytest.mark.slow
def test_cli_writes_the_replay_and_no_replay_skips_it(tmp_path):
    run = run_cli(*SHORT_WALK, out=tmp_path / "run")
    assert run.returncode == 0, run.stderr
    assert "warning" not in run.stderr
    with (tmp_path / "run" / "trajectory.csv").open() as fh:
        table = list(csv.DictReader(fh))
    t = np.array([float(r["t"]) for r in table])
    com = np.array([[float(r[f"com_{a}"]) for a in "xyz"] for r in table])
    frames = frames_of(decode_replay((tmp_path / "run" / REPLAY_FILE).read_text()))
    rows = frame_rows(t)
    assert len(frames) == len(rows) == math.floor((t[-1] - t[0]) * FRAME_RATE_HZ + 1e-9) + 1
    for (_, scene), row in zip(frames, rows, strict=True):
        np.testing.assert_allclose(scene["/com/actual"]["position"], com[row],
                                   atol=COM_TOLERANCE_M + CSV_ROUNDING_M)

    skipped = run_cli(*SHORT_WALK, "--no-replay", "--max-time", "0.05", out=tmp_path / "no")
    assert skipped.returncode == 5, skipped.stderr  # stopped by --max-time
    assert (tmp_path / "no" / "trajectory.csv").is_file()
    assert not (tmp_path / "no" / REPLAY_FILE).exists()


@pytest.mark.slow
def test_cli_without_viser_warns_once_and_writes_the_rest(tmp_path):
    code = ("import sys; sys.modules['viser'] = None; from cli.walk import main; "
            f"sys.exit(main({[*SHORT_WALK, '--max-time', '0.05', '--out', str(tmp_path)]!r}))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=RUNAWAY_S, cwd=REPO)
    assert run.returncode == 5, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: no replay written"), run.stderr
    assert (tmp_path / "trajectory.csv").is_file() and (tmp_path / "metrics.json").is_file()
    assert not (tmp_path / REPLAY_FILE).exists()


def test_the_mesh_cache_gives_the_meshes_read_from_the_urdf(tmp_path, monkeypatch):
    """RobotMeshes keeps the meshes it read from the .dae files in a cache file; read
    back they are the same, and a broken cache file is read past (meshes from the URDF)."""
    from view import meshes as robot_meshes

    monkeypatch.setenv(robot_meshes.CACHE_DIR_ENV, str(tmp_path))
    built = RobotMeshes()
    files = list(tmp_path.glob("meshes-*.npz"))
    assert len(files) == 1
    cached = RobotMeshes()
    files[0].write_bytes(b"not a cache")
    rebuilt = RobotMeshes()
    monkeypatch.setenv(robot_meshes.CACHE_DIR_ENV, "")
    assert robot_meshes.cache_dir() is None
    q = np.zeros(built.model.nq)
    q[6] = 1.0
    for other in (cached, rebuilt):
        assert len(other.meshes) == len(built.meshes) == 28
        for a, b in zip(built.meshes, other.meshes, strict=True):
            assert a.name == b.name and a.color_rgb == b.color_rgb
            assert np.array_equal(a.vertices_m, b.vertices_m) and np.array_equal(a.faces,
                                                                                 b.faces)
        assert np.array_equal(built.poses(q).positions_world_m,
                              other.poses(q).positions_world_m)

"""The stability map (the sweep package, `python -m walking.sweep`): the grid's grammar
and its errors, a small sweep against the direct `python -m walking` run of one of its
points, the dask path on a LocalCluster, the files it writes, and the map in the app's
Plots tab."""

from __future__ import annotations

import csv
import json
import math
import pathlib
import subprocess
import sys
from unittest import mock

import numpy as np
import pytest

from cli import walk
from sweep import command, run, stability_map
from sweep.command import main
from sweep.grid import Axis, Point, grid_points, parse_axis, parse_grid
from sweep.run import run_local
from sweep.table import PointResult, SweepFileError, SweepTable, read_sweep_csv, write_sweep_csv
from tests.conftest import RUNAWAY_S
from walking.errors import ParameterError
from walking.presets import PRESETS

REPO = pathlib.Path(__file__).resolve().parents[1]
# Short walks: classroom over 0.05 m is 2 steps, about 4 s of simulated time.
SHORT = ["--preset", "classroom", "--distance", "0.05"]
SWEPT_LENGTHS_M = (0.04, 0.05)
# Two direct runs of one walk agree to rounding, not bitwise: over four runs of this
# walk the swing-foot errors differed by up to 5e-13 relative (the CoM error 4e-14), so
# 1e-12 would fail now and then; a step length 0.01 m longer changes them by 1e-2.
SAME_RUN_REL = 1e-10


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


# ---------------------------------------------------------------------------- grammar
def test_grid_values_are_the_floats_their_text_gives():
    axis = parse_axis("step_length=0.03:0.07:5")
    assert axis.values == (0.03, 0.04, 0.05, 0.06, 0.07)  # exactly, not 0.049999...
    assert parse_axis("t-ssp=0.5:0.5:1") == Axis("t_ssp", (0.5,))
    assert parse_axis("t_ssp=0.3:0.7:3").label == "t_ssp [s]"
    axes = parse_grid(["step_length=0.03:0.05:3", "t_ssp=0.3:0.7:2"])
    points = grid_points(PRESETS["classroom"], axes)
    assert [p.values for p in points] == [(0.03, 0.3), (0.03, 0.7), (0.04, 0.3), (0.04, 0.7),
                                          (0.05, 0.3), (0.05, 0.7)]
    assert points[3].params == PRESETS["classroom"].replace(step_length=0.04, t_ssp=0.7)


@pytest.mark.parametrize("args, says", [
    (["--param", "step_length=0.1:0.05"], "START:STOP:COUNT"),
    (["--param", "step_length=0.03:0.05:0"], "COUNT '0'"),
    (["--param", "step_length=0.03:0.05:2.0"], "COUNT '2.0'"),
    (["--param", "step_length=0.03:0.05:two"], "COUNT 'two'"),
    (["--param", "step_length=a:0.05:2"], "START 'a'"),
    (["--param", "step_length=0.03:nan:2"], "STOP 'nan'"),
    (["--param", "step_length=0.05:0.03:2"], "START must be below STOP"),
    (["--param", "step_length=0.03:0.05:1"], "COUNT 1 needs START = STOP"),
    (["--param", "step_length"], "NAME=START:STOP:COUNT"),
    (["--param", "no_such=1:2:2"], "unknown parameter 'no_such'"),
    (["--param", "t_ssp=0.3:0.6:2", "--param", "t_ssp=0.3:0.6:2"], "swept twice"),
    (["--param", "t_ssp=0.3:0.6:2", "--param", "t_dsp=0.3:0.6:2", "--param",
      "offset=0:0.02:2"], "at most 2"),
    (["--param", "cone=0:1:2"], "cone is a choice"),
    (["--param", "torque_limits=0:1:2"], "torque_limits is a bool"),
    (["--param", "step_length=0.1:0.2:3"], "step_length = 0.2 is outside [0.01, 0.15]"),
    (["--param", "step_length=0.01:0.02:2", "--distance", "3"], "at most 200 steps"),
    (["--param", "step_length=0.03:0.05:2", "--step-length", "0.04"], "is swept"),
    (["--param", "step_length=0.03:0.05:2", "--t-ssp", "9"], "--t-ssp"),
    (["--param", "step_length=0.03:0.05:2", "--preset", "nope"], "--preset"),
    (["--param", "step_length=0.03:0.05:2", "--no-such-flag"], "--no-such-flag"),
    (["--param", "step_length=0.03:0.05:2", "--workers", "0"], "--workers"),
    (["--param", "step_length=0.03:0.05:2", "--workers", "1", "--dask-scheduler",
      "tcp://127.0.0.1:1"], "not allowed"),
    (["--param", "step_length=0.03:0.05:2", "--max-time", "0"], "--max-time"),
    ([], "at least one"),
])
def test_bad_grids_are_one_line_and_exit_2_before_any_walk(args, says, capsys, tmp_path):
    out = tmp_path / "out"
    with mock.patch.object(command, "run_local", side_effect=AssertionError("a walk ran")):
        assert main([*args, "--out", str(out)]) == 2
    assert says in one_line_error(capsys)
    assert not out.exists()


def test_no_out_and_the_real_entry_point_exit_2():
    result = subprocess.run([sys.executable, "-m", "walking.sweep", "--param",
                             "step_length=0.1:0.05"], cwd=REPO, capture_output=True,
                            text=True, timeout=RUNAWAY_S, check=False)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "--out" in result.stderr


def test_dask_flag_without_dask_installed_is_one_line(capsys, tmp_path):
    with mock.patch.dict(sys.modules, {"distributed": None}):  # import raises
        code = main(["--param", "step_length=0.03:0.05:2", "--dask-scheduler",
                     "tcp://127.0.0.1:8786", "--out", str(tmp_path / "out")])
    assert code == 2
    assert "needs dask.distributed" in one_line_error(capsys)


def test_an_unreachable_scheduler_is_one_line(capsys, tmp_path):
    pytest.importorskip("distributed")
    with mock.patch.object(run, "DASK_CONNECT_TIMEOUT_S", 0.5):
        code = main(["--param", "step_length=0.03:0.05:2", "--dask-scheduler",
                     "tcp://127.0.0.1:9", "--out", str(tmp_path / "out")])
    assert code == 2 and "no scheduler reached" in one_line_error(capsys)


# ---------------------------------------------------------------------------- one point
def test_a_point_that_raises_is_an_error_row(monkeypatch):
    import walking.walker

    def broken(*_args, **_kwargs):
        raise RuntimeError("no walker today")

    monkeypatch.setattr(walking.walker, "Walker", broken)
    point = Point(0, (0.05,), PRESETS["classroom"], feasibility=False)
    result = run.run_point(point)
    assert result.outcome == "error" and result.reason == "RuntimeError: no walker today"
    assert result.values == (0.05,) and math.isnan(result.com_rms_error_m)


@pytest.mark.slow
def test_an_exception_inside_a_worker_process_does_not_stop_the_sweep():
    """A real worker process: the first point's run raises (a max time that is not a
    number), the second walks (distance 0: standing)."""
    standing = PRESETS["classroom"].replace(distance=0.0)
    points = [Point(0, (0.0,), standing, max_time_s="soon", feasibility=False),  # type: ignore[arg-type]
              Point(1, (0.0,), standing, feasibility=False)]
    seen = []
    results = run_local(points, workers=1, on_result=seen.append)
    assert results[0].outcome == "error" and "TypeError" in results[0].reason
    assert results[1].outcome == "walked" and results[1].steps_planned == 0
    assert len(seen) == 2


# ---------------------------------------------------------------------------- a sweep
@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """`python -m walking.sweep` over two step lengths in 2 worker processes."""
    out = tmp_path_factory.mktemp("sweep")
    args = [*SHORT, "--param", f"step_length={SWEPT_LENGTHS_M[0]}:{SWEPT_LENGTHS_M[1]}:2",
            "--workers", "2", "--out", str(out)]
    with mock.patch("sys.stderr") as stderr:
        stderr.isatty.return_value = False
        code = main(args)
    progress = "".join(c.args[0] for c in stderr.write.call_args_list)
    return code, out, progress


def read_rows(path: pathlib.Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_a_point_of_the_sweep_is_the_direct_run(small_sweep, tmp_path):
    code, out, progress = small_sweep
    assert code == 0
    assert "2/2 points" in progress
    rows = read_rows(out / "sweep.csv")
    assert [float(r["step_length"]) for r in rows] == list(SWEPT_LENGTHS_M)
    row = rows[0]
    direct = tmp_path / "direct"
    assert walk.main([*SHORT, "--step-length", str(SWEPT_LENGTHS_M[0]), "--no-plots",
                     "--no-replay", "--out", str(direct)]) == 0
    metrics = json.loads((direct / "metrics.json").read_text())
    assert row["outcome"] == metrics["outcome"] == "walked" and row["reason"] == ""
    assert int(row["steps_landed"]) == metrics["steps_completed"]
    assert int(row["steps_planned"]) == metrics["steps_planned"]
    for column in ("com_rms_error_m", "lfoot_swing_rms_error_m", "rfoot_swing_rms_error_m"):
        assert float(row[column]) == pytest.approx(metrics[column], rel=SAME_RUN_REL), column
    ratio = max(metrics["peak_torque_nm"][j] / metrics["torque_limit_nm"][j]
                for j in metrics["peak_torque_nm"])
    assert float(row["qp_peak_torque_over_limit"]) == pytest.approx(ratio, rel=SAME_RUN_REL)
    assert float(row["plan_zmp_outside_support_m"]) == pytest.approx(
        metrics["feasibility"]["max_zmp_outside_m"], rel=SAME_RUN_REL)
    assert float(row["wall_time_s"]) > 0


@pytest.mark.slow
def test_the_sweep_writes_its_map_and_description(small_sweep):
    _code, out, _progress = small_sweep
    png = (out / "sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["preset"] == "classroom" and meta["points"] == 2 and meta["workers"] == 2
    assert meta["axes"]["step_length"]["values"] == list(SWEPT_LENGTHS_M)
    assert meta["base_point"] == {"step_length": PRESETS["classroom"].step_length}
    assert meta["base_parameters"]["distance"] == 0.05 and meta["wall_time_s"] > 0
    table = read_sweep_csv(out / "sweep.csv")
    assert table.names == ("step_length",) and len(table.results) == 2


@pytest.mark.slow
def test_the_dask_path_on_a_local_cluster(small_sweep, tmp_path):
    distributed = pytest.importorskip("distributed")
    _code, out, _progress = small_sweep
    expected = read_rows(out / "sweep.csv")[1]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        args = [*SHORT, "--param", f"step_length={SWEPT_LENGTHS_M[1]}:"
                f"{SWEPT_LENGTHS_M[1]}:1", "--dask-scheduler", cluster.scheduler_address,
                "--out", str(tmp_path / "dask")]
        assert main(args) == 0
    row = read_rows(tmp_path / "dask" / "sweep.csv")[0]
    assert float(row["step_length"]) == SWEPT_LENGTHS_M[1]
    assert row["outcome"] == expected["outcome"] == "walked"
    assert row["steps_landed"] == expected["steps_landed"]
    for column in ("com_rms_error_m", "lfoot_swing_rms_error_m", "rfoot_swing_rms_error_m",
                   "qp_peak_torque_over_limit", "plan_zmp_outside_support_m"):
        assert float(row[column]) == pytest.approx(float(expected[column]),
                                                   rel=SAME_RUN_REL), column
    meta = json.loads((tmp_path / "dask" / "sweep.json").read_text())
    assert meta["dask_scheduler"] == cluster.scheduler_address and meta["workers"] is None


# ---------------------------------------------------------------------------- files
def made_up_table() -> SweepTable:
    """A 3 x 2 map with every kind of cell (made up: this tests the files and the
    drawing, not the walks)."""
    nan = float("nan")
    axes = (Axis("step_length", (0.03, 0.05, 0.07)), Axis("t_ssp", (0.3, 0.6)))
    outcomes = ("walked", "walked", "walked", "fell", "fault", "error")
    results = []
    for k, values in enumerate((x, y) for x in axes[0].values for y in axes[1].values):
        walked = outcomes[k] == "walked"
        results.append(PointResult(
            values, outcomes[k], "" if walked else "a reason, with a comma", 3 if walked
            else 1, 3, 0.001 * (k + 1) if walked else nan, 2e-4, nan, 0.9,
            math.inf if k == 5 else 0.007, 1.5))
    return SweepTable(axes, tuple(results))


def test_sweep_csv_reads_back_exactly(tmp_path):
    table = made_up_table()
    write_sweep_csv(table, tmp_path / "sweep.csv")
    back = read_sweep_csv(tmp_path / "sweep.csv")
    assert back.axes == table.axes
    for a, b in zip(back.results, table.results, strict=True):
        assert a.values == b.values and a.outcome == b.outcome and a.reason == b.reason
        assert a.steps_landed == b.steps_landed
        assert np.array_equal([a.com_rms_error_m, a.rfoot_swing_rms_error_m,
                               a.plan_zmp_outside_support_m],
                              [b.com_rms_error_m, b.rfoot_swing_rms_error_m,
                               b.plan_zmp_outside_support_m], equal_nan=True)


@pytest.mark.parametrize("damage, says", [
    (lambda text: "a,b,c\n1,2,3\n", "not a sweep.csv"),
    (lambda text: text.replace("step_length,", "no_such,", 1), "unknown parameter"),
    (lambda text: text.replace("0.07,", "0.9,"), "outside"),
    (lambda text: text.replace("fault", "flew"), "outcome 'flew'"),
    (lambda text: "\n".join(text.splitlines()[:-1]) + "\n", "do not fill a grid"),
    (lambda text: text + text.splitlines()[1] + "\n", "twice"),
    (lambda text: text.replace("0.3,walked", "abc,walked", 1), "line 2"),
    (lambda text: "", "empty"),
])
def test_a_damaged_sweep_csv_is_refused_with_its_reason(damage, says, tmp_path):
    path = tmp_path / "sweep.csv"
    write_sweep_csv(made_up_table(), path)
    path.write_text(damage(path.read_text()))
    with pytest.raises(SweepFileError, match=says):
        read_sweep_csv(path)


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(SweepFileError, match="cannot be read"):
        read_sweep_csv(tmp_path / "nope.csv")
    with pytest.raises(SweepFileError, match="not a file"):
        read_sweep_csv(tmp_path)


def test_the_map_marks_its_point_and_every_outcome():
    table = made_up_table()
    fig = stability_map.render_map(table, {"step_length": 0.05, "t_ssp": 0.6}, "the sliders")
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert {"fell", "fault", "error"} <= set(texts)
    assert "1" in texts and "3" in texts  # walked cells: CoM RMS error in mm
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["fell", "fault", "error", "the sliders"]
    off = stability_map.render_map(table, {"step_length": 0.15, "t_ssp": 0.6}, "the sliders")
    assert "the sliders (off the map)" in [t.get_text() for t in off.legends[0].get_texts()]
    image = stability_map.map_image(table, size_in=(4.0, 3.0), dpi=50)
    assert image.shape == (150, 200, 3) and image.dtype == np.uint8
    one = SweepTable((Axis("t_dsp", (0.2, 0.4)),), table.results[:2])
    assert len(stability_map.render_map(one).axes) == 3  # the line, the strip, the colour bar


def test_a_bad_point_names_itself():
    with pytest.raises(ParameterError, match="the point step_length = 0.2"):
        grid_points(PRESETS["classroom"], [Axis("step_length", (0.1, 0.2))])


# ---------------------------------------------------------------------------- the app
def test_the_plots_tab_opens_a_map_and_refuses_what_is_not_one(tmp_path, monkeypatch):
    """The real app's panel (its sim process not started) over viser's websocket: the
    maps under runs/ are listed, a damaged one and values that are not listed are
    refused with a notice, a good one is drawn with the sliders' point."""
    from app.panels.stability_map import NO_MAP
    from app.server import TeachingApp
    from app.wire_client import RawClient
    from tests.app_helpers import free_port, wait_for

    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs" / "demo").mkdir(parents=True)
    (tmp_path / "runs" / "bad").mkdir()
    write_sweep_csv(made_up_table(), tmp_path / "runs" / "demo" / "sweep.csv")
    (tmp_path / "runs" / "bad" / "sweep.csv").write_text("not,a,sweep\n")
    with mock.patch("viser._client_autobuild.ensure_client_is_built"):
        app = TeachingApp(port=free_port())
    try:
        panel = app.plots_panel.stability_map
        client = RawClient(app.port)
        wait_for(lambda: len(app.server.get_clients()) >= 1, 10.0, "the client")
        props = client.controls["sweep"]["props"]
        assert set(props["options"]) == {NO_MAP, "demo", "bad"}
        client.set_value("sweep", "bad")
        wait_for(lambda: "refused" in panel.notice.content, 10.0, "the refusal")
        assert "not a sweep.csv" in panel.notice.content and panel.dropdown.value == NO_MAP
        # Not one of the options: the app's gate drops it before the panel sees it ...
        for hostile in ("../../etc/passwd", 5, None):
            client.set_value("sweep", hostile)
            wait_for(lambda h=hostile: any(f"sweep: {h!r}" in n.text
                                           for n in app.notices.latest(20)),
                     10.0, f"the gate refusing {hostile!r}")
            assert panel.dropdown.value == NO_MAP
        # ... and the panel itself opens only what it listed.
        for hostile in ("../../etc/passwd", str(tmp_path / "runs" / "demo" / "sweep.csv"), 5):
            assert not panel.choose(hostile)
            assert "not one of the maps listed" in panel.notice.content
        assert panel.dropdown.value == NO_MAP and panel.renders == 0
        # The map image takes no value from a browser: the gate drops it.
        malformed = app.gate.counters.malformed
        client.set_value("stability map", "../../etc/passwd")
        wait_for(lambda: app.gate.counters.malformed == malformed + 1, 10.0, "the drop")
        client.set_value("sweep", "demo")
        wait_for(lambda: "6 points" in panel.notice.content, 10.0, "the map loaded")

        def drawn(params, renders):
            """As the renderer does: update with the store's parameters, frame by frame."""
            panel.update(params)
            return panel.renders == renders

        wait_for(lambda: drawn(PRESETS["classroom"], 1), 20.0, "the map drawn")
        assert panel.image.image.shape[0] > 100
        assert not drawn(PRESETS["classroom"], 2)  # the same point: not drawn again
        moved = PRESETS["classroom"].replace(step_length=0.07)
        wait_for(lambda: drawn(moved, 2), 20.0, "the map drawn for the moved slider")
        assert not drawn(moved, 3)
        client.close()
    finally:
        app.stop()

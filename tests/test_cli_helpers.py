"""The CLI's helpers (the feasibility check, the figures and the replay beside or after the
walk): what they write, how they start, and how Ctrl+C ends them. A file of its own so
that pytest-xdist runs it beside the rest of the CLI's tests: its walks wait on helper
processes."""

import subprocess
import sys

from cli.walk import EXIT_CODES, main
from tests.conftest import RUNAWAY_S


def test_without_its_checker_the_cli_checks_and_says_so(tmp_path, monkeypatch, capsys):
    """The feasibility check runs beside the walk in a helper process
    (cli.helpers); if that process ends without a report, the CLI runs the check
    itself after the walk, says so in one warning line, and metrics.json has the report."""
    import json
    import multiprocessing
    import os

    from cli import helpers as background

    def dies(*args):
        os._exit(1)

    # The helper is forked (as in python -m walking), so it runs the replaced function.
    monkeypatch.setattr(background, "_checker_main", dies)
    monkeypatch.setattr(background, "_context", lambda: multiprocessing.get_context("fork"))
    out = tmp_path / "run"
    code = main(["--preset", "classroom", "--distance", "0.1", "--no-replay", "--no-plots",
                 "--out", str(out)])
    captured = capsys.readouterr()
    assert code == EXIT_CODES["walked"]
    warnings = captured.err.strip().splitlines()
    assert warnings == ["warning: the checker process ended; the feasibility check ran "
                        "after the walk"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["feasibility"]["feasible"] in (True, False)
    assert "feasibility" in captured.out


def test_spawned_helpers_write_everything(tmp_path, monkeypatch, capsys):
    """With other threads in the process the helpers are spawned, not forked (a fork
    copies other threads' held locks): everything they pass must cross by pickle, and
    the run's files are all there."""
    import json
    import multiprocessing

    from cli import helpers as background

    monkeypatch.setattr(background, "_context", lambda: multiprocessing.get_context("spawn"))
    out = tmp_path / "run"
    code = main(["--preset", "classroom", "--distance", "0.1", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == EXIT_CODES["walked"], captured.err
    assert "warning" not in captured.err, captured.err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["feasibility"] is not None
    assert set(metrics["helper_stages_s"]) >= {"feasibility", "swing_figures",
                                               "tracking_figures", "replay_frames"}
    for name in ("replay.html", "com.png", "left_foot.png", "right_foot.png",
                 "swing_finite-difference.png", "swing_continuous-acceleration.png"):
        assert (out / name).stat().st_size > 10_000, name


def test_on_one_cpu_the_extras_come_after_the_walk(tmp_path, monkeypatch, capsys):
    """With one CPU to run on (os.sched_getaffinity), the helpers start only once the walk
    is over (beside it they would take their share of its core), and every file is still
    written, the replay from the whole log at once."""
    import json
    import time

    from cli import helpers
    from walking.walker import Walker

    events: dict[str, float] = {}
    run, start = Walker.run, helpers.Helpers._start_helpers

    def timed_run(self, *args, **kwargs):
        run(self, *args, **kwargs)
        events["walk ended"] = time.perf_counter()

    def timed_start(self):
        events.setdefault("helpers started", time.perf_counter())
        start(self)

    monkeypatch.setattr(helpers, "available_cpus", lambda: 1)
    monkeypatch.setattr(Walker, "run", timed_run)
    monkeypatch.setattr(helpers.Helpers, "_start_helpers", timed_start)
    out = tmp_path / "run"
    code = main(["--preset", "classroom", "--distance", "0.1", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == EXIT_CODES["walked"], captured.err
    assert "warning" not in captured.err, captured.err
    assert events["helpers started"] > events["walk ended"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["feasibility"] is not None
    for name in ("replay.html", "com.png", "swing_continuous-acceleration.png"):
        assert (out / name).stat().st_size > 10_000, name


def _children(pid: int) -> list[str]:
    """The processes whose parent is `pid` (from /proc: no pgrep needed)."""
    from pathlib import Path

    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # ended meanwhile
        if fields[1] == str(pid):  # after the name: state, then the parent's pid
            found.append(stat.parent.name)
    return found


def test_ctrl_c_ends_the_cli_and_its_helpers(tmp_path):
    """Ctrl+C (SIGINT to the process group, as a terminal sends it) mid-walk: the CLI
    exits at once with its own traceback only (the helpers ignore Ctrl+C), and its helper
    processes are gone."""
    import os
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "walking", "--preset", "classroom",
                             "--out", str(tmp_path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    children: list[str] = []
    while len(children) < 2 and time.monotonic() < deadline:  # the helpers have started
        time.sleep(0.2)
        children = _children(proc.pid)
    assert len(children) == 2, children
    time.sleep(3.0)  # well into the walk, log pieces on their way to the recorder
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=RUNAWAY_S)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    assert err.count("Traceback") == 1, err  # the CLI's; the helpers ignore Ctrl+C
    time.sleep(0.5)
    assert not [c for c in children if os.path.exists(f"/proc/{c}")]

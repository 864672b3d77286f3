"""A run's files for "Download this run": what `python -m walking --out` writes
(walking.report's functions) of the app's walk, built in the sim process from a
`RunRecord` taken between two ticks. `app.download` packs them, with the replay, into
the zip the browser receives."""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from walking.snapshot import Snapshot

if TYPE_CHECKING:  # loaded in the sim process only (DART, compiled kernels)
    from walking.footsteps import Footstep
    from walking.run_record import RunRecord

# The app's walker logs every tick (walking.recorder) for the download, bounded: once the
# log holds APP_LOG_MAX_TICKS rows (the Recorder's buffer is then full; about 59 MB) the
# sim process keeps its last APP_LOG_KEEP_TICKS. So a download covers the last 50 to 65 s
# of sim time (or all of it since the last Reset, if that is shorter).
APP_LOG_MAX_TICKS = 65_536
APP_LOG_KEEP_TICKS = 50_000
# The run's files as the CLI names them (cli.walk writes them under --out).
TRAJECTORY_CSV, JOINTS_CSV, METRICS_JSON = "trajectory.csv", "joints.csv", "metrics.json"


@dataclass(frozen=True)
class RunExport:
    """A run's files as walking.report writes them (TRAJECTORY_CSV, JOINTS_CSV and
    METRICS_JSON: name -> bytes) and what view.replay draws its replay from."""

    files: dict[str, bytes]
    log: dict[str, np.ndarray]  # Recorder.arrays() of the rows the files cover
    footsteps: tuple[Footstep, ...]
    final: Snapshot
    steps_done_before: int
    window_s: tuple[float, float]  # sim time of the first and the last row

    @property
    def ticks(self) -> int:
        return len(self.log["t"])


def build_run_export(record: RunRecord) -> RunExport:
    """The files of `record` by walking.report's functions (those of `python -m walking
    --out`), with what they cover said in metrics.json's "app_window". Sim process."""
    from walking import report

    arrays = record.log.arrays()
    t = arrays["t"]
    window = (float(t[0]), float(t[-1])) if len(t) else (record.time_s, record.time_s)
    # The app paces the walk (its speed is the user's choice), so there is no wall time
    # of the walk itself: NaN (null in metrics.json), and so is the real-time factor.
    metrics = report.compute_metrics(record, math.nan, None)
    metrics["app_window"] = {
        "log_start_s": window[0], "log_end_s": window[1], "log_ticks": int(len(t)),
        "log_kept_at_most_ticks": APP_LOG_MAX_TICKS,
        "timing_ticks": len(record.stats.tick_us),
        "note": ("Downloaded from the app. trajectory.csv, joints.csv, replay.html and the "
                 "distance, errors and per-joint figures here cover sim time log_start_s "
                 "to log_end_s (the app keeps the last 50 to 65 s since the last Reset); "
                 "steps, missed touchdowns, QP failures and peak torques count since the "
                 "last Reset; tick and QP timings cover the last timing_ticks ticks. "
                 "wall_time_s and real_time_factor are null: the app paces the walk."),
    }
    files = {}
    with tempfile.TemporaryDirectory(prefix="icub-run-") as tmp:
        report.write_metrics(metrics, Path(tmp) / METRICS_JSON)
        report.write_csv(record.log, Path(tmp) / TRAJECTORY_CSV)
        report.write_joints_csv(record.log, record.robot.joint_names, Path(tmp) / JOINTS_CSV)
        for name in (TRAJECTORY_CSV, JOINTS_CSV, METRICS_JSON):
            files[name] = (Path(tmp) / name).read_bytes()
    # Swings completed by now (the snapshot's next footstep), less those the log shows
    # ending (an SSP followed by another phase; the last row is in the phase the walker
    # is in now): those before the log's first row.
    phases = arrays["phase"].astype(str)  # (an empty log's is a float array)
    ended = int(np.count_nonzero((phases[1:] != phases[:-1])
                                 & np.char.startswith(phases[:-1], "ssp")))
    done_before = max(0, record.final.next_footstep_index - ended)
    replay_log = {k: v for k, v in arrays.items() if k != "dq_joints"}  # not drawn
    return RunExport(files, replay_log, record.footsteps, record.final, done_before, window)

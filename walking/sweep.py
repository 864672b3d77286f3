"""`python -m walking.sweep`: a stability map, one or two parameters swept over a grid.

    python -m walking.sweep --preset classroom --distance 0.2 \\
        --param step_length=0.03:0.07:5 --param t_ssp=0.3:0.7:5 --out runs/map

Every point of the grid is the walk `python -m walking` would run with the same flags and
the swept values (`--step-length 0.04 --t-ssp 0.5`): the base is built by the CLI's own
parser from every flag that is not the sweep's own, and each point's figures come from
`walking.report.compute_metrics`, the function behind `metrics.json`. The points run in
parallel worker processes (`--workers`, default one per core), each building its own
`Walker`, or on a dask.distributed cluster (`--dask-scheduler ADDRESS`).

A swept parameter is `NAME=START:STOP:COUNT`: COUNT evenly spaced values from START to
STOP (both included; COUNT 1 needs START = STOP), NAME a float field of
`walking.params.WalkParams`. Values are rounded to VALUE_DIGITS significant digits, so
the CSV's `0.045` is exactly the float that `--step-length 0.045` gives. Bad grammar, and
a point that is not a valid parameter set, print one line and exit with code 2 before any
walk runs.

Writes to --out: `sweep.csv` (one row per point, columns in CSV_COLUMNS_DOC), `sweep.json`
(the command, the base parameters, the grid, the sweep's wall time) and `sweep.png` (the
map: walked points coloured by their CoM RMS error, the others marked by outcome, the
base point starred). A point whose run raised is recorded as outcome `error` with the
exception in `reason`; the sweep goes on.

A point's figures equal the direct run's to rounding, not bitwise: two direct runs of
the same walk differ in their last digits too (measured: up to 5e-13 relative on the
swing-foot errors of a short classroom walk, over four runs).

This module imports neither the simulator nor matplotlib at its top: the app's server
reads and draws maps with it (`read_sweep_csv`, `map_image`) and must stay free of DART.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import json
import math
import multiprocessing
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, NoReturn

from walking.errors import ParameterError, WalkingError
from walking.params import WalkParams, param_field, validate_value

if TYPE_CHECKING:
    import numpy as np
    from matplotlib.figure import Figure

EXIT_OK = 0
EXIT_USAGE = 2  # bad input: one line on stderr, as `python -m walking`
EXIT_INTERRUPTED = 130  # Ctrl+C: the shell's 128 + SIGINT
MAX_SWEPT = 2  # a map has two axes
MAX_POINTS = 10_000  # a typo in COUNT must not start a week of walks
VALUE_DIGITS = 12  # grid values are rounded to this many significant digits
MAX_TIME_LIMIT_S = 600.0  # --max-time's upper bound, as `python -m walking`
DASK_CONNECT_TIMEOUT_S = 10.0
# The sweep's own flags; every other flag goes to `python -m walking`'s parser.
OWN_FLAGS = ("--param", "--workers", "--out", "--dask-scheduler")

OUTCOMES = ("walked", "fell", "fault", "stopped", "error")
RESULT_COLUMNS = ("outcome", "reason", "steps_landed", "steps_planned", "com_rms_error_m",
                  "lfoot_swing_rms_error_m", "rfoot_swing_rms_error_m",
                  "qp_peak_torque_over_limit", "plan_zmp_outside_support_m", "wall_time_s")
CSV_COLUMNS_DOC = {
    "<swept names>": "the point's values of the swept parameters (WalkParams units)",
    "outcome": "walked, fell, fault, stopped (as metrics.json) or error (the run raised)",
    "reason": "why it fell, faulted or stopped (metrics.json's outcome_reason), or the "
              "exception of an error; empty when it walked",
    "steps_landed": "swings that ended with DART reporting the foot on the ground",
    "steps_planned": "swings in the plan",
    "com_rms_error_m": "RMS distance of DART's CoM from its plan over the run [m]",
    "lfoot_swing_rms_error_m": "RMS distance of the left foot from its plan in its swings [m]",
    "rfoot_swing_rms_error_m": "the same for the right foot [m]",
    "qp_peak_torque_over_limit": "max over the joints of the QP's peak |tau| (before any "
                                 "clipping) over the joint's URDF limit; above 1: the QP "
                                 "asked for more than the motor has",
    "plan_zmp_outside_support_m": "how far the plan's ZMP leaves the support polygon at "
                                  "worst (walking.feasibility, max_zmp_outside_m) [m]: >= 0, "
                                  "0 when it stays inside, inf where the plan has no ZMP "
                                  "(its vertical ground force not positive); empty with "
                                  "--no-feasibility",
    "wall_time_s": "the point's wall time in its worker: feasibility check, building the "
                   "walker, the walk and its metrics [s]",
}

# --- the map's figure ---
MAP_FIGURE_SIZE_IN = (7.0, 5.5)
MAP_DPI = 120
LOG_SCALE_RATIO = 10.0  # CoM errors spanning more than this factor get a log colour scale
LOG_TICKS = (1.0, 2.0, 5.0)  # the log colour bar's ticks in each decade
ANNOTATE_MAX_CELLS = 150  # each cell is labelled while there are at most this many
ANNOTATE_MAX_PER_AXIS = 12
ANNOTATION_HEIGHT = 0.25  # a cell's label sits this far up its cell (fraction)
TICKS_MAX_PER_AXIS = 12  # a tick at every grid value while there are at most this many
SINGLE_CELL_HALF_WIDTH = 0.05  # a one-value axis: its cell spans +-5% of the value
WALKED_CMAP = "viridis"  # no red in it: the fallen cells' red cannot be mistaken for it
MM_PER_M = 1000.0
# Non-walked outcomes: (face colour, hatch, text in the cell).
OUTCOME_STYLE = {
    "fell": ("#f2a7a7", "xx", "fell"),
    "fault": ("#f5cf8e", "//", "fault"),
    "stopped": ("#d9d9d9", "..", "stop"),
    "error": ("#ffffff", "\\\\", "error"),
}
MARK_STYLE: dict[str, Any] = dict(marker="*", markersize=15, color="white", markeredgecolor="black",
                  markeredgewidth=1.2, linestyle="none")


# ---------------------------------------------------------------------------- the grid
@dataclass(frozen=True)
class Axis:
    """One swept parameter: its WalkParams field name and its values."""

    name: str
    values: tuple[float, ...]

    @property
    def unit(self) -> str:
        return str(param_field(self.name).metadata["unit"])

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name


def _rounded(value: float) -> float:
    return float(f"{value:.{VALUE_DIGITS}g}")


def _number(text: str, what: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(f"--param {spec}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ParameterError(f"--param {spec}: {what} {text!r} is not finite")
    return value


def parse_axis(spec: str) -> Axis:
    """`NAME=START:STOP:COUNT` -> Axis. Raises ParameterError with a one-line message."""
    name, sep, grid = spec.partition("=")
    name = name.strip().replace("-", "_")
    if not sep or not name:
        raise ParameterError(f"--param {spec}: expected NAME=START:STOP:COUNT")
    try:
        f = param_field(name)
    except ParameterError as err:  # it lists the known names
        raise ParameterError(f"--param {spec}: {err}") from None
    if f.metadata["kind"] != "float":
        raise ParameterError(f"--param {spec}: {name} is a {f.metadata['kind']} parameter; "
                             "only numbers can be swept")
    parts = grid.split(":")
    if len(parts) != 3:
        raise ParameterError(f"--param {spec}: expected NAME=START:STOP:COUNT, "
                             f"got {len(parts)} field(s) after '='")
    start = _number(parts[0], "START", spec)
    stop = _number(parts[1], "STOP", spec)
    count_text = parts[2].strip()
    if not count_text.isdigit() or int(count_text) < 1:
        raise ParameterError(f"--param {spec}: COUNT {parts[2]!r} is not a whole number >= 1")
    count = int(count_text)
    if count > MAX_POINTS:
        raise ParameterError(f"--param {spec}: COUNT {count} is more than {MAX_POINTS}")
    if count == 1 and start != stop:
        raise ParameterError(f"--param {spec}: COUNT 1 needs START = STOP")
    if count > 1 and not start < stop:
        raise ParameterError(f"--param {spec}: START must be below STOP")
    step = (stop - start) / (count - 1) if count > 1 else 0.0
    values = tuple(_rounded(start + k * step) for k in range(count - 1)) + (stop,)
    return Axis(name, values)


def parse_grid(specs: Sequence[str]) -> tuple[Axis, ...]:
    """One or two `--param` specs -> their axes. Raises ParameterError."""
    if not specs:
        raise ParameterError("--param: at least one NAME=START:STOP:COUNT is needed")
    if len(specs) > MAX_SWEPT:
        raise ParameterError(f"--param: at most {MAX_SWEPT} parameters can be swept, "
                             f"got {len(specs)}")
    axes = tuple(parse_axis(s) for s in specs)
    if len({a.name for a in axes}) != len(axes):
        raise ParameterError(f"--param: {axes[0].name} is swept twice")
    points = math.prod(len(a.values) for a in axes)
    if points > MAX_POINTS:
        raise ParameterError(f"--param: {points} points; at most {MAX_POINTS}")
    return axes


@dataclass(frozen=True)
class Point:
    """One walk of the grid: its index (grid order), swept values and parameters."""

    index: int
    values: tuple[float, ...]
    params: WalkParams
    max_time_s: float | None = None
    feasibility: bool = True


def grid_points(base: WalkParams, axes: Sequence[Axis], max_time_s: float | None = None,
                feasibility: bool = True) -> list[Point]:
    """Every point of the grid, the first axis outermost. Raises ParameterError (naming
    the point) if one is not a valid parameter set."""
    points = []
    for index, values in enumerate(itertools.product(*(a.values for a in axes))):
        changes = {a.name: v for a, v in zip(axes, values, strict=True)}
        try:
            params = base.replace(**changes)
        except ParameterError as err:
            at = ", ".join(f"{k} = {v:g}" for k, v in changes.items())
            raise ParameterError(f"--param: the point {at}: {err}") from None
        points.append(Point(index, values, params, max_time_s, feasibility))
    return points


# ---------------------------------------------------------------------------- one point
@dataclass(frozen=True)
class PointResult:
    """One row of sweep.csv (see CSV_COLUMNS_DOC); NaN or None where not available."""

    values: tuple[float, ...]
    outcome: str
    reason: str
    steps_landed: int | None
    steps_planned: int | None
    com_rms_error_m: float
    lfoot_swing_rms_error_m: float
    rfoot_swing_rms_error_m: float
    qp_peak_torque_over_limit: float
    plan_zmp_outside_support_m: float
    wall_time_s: float

    @property
    def walked(self) -> bool:
        return self.outcome == "walked"


def _float(x: Any) -> float:
    return float("nan") if x is None else float(x)


def result_from_metrics(values: tuple[float, ...], metrics: Mapping[str, Any],
                        wall_time_s: float) -> PointResult:
    """The sweep's row of one run's `walking.report.compute_metrics` dictionary."""
    peak, limit = metrics["peak_torque_nm"], metrics["torque_limit_nm"]
    feasibility = metrics["feasibility"]
    return PointResult(
        values=values,
        outcome=metrics["outcome"],
        reason=metrics["outcome_reason"] if metrics["outcome"] != "walked" else "",
        steps_landed=int(metrics["steps_completed"]),
        steps_planned=int(metrics["steps_planned"]),
        com_rms_error_m=_float(metrics["com_rms_error_m"]),
        lfoot_swing_rms_error_m=_float(metrics["lfoot_swing_rms_error_m"]),
        rfoot_swing_rms_error_m=_float(metrics["rfoot_swing_rms_error_m"]),
        qp_peak_torque_over_limit=max(peak[j] / limit[j] for j in peak),
        plan_zmp_outside_support_m=_float(feasibility["max_zmp_outside_m"])
        if feasibility is not None else float("nan"),
        wall_time_s=wall_time_s)


def error_result(values: tuple[float, ...], message: str, wall_time_s: float) -> PointResult:
    nan = float("nan")
    return PointResult(values, "error", message, None, None, nan, nan, nan, nan, nan,
                       wall_time_s)


def run_point(point: Point) -> PointResult:
    """Run one point as `python -m walking` runs a walk: the feasibility check (unless
    switched off), a Walker of the point's parameters, its run, compute_metrics. Never
    raises: an exception becomes an `error` row naming it."""
    start = time.perf_counter()
    try:
        # Imported here (the module itself does not load the simulator), and before the
        # clock starts: a worker's first import is not its point's cost.
        from walking import report
        from walking.feasibility import check_feasibility
        from walking.walker import Walker

        start = time.perf_counter()
        feasibility = check_feasibility(point.params) if point.feasibility else None
        walker = Walker(point.params)
        walk_start = time.perf_counter()
        walker.run(point.max_time_s)
        metrics = report.compute_metrics(walker, time.perf_counter() - walk_start, feasibility)
        return result_from_metrics(point.values, metrics, time.perf_counter() - start)
    except Exception as err:  # noqa: BLE001 -- recorded in the row, the sweep goes on
        return error_result(point.values, f"{type(err).__name__}: {err}",
                            time.perf_counter() - start)


# ---------------------------------------------------------------------------- running
ResultCallback = Callable[[PointResult], None]


def run_local(points: Sequence[Point], workers: int,
              on_result: ResultCallback | None = None) -> list[PointResult]:
    """Run the points in `workers` spawned processes; results in grid order."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: dict[int, PointResult] = {}
    context = multiprocessing.get_context("spawn")  # a clean interpreter per worker
    pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(points))),
                               mp_context=context)
    try:
        futures = {pool.submit(run_point, p): p for p in points}
        for future in as_completed(futures):
            point = futures[future]
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 -- e.g. a worker process that died
                result = error_result(point.values, f"{type(err).__name__}: {err}", 0.0)
            results[point.index] = result
            if on_result is not None:
                on_result(result)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return [results[p.index] for p in points]


class DaskUnavailable(WalkingError):
    """--dask-scheduler without dask.distributed installed, or no scheduler there."""


def connect_dask(address: str) -> Any:
    """A distributed.Client of the scheduler at `address`. Raises DaskUnavailable."""
    try:
        from distributed import Client
    except ImportError:
        raise DaskUnavailable("--dask-scheduler needs dask.distributed, which is not "
                              "installed (pip install -e '.[dask]')") from None
    try:
        return Client(address, timeout=DASK_CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as err:
        raise DaskUnavailable(f"--dask-scheduler {address}: no scheduler reached "
                              f"({type(err).__name__}: {err})") from None


def run_dask(points: Sequence[Point], client: Any,
             on_result: ResultCallback | None = None) -> list[PointResult]:
    """Run the points on a dask.distributed cluster (`client.map`, as they complete);
    the workers must be able to import this package. Results in grid order."""
    from distributed import as_completed

    # pure=False: every point is a walk to run, never a result to share
    futures = client.map(run_point, list(points), pure=False)
    index = {future.key: p for future, p in zip(futures, points, strict=True)}
    results: dict[int, PointResult] = {}
    try:
        for future in as_completed(futures, loop=client.loop):  # not a default client's
            point = index[future.key]
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 -- e.g. a worker that died (KilledWorker)
                result = error_result(point.values, f"{type(err).__name__}: {err}", 0.0)
            results[point.index] = result
            if on_result is not None:
                on_result(result)
    except BaseException:
        client.cancel(futures)
        raise
    return [results[p.index] for p in points]


class Progress:
    """A text progress bar on a stream (stderr): points done, by outcome, time left.

    On a terminal the line is redrawn in place; otherwise a line is written at most
    every `line_period_s` and at the end.
    """

    BAR_CHARS = 30

    def __init__(self, total: int, stream: IO[str] | None = None,
                 line_period_s: float = 5.0) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.outcomes: Counter[str] = Counter()
        self._start = time.perf_counter()
        self._last_line = -math.inf
        self._period = line_period_s
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def line(self) -> str:
        elapsed = time.perf_counter() - self._start
        filled = round(self.BAR_CHARS * self.done / self.total) if self.total else 0
        bar = "#" * filled + "." * (self.BAR_CHARS - filled)
        counts = ", ".join(f"{k} {self.outcomes[k]}" for k in OUTCOMES if self.outcomes[k])
        left = (f", about {_clock(elapsed / self.done * (self.total - self.done))} left"
                if 0 < self.done < self.total else "")
        return (f"sweep [{bar}] {self.done}/{self.total} points"
                f"{f' ({counts})' if counts else ''}, {_clock(elapsed)}{left}")

    def __call__(self, result: PointResult) -> None:
        self.done += 1
        self.outcomes[result.outcome] += 1
        now = time.perf_counter()
        if self._tty:
            self.stream.write("\r" + self.line() + ("\n" if self.done == self.total else ""))
        elif self.done == self.total or now - self._last_line >= self._period:
            self.stream.write(self.line() + "\n")
            self._last_line = now
        self.stream.flush()


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"


# ---------------------------------------------------------------------------- files
@dataclass(frozen=True)
class SweepTable:
    """A whole sweep: its axes and one result per grid point, in grid order (the first
    axis outermost)."""

    axes: tuple[Axis, ...]
    results: tuple[PointResult, ...]

    def __post_init__(self) -> None:
        if len(self.results) != math.prod(len(a.values) for a in self.axes):
            raise ValueError("a sweep needs one result per grid point")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    def counts(self) -> Counter[str]:
        return Counter(r.outcome for r in self.results)


class SweepFileError(WalkingError):
    """A sweep.csv that cannot be read as a map."""


MAX_CSV_BYTES = 20_000_000  # far above MAX_POINTS rows of sweep.csv


def _cell(x: Any) -> str:
    if x is None:
        return ""
    if isinstance(x, float):  # NaN: not available; inf stays inf
        return "" if math.isnan(x) else repr(x)
    return str(x)


def write_sweep_csv(table: SweepTable, path: Path) -> None:
    """sweep.csv: the swept names, then RESULT_COLUMNS; floats exactly (repr), an empty
    cell where a figure is not available (NaN)."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow([*table.names, *RESULT_COLUMNS])
        for r in table.results:
            writer.writerow([_cell(v) for v in r.values]
                            + [_cell(getattr(r, c)) for c in RESULT_COLUMNS])


def read_sweep_csv(path: Path) -> SweepTable:
    """Read a sweep.csv back (the app's map). Raises SweepFileError naming what is wrong:
    not a file, too large, not a sweep's header, a value that is not a number or outside
    its parameter's range, an unknown outcome, not a complete grid."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as err:
        raise SweepFileError(f"{path}: cannot be read ({err.strerror})") from None
    if not path.is_file():
        raise SweepFileError(f"{path}: not a file")
    if size > MAX_CSV_BYTES:
        raise SweepFileError(f"{path}: {size} bytes, more than a sweep writes "
                             f"({MAX_CSV_BYTES})")
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SweepFileError(f"{path}: cannot be read ({err})") from None
    if not rows:
        raise SweepFileError(f"{path}: empty")
    header = rows[0]
    n = len(header) - len(RESULT_COLUMNS)
    if not 1 <= n <= MAX_SWEPT or tuple(header[n:]) != RESULT_COLUMNS:
        raise SweepFileError(f"{path}: not a sweep.csv (its header is not the swept names "
                             f"then {', '.join(RESULT_COLUMNS)})")
    names = header[:n]
    fields_ = []
    for name in names:
        try:
            f = param_field(name)
        except ParameterError as err:
            raise SweepFileError(f"{path}: {err}") from None
        if f.metadata["kind"] != "float":
            raise SweepFileError(f"{path}: {name} is not a number parameter")
        fields_.append(f)
    by_values: dict[tuple[float, ...], PointResult] = {}
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise SweepFileError(f"{path}, line {line}: {len(row)} cells, expected "
                                 f"{len(header)}")
        try:
            values = tuple(float(x) for x in row[:n])
            for f, v in zip(fields_, values, strict=True):
                validate_value(f, v)
            result = _parse_result(values, dict(zip(RESULT_COLUMNS, row[n:], strict=True)))
        except (ValueError, ParameterError) as err:
            raise SweepFileError(f"{path}, line {line}: {err}") from None
        if values in by_values:
            raise SweepFileError(f"{path}, line {line}: the point {values} twice")
        by_values[values] = result
    if not by_values:
        raise SweepFileError(f"{path}: no points")
    axes = tuple(Axis(name, tuple(sorted({v[k] for v in by_values})))
                 for k, name in enumerate(names))
    grid = list(itertools.product(*(a.values for a in axes)))
    if len(grid) != len(by_values):
        raise SweepFileError(f"{path}: {len(by_values)} points do not fill a grid of "
                             f"{' x '.join(str(len(a.values)) for a in axes)}")
    return SweepTable(axes, tuple(by_values[v] for v in grid))


def _parse_result(values: tuple[float, ...], cells: dict[str, str]) -> PointResult:
    outcome = cells["outcome"]
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome {outcome!r} is not one of {list(OUTCOMES)}")

    def number(name: str) -> float:
        text = cells[name]
        return float(text) if text else float("nan")

    def count(name: str) -> int | None:
        text = cells[name]
        return int(text) if text else None

    return PointResult(values, outcome, cells["reason"], count("steps_landed"),
                       count("steps_planned"), number("com_rms_error_m"),
                       number("lfoot_swing_rms_error_m"), number("rfoot_swing_rms_error_m"),
                       number("qp_peak_torque_over_limit"),
                       number("plan_zmp_outside_support_m"), number("wall_time_s"))


# ---------------------------------------------------------------------------- the map
def _edges(values: Sequence[float]) -> list[float]:
    """Cell edges around grid values: midway between neighbours, half a gap outside."""
    if len(values) == 1:
        half = abs(values[0]) * SINGLE_CELL_HALF_WIDTH or SINGLE_CELL_HALF_WIDTH
        return [values[0] - half, values[0] + half]
    mids = [(a + b) / 2 for a, b in zip(values[:-1], values[1:], strict=True)]
    return [2 * values[0] - mids[0], *mids, 2 * values[-1] - mids[-1]]


def _ticks(ax_axis: Any, values: Sequence[float]) -> None:
    if len(values) <= TICKS_MAX_PER_AXIS:
        ax_axis.set_ticks(list(values))
        ax_axis.set_ticklabels([f"{v:g}" for v in values])


def render_map(table: SweepTable, mark: Mapping[str, float] | None = None,
               mark_label: str = "", title: str = "",
               size_in: tuple[float, float] = MAP_FIGURE_SIZE_IN) -> Figure:
    """The stability map as a matplotlib Figure (Agg, no pyplot state).

    Two axes: a heat map, a cell per point; walked cells coloured by the CoM RMS error
    [mm], the other outcomes in OUTCOME_STYLE (hatched, named in the cell). One axis: the
    CoM RMS error of the walked points over the value, above a strip of the outcomes.
    `mark` (values of the swept names) is drawn as a star labelled `mark_label`.
    """
    import numpy as np
    from matplotlib import colors, ticker
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    xs = table.axes[0].values
    ys = table.axes[1].values if len(table.axes) == 2 else (0.0,)
    nx, ny = len(xs), len(ys)
    com_mm = np.array([r.com_rms_error_m * MM_PER_M if r.walked else np.nan
                       for r in table.results]).reshape(nx, ny)
    outcomes = np.array([r.outcome for r in table.results]).reshape(nx, ny)
    walked = com_mm[np.isfinite(com_mm)]
    norm: colors.Normalize | None = None
    if len(walked):
        lo, hi = float(walked.min()), float(walked.max())
        if lo > 0 and hi / lo > LOG_SCALE_RATIO:
            norm = colors.LogNorm(lo, hi)
        else:
            norm = colors.Normalize(lo, hi if hi > lo else lo + 1e-9)
    if len(table.axes) == 1:
        line_ax, ax = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
        ok = np.isfinite(com_mm[:, 0])
        line_ax.plot(np.array(xs)[ok], com_mm[ok, 0], "o-", color="#2a6ee6")
        line_ax.set_ylabel("CoM RMS error [mm]\n(walked points)")
        line_ax.grid(True, alpha=0.3)
        line_ax.set_ylim(bottom=0)
    else:
        ax = fig.subplots()
    xe, ye = _edges(xs), _edges(ys)
    mesh = None
    if norm is not None:
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(com_mm.T), cmap=WALKED_CMAP,
                             norm=norm, edgecolors="white", linewidth=0.5)
    present = []
    for i, j in itertools.product(range(nx), range(ny)):
        outcome = str(outcomes[i, j])
        if outcome == "walked":
            continue
        face, hatch, _text = OUTCOME_STYLE[outcome]
        if outcome not in present:
            present.append(outcome)
        ax.add_patch(Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j],
                               facecolor=face, hatch=hatch, edgecolor="#7f7f7f",
                               linewidth=0.5))
    if nx * ny <= ANNOTATE_MAX_CELLS and max(nx, ny) <= ANNOTATE_MAX_PER_AXIS:
        for i, j in itertools.product(range(nx), range(ny)):
            outcome = str(outcomes[i, j])
            if outcome == "walked":
                shade = norm(com_mm[i, j]) if norm is not None else 0.0
                text, color = f"{com_mm[i, j]:.3g}", "black" if shade > 0.6 else "white"
            else:
                text, color = OUTCOME_STYLE[outcome][2], "black"
            # in the cell's lower part: a mark at the cell's centre leaves it readable
            y_text = ye[j] + ANNOTATION_HEIGHT * (ye[j + 1] - ye[j])
            ax.text(xs[i], y_text, text, ha="center", va="center", fontsize=8, color=color,
                    bbox=None if outcome == "walked" else
                    dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none",
                         alpha=0.8))
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.set_xlabel(table.axes[0].label)
    _ticks(ax.xaxis, xs)
    if len(table.axes) == 2:
        ax.set_ylabel(table.axes[1].label)
        _ticks(ax.yaxis, ys)
    else:
        ax.set_yticks([])
        ax.set_ylabel("outcome")
    handles: list[Any] = [Patch(facecolor=OUTCOME_STYLE[o][0], hatch=OUTCOME_STYLE[o][1],
                                edgecolor="#7f7f7f", label=o) for o in present]
    if mark is not None and all(n in mark for n in table.names):
        mx = mark[table.names[0]]
        my = mark[table.names[1]] if len(table.axes) == 2 else 0.0
        inside = xe[0] <= mx <= xe[-1] and ye[0] <= my <= ye[-1]
        label = mark_label + ("" if inside else " (off the map)")
        if inside:
            ax.plot([mx], [my], **MARK_STYLE)
            if len(table.axes) == 1:
                line_ax.axvline(mx, color="black", linestyle="--", linewidth=1)
        handles.append(Line2D([], [], label=label, **MARK_STYLE))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles),
                   fontsize=8, frameon=False)
    if mesh is not None:
        bar = fig.colorbar(mesh, ax=ax if len(table.axes) == 2 else [line_ax, ax],
                           label="CoM RMS error [mm] (walked points)", shrink=0.9)
        if isinstance(norm, colors.LogNorm):  # 1, 2, 5, 10, 20 ..., not 2 x 10^0
            bar.ax.yaxis.set_major_locator(ticker.LogLocator(subs=LOG_TICKS))
            bar.ax.yaxis.set_minor_locator(ticker.NullLocator())
            bar.ax.yaxis.set_major_formatter(ticker.StrMethodFormatter("{x:g}"))
    counts = table.counts()
    summary = ", ".join(f"{counts[o]} {o}" for o in OUTCOMES if counts[o])
    fig.suptitle(f"{title + ': ' if title else ''}{len(table.results)} points, {summary}",
                 fontsize=10)
    return fig


def save_map(table: SweepTable, path: Path, mark: Mapping[str, float] | None = None,
             mark_label: str = "", title: str = "") -> None:
    render_map(table, mark, mark_label, title).savefig(path, dpi=MAP_DPI)


def map_image(table: SweepTable, mark: Mapping[str, float] | None = None,
              mark_label: str = "", title: str = "",
              size_in: tuple[float, float] = MAP_FIGURE_SIZE_IN,
              dpi: float = MAP_DPI) -> np.ndarray:
    """The map as an RGB image, (height, width, 3) uint8 (the app shows it)."""
    import numpy as np

    fig = render_map(table, mark, mark_label, title, size_in)
    fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]


# ---------------------------------------------------------------------------- the command
class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise ParameterError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="python -m walking.sweep", allow_abbrev=False,
        description="A stability map: run a grid of walks (one or two parameters swept) in "
                    "parallel and write sweep.csv, sweep.json and sweep.png.",
        epilog="Every other flag is python -m walking's (--preset, --distance, --t-dsp, "
               "..., --max-time, --no-feasibility; see python -m walking --help): they set "
               "the base that each point changes. Exit codes: 0 the sweep ran (whatever "
               "its points did), 2 bad input.")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                        help="a swept float parameter (WalkParams name, e.g. step_length="
                             "0.03:0.07:5); once or twice")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_workers, default=None, metavar="N",
                       help=f"worker processes (default: os.cpu_count(), "
                            f"{os.cpu_count()} here)")
    where.add_argument("--dask-scheduler", default=None, metavar="ADDRESS",
                       help="run the points on this dask.distributed scheduler (e.g. "
                            "tcp://127.0.0.1:8786) instead of local processes")
    parser.add_argument("--out", type=Path, required=True,
                        help="directory for sweep.csv, sweep.json and sweep.png")
    return parser


def _workers(text: str) -> int:
    if not text.strip().isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 1")
    return int(text)


@dataclass(frozen=True)
class SweepSetup:
    """What the command line asks for, validated."""

    preset: str
    base: WalkParams
    axes: tuple[Axis, ...]
    points: tuple[Point, ...]
    workers: int
    dask_scheduler: str | None
    out: Path


def parse_command(argv: Sequence[str]) -> SweepSetup:
    """The sweep's flags and `python -m walking`'s, validated; every point built.
    Raises ParameterError (one line), or SystemExit from the walk flags' parser (it has
    printed its line)."""
    from walking import cli

    args, rest = build_parser().parse_known_args(list(argv))
    axes = parse_grid(args.param)
    # Bad walk flags: its parser prints its one line and exits with EXIT_USAGE.
    walk_args = cli.build_parser().parse_args(rest)
    for a in axes:
        if getattr(walk_args, a.name) is not None:
            raise ParameterError(f"{cli.flag_name(a.name)}: {a.name} is swept (--param); "
                                 "leave its flag out")
    base = cli.params_from_args(walk_args)
    max_time = walk_args.max_time
    if max_time is not None and not 0 < max_time <= MAX_TIME_LIMIT_S:
        raise ParameterError(f"--max-time: {max_time} is outside (0, {MAX_TIME_LIMIT_S:g}] s")
    points = grid_points(base, axes, max_time, not walk_args.no_feasibility)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    return SweepSetup(walk_args.preset, base, axes, tuple(points), workers,
                      args.dask_scheduler, args.out)


def run_sweep(setup: SweepSetup, progress: ResultCallback | None = None) -> SweepTable:
    """Run every point of `setup` (local processes or its dask scheduler)."""
    if setup.dask_scheduler is not None:
        client = connect_dask(setup.dask_scheduler)
        try:
            results = run_dask(setup.points, client, progress)
        finally:
            client.close()
    else:
        results = run_local(setup.points, setup.workers, progress)
    return SweepTable(setup.axes, tuple(results))


def write_outputs(setup: SweepSetup, table: SweepTable, wall_time_s: float,
                  argv: Sequence[str]) -> None:
    out = setup.out
    out.mkdir(parents=True, exist_ok=True)
    write_sweep_csv(table, out / "sweep.csv")
    base_point = {a.name: float(getattr(setup.base, a.name)) for a in setup.axes}
    meta = {
        "command": ["python", "-m", "walking.sweep", *argv],
        "preset": setup.preset,
        "axes": {a.name: {"values": list(a.values), "unit": a.unit} for a in setup.axes},
        "base_point": base_point,
        "points": len(table.results),
        "outcomes": dict(table.counts()),
        "workers": None if setup.dask_scheduler else min(setup.workers, len(setup.points)),
        "dask_scheduler": setup.dask_scheduler,
        "wall_time_s": wall_time_s,
        "columns": CSV_COLUMNS_DOC,
        "base_parameters": setup.base.to_dict(),
    }
    (out / "sweep.json").write_text(json.dumps(meta, indent=2) + "\n")
    save_map(table, out / "sweep.png", base_point, f"preset {setup.preset}",
             map_title(setup.preset, setup.base, setup.axes))


def map_title(preset_name: str, base: WalkParams, axes: Sequence[Axis]) -> str:
    """The preset and what the base changes of it, besides the swept parameters:
    "classroom, distance 0.2 m"."""
    from walking.presets import PRESETS

    swept = {a.name for a in axes}
    original = PRESETS.get(preset_name)
    changes = []
    for f in dataclasses.fields(base):
        value = getattr(base, f.name)
        if f.name in swept or original is None or value == getattr(original, f.name):
            continue
        unit = f.metadata.get("unit", "")
        shown = f"{value:g}" if isinstance(value, float) else str(value)
        changes.append(f"{f.name} {shown}{' ' + unit if unit else ''}")
    return ", ".join([preset_name, *changes])


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        setup = parse_command(argv)
        if setup.dask_scheduler is not None:
            connect_dask(setup.dask_scheduler).close()  # fail before any walk runs
    except SystemExit as exit_:  # --help, or python -m walking's parser on a bad flag
        return int(exit_.code or 0)
    except (ParameterError, DaskUnavailable) as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_USAGE
    where = (f"dask scheduler {setup.dask_scheduler}" if setup.dask_scheduler else
             f"{min(setup.workers, len(setup.points))} worker process(es)")
    print(f"sweep: {len(setup.points)} points of preset {setup.preset} "
          f"({' x '.join(f'{a.name} {len(a.values)}' for a in setup.axes)}) on {where}")
    start = time.perf_counter()
    try:
        table = run_sweep(setup, Progress(len(setup.points)))
    except KeyboardInterrupt:
        sys.stderr.write("\ninterrupted: nothing written\n")
        return EXIT_INTERRUPTED
    wall = time.perf_counter() - start
    write_outputs(setup, table, wall, argv)
    counts = table.counts()
    print(f"sweep: {', '.join(f'{counts[o]} {o}' for o in OUTCOMES if counts[o])} in "
          f"{wall:.1f} s; results in {setup.out}/ (sweep.csv, sweep.json, sweep.png)")
    return EXIT_OK


if __name__ == "__main__":
    # Run through the package's own module object, not __main__: the worker processes
    # and dask pickle run_point by its name, walking.sweep.run_point.
    from walking.sweep import main as _main

    sys.exit(_main())

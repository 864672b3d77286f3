"""The stability map's table: one row per walk of the grid, sweep.csv written and read.

A row holds what `walking.report.compute_metrics` (the function behind metrics.json) says
of the point's walk (CSV_COLUMNS_DOC). This module loads neither the simulator nor
matplotlib: the app's server reads maps with it and must stay free of DART.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sweep.grid import MAX_SWEPT, Axis
from walking.errors import ParameterError, WalkingError
from walking.params import param_field, validate_value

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

"""`python -m walking.sweep`: a stability map, one or two parameters swept over a grid.

    python -m walking.sweep --preset classroom --distance 0.2 \\
        --param step_length=0.03:0.07:5 --param t_ssp=0.3:0.7:5 --out runs/map

Every point of the grid is the walk `python -m walking` would run with the same flags and
the swept values (`--step-length 0.04 --t-ssp 0.5`): the base is built by the walk's own
flags (cli.flags) from every flag that is not the sweep's own, and each point's figures
come from `walking.report.compute_metrics`, the function behind `metrics.json`. The points
run in parallel worker processes (`--workers`, default one per core), each building its
own `Walker`, or on a dask.distributed cluster (`--dask-scheduler ADDRESS`). The grid's
grammar is sweep.grid's; bad grammar, and a point that is not a valid parameter set,
print one line and exit with code 2 before any walk runs.

Writes to --out: `sweep.csv` (one row per point, columns in sweep.table.CSV_COLUMNS_DOC),
`sweep.json` (the command, the base parameters, the grid, the sweep's wall time) and
`sweep.png` (the map: walked points coloured by their CoM RMS error, the others marked by
outcome, the base point starred). A point whose run raised is recorded as outcome
`error` with the exception in `reason`; the sweep goes on.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

from cli import flags
from sweep.grid import Axis, Point, grid_points, parse_grid
from sweep.run import DaskUnavailable, Progress, ResultCallback, connect_dask, run_dask, run_local
from sweep.stability_map import save_map
from sweep.table import CSV_COLUMNS_DOC, OUTCOMES, SweepTable, write_sweep_csv
from walking.errors import ParameterError
from walking.params import WalkParams

EXIT_OK = 0
EXIT_USAGE = flags.EXIT_USAGE  # bad input: one line on stderr, as `python -m walking`
EXIT_INTERRUPTED = 130  # Ctrl+C: the shell's 128 + SIGINT
# The sweep's own flags; every other flag goes to `python -m walking`'s parser.
OWN_FLAGS = ("--param", "--workers", "--out", "--dask-scheduler")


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
    args, rest = build_parser().parse_known_args(list(argv))
    axes = parse_grid(args.param)
    # Bad walk flags: its parser prints its one line and exits with EXIT_USAGE.
    walk_args = flags.build_parser().parse_args(rest)
    for a in axes:
        if getattr(walk_args, a.name) is not None:
            raise ParameterError(f"{flags.flag_name(a.name)}: {a.name} is swept (--param); "
                                 "leave its flag out")
    base = flags.params_from_args(walk_args)
    max_time = walk_args.max_time
    flags.check_max_time(max_time)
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

"""`python -m walking`: one headless walk, results written to --out.

Every WalkParams field is a flag (`step_length` -> `--step-length`); a preset is applied
first and explicit flags override it. A bad value prints one line naming the flag and
its range and exits with code 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import fields
from pathlib import Path
from typing import NoReturn

from walking.errors import ParameterError
from walking.params import WalkParams
from walking.presets import PRESETS, preset

EXIT_USAGE = 2


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def flag_name(field_name: str) -> str:
    return "--" + field_name.replace("_", "-")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(prog="python -m walking",
                            description="iCub walking headless: run one walk, write results.")
    parser.add_argument("--preset", default="seed-feasible", choices=sorted(PRESETS),
                        help="parameter set to start from (default: seed-feasible)")
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for metrics.json, trajectory.csv and plots")
    parser.add_argument("--max-time", type=float, default=None,
                        help="stop after this much simulated time [s] (default: plan + 3 s)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-feasibility", action="store_true",
                        help="skip the inverse-dynamics feasibility check before the walk")
    groups: dict[str, argparse._ArgumentGroup] = {}
    for f in fields(WalkParams):
        meta = f.metadata
        group = groups.setdefault(meta["group"], parser.add_argument_group(meta["group"]))
        unit = f" [{meta['unit']}]" if meta["unit"] else ""
        when = "next tick" if meta["live"] else "next step"
        if meta["kind"] == "float":
            group.add_argument(flag_name(f.name), type=float, default=None, metavar="X",
                               help=f"{meta['help']}{unit}; range [{meta['lo']:g}, "
                                    f"{meta['hi']:g}] (app: applies {when})")
        elif meta["kind"] == "choice":
            group.add_argument(flag_name(f.name), choices=meta["choices"], default=None,
                               help=meta["help"])
        else:
            group.add_argument(flag_name(f.name), action=argparse.BooleanOptionalAction,
                               default=None, help=meta["help"])
    return parser


def params_from_args(args: argparse.Namespace) -> WalkParams:
    base = preset(args.preset)
    changes = {f.name: getattr(args, f.name) for f in fields(WalkParams)
               if getattr(args, f.name) is not None}
    try:
        return base.replace(**changes)
    except ParameterError as err:
        name = str(err).split(" ", 1)[0]
        raise ParameterError(f"{flag_name(name)}: {err}") from None


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        params = params_from_args(args)
    except ParameterError as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_USAGE
    if args.max_time is not None and not 0 < args.max_time <= 600:
        sys.stderr.write(f"error: --max-time: {args.max_time} is outside (0, 600] s\n")
        return EXIT_USAGE
    # Imported here so that --help and bad flags answer without loading the simulator.
    from walking import report
    from walking.feasibility import check_feasibility
    from walking.walker import Walker

    feasibility = None
    if not args.no_feasibility:
        feasibility = check_feasibility(params)
        print(feasibility.summary())
    walker = Walker(params)
    start = time.perf_counter()
    walker.run(args.max_time)
    wall = time.perf_counter() - start
    metrics = report.compute_metrics(walker, wall, feasibility)
    status = (f"FELL at t = {walker.fall_time_s:.3f} s ({walker.fall_reason})" if walker.fell
              else "walked and ended standing" if walker.finished else "stopped (time limit)")
    print(f"preset {args.preset}: {status}")
    print(f"  steps {metrics['steps_completed']}/{metrics['steps_planned']}, "
          f"CoM travel {metrics['distance_walked_m']:.3f} m, sim {metrics['sim_time_s']:.2f} s, "
          f"wall {wall:.2f} s, real-time factor {metrics['real_time_factor']:.2f}")
    print(f"  CoM RMS error {metrics['com_rms_error_m'] * 1000:.1f} mm, "
          f"swing-foot RMS error L {metrics['lfoot_swing_rms_error_m'] * 1000:.1f} mm / "
          f"R {metrics['rfoot_swing_rms_error_m'] * 1000:.1f} mm")
    print(f"  QP solve median {metrics['qp_solve_us_median']:.0f} us, p99 "
          f"{metrics['qp_solve_us_p99']:.0f} us, failures {metrics['qp_failures']}")
    if args.out is not None:
        out = args.out
        out.mkdir(parents=True, exist_ok=True)
        report.write_metrics(metrics, out / "metrics.json")
        report.write_csv(walker, out / "trajectory.csv")
        if not args.no_plots:
            report.write_plots(walker, out)
        print(f"  results in {out}/")
    return 0

"""The flags of one walk, shared by `python -m walking` and `python -m walking.sweep`.

Every WalkParams field is a flag (`step_length` -> `--step-length`); a preset is applied
first and explicit flags override it. A bad value prints one line naming the flag and
its range and exits with code EXIT_USAGE.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from pathlib import Path
from typing import NoReturn

from walking.errors import ParameterError
from walking.params import WalkParams
from walking.presets import PRESETS, preset
from walking.push_spec import PUSH_SPEC_FORMAT, PushSpec

EXIT_USAGE = 2
DEFAULT_PRESET = "seed-feasible"
MAX_TIME_LIMIT_S = 600.0  # --max-time's upper bound [s]
EPILOG = ("exit codes: 0 walked (standing at the end), 2 bad input, 3 fell, 4 fault (the "
          "controller stopped the walk, or it had not ended 3 s after its plan), 5 stopped "
          "by --max-time before the walk ended. metrics.json's \"outcome\" says the same.")


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line on stderr and exit code EXIT_USAGE."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def flag_name(field_name: str) -> str:
    return "--" + field_name.replace("_", "-")


def push_spec(text: str) -> PushSpec:
    """--push's argparse type (walking.push_spec)."""
    try:
        return PushSpec.parse(text)
    except ParameterError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def build_parser() -> argparse.ArgumentParser:
    """`python -m walking`'s parser: the run's own flags, then one per WalkParams field."""
    parser = OneLineParser(prog="python -m walking",
                           description="iCub walking headless: run one walk, write results.",
                           epilog=EPILOG)
    parser.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                        help=f"parameter set to start from (default: {DEFAULT_PRESET})")
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for metrics.json, trajectory.csv, joints.csv and "
                             "plots")
    parser.add_argument("--max-time", type=float, default=None,
                        help="stop after this much simulated time [s] (default: plan + 3 s)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-replay", action="store_true",
                        help="skip replay.html (the walk to play in a browser, offline)")
    parser.add_argument("--no-feasibility", action="store_true",
                        help="skip the inverse-dynamics feasibility check before the walk")
    parser.add_argument("--push", type=push_spec, action="append", default=[],
                        metavar=PUSH_SPEC_FORMAT,
                        help="push the pelvis at sim time AT_S [s] with IMPULSE_NS [N s] "
                             "(spread over walking.params.PUSH_DURATION_S) toward "
                             "DIRECTION_DEG in the world's ground plane (0 = +x, 90 = +y); "
                             "repeatable")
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
    """The preset of `args` with every parameter flag given applied. Raises
    ParameterError naming the flag."""
    base = preset(args.preset)
    changes = {f.name: getattr(args, f.name) for f in fields(WalkParams)
               if getattr(args, f.name) is not None}
    try:
        return base.replace(**changes)
    except ParameterError as err:
        name = str(err).split(" ", 1)[0]
        raise ParameterError(f"{flag_name(name)}: {err}") from None


def check_max_time(max_time_s: float | None) -> None:
    """Raise ParameterError unless --max-time is unset or in (0, MAX_TIME_LIMIT_S]."""
    if max_time_s is not None and not 0 < max_time_s <= MAX_TIME_LIMIT_S:
        raise ParameterError(f"--max-time: {max_time_s} is outside (0, "
                             f"{MAX_TIME_LIMIT_S:g}] s")

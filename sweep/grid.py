"""The stability map's grid: one or two swept parameters and the walks they make.

A swept parameter is `NAME=START:STOP:COUNT`: COUNT evenly spaced values from START to
STOP (both included; COUNT 1 needs START = STOP), NAME a float field of
`walking.params.WalkParams`. Values are rounded to VALUE_DIGITS significant digits, so
the CSV's `0.045` is exactly the float that `--step-length 0.045` gives. Bad grammar, and
a point that is not a valid parameter set, raise ParameterError with a one-line message.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from walking.errors import ParameterError
from walking.params import WalkParams, param_field

MAX_SWEPT = 2  # a map has two axes
MAX_POINTS = 10_000  # a typo in COUNT must not start a week of walks
VALUE_DIGITS = 12  # grid values are rounded to this many significant digits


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

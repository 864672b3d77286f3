"""What an exercise is, what its check returns, and what an answer is.

An exercise (`Exercise`) is a statement and a check function. Its answer is either a
gait (`ANSWER_GAIT`: WalkParams, given as NAME=VALUE changes to the exercise's starting
values, or the app's sliders) or a Python file (`ANSWER_FILE`: its path; the file defines
the function the statement names). The check runs what the exercise needs (a walk in
DART, the feasibility check, a sweep of a few points) and returns a `CheckResult`: every
number it judged (`Measured`) and the verdict. An answer that is not what the exercise
asks for raises `BadAnswer`, whose message is one line saying what is missing.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from walking.errors import ParameterError, WalkingError
from walking.params import WalkParams, clamp_value, param_field
from walking.presets import PRESETS

ANSWER_GAIT = "gait"  # the answer is a WalkParams (NAME=VALUE changes, or the sliders)
ANSWER_FILE = "file"  # the answer is the path of a Python file
ANSWER_KINDS = (ANSWER_GAIT, ANSWER_FILE)

TEXT_WIDTH = 88  # `show` wraps the statement at this width
Progress = Callable[[str], None]  # a check says what it is doing now (the app shows it)


class BadAnswer(WalkingError):
    """The answer is not what the exercise asks for (one line: what is missing)."""


@dataclass(frozen=True)
class Measured:
    """One number a check judged: what it is, its value, and what the exercise needs.

    `passed` is None for a number shown for information only (not judged)."""

    name: str
    value: float | str
    unit: str
    needs: str
    passed: bool | None

    def line(self) -> str:
        mark = {True: "ok  ", False: "FAIL", None: "    "}[self.passed]
        if isinstance(self.value, float):
            shown = "nan" if math.isnan(self.value) else f"{self.value:.4g}"
        else:
            shown = str(self.value)
        unit = f" {self.unit}" if self.unit else ""
        needs = f"  (needs {self.needs})" if self.needs else ""
        return f"  [{mark}] {self.name}: {shown}{unit}{needs}"

    def to_dict(self) -> dict[str, Any]:
        return dict(name=self.name, value=self.value, unit=self.unit, needs=self.needs,
                    passed=self.passed)


def at_most(name: str, value: float, limit: float, unit: str = "") -> Measured:
    return Measured(name, float(value), unit, f"<= {limit:g}{' ' + unit if unit else ''}",
                    bool(value <= limit))


def at_least(name: str, value: float, limit: float, unit: str = "") -> Measured:
    return Measured(name, float(value), unit, f">= {limit:g}{' ' + unit if unit else ''}",
                    bool(value >= limit))


def equals(name: str, value: Any, wanted: Any) -> Measured:
    return Measured(name, value, "", f"{wanted}", bool(value == wanted))


def shown(name: str, value: float | str, unit: str = "") -> Measured:
    """A number shown beside the judged ones (not judged)."""
    return Measured(name, float(value) if not isinstance(value, str) else value, unit, "",
                    None)


@dataclass
class CheckResult:
    """What a check measured and its verdict: PASS when every judged number passes and
    nothing the check needed was skipped (`skipped` says what was not run, and why)."""

    exercise_id: str
    measured: list[Measured] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        judged = [m for m in self.measured if m.passed is not None]
        return bool(judged) and all(m.passed for m in judged) and not self.skipped

    @property
    def failing(self) -> bool:
        """Something judged has failed already (a check stops running more then)."""
        return any(m.passed is False for m in self.measured)

    def add(self, *measured: Measured) -> CheckResult:
        self.measured.extend(measured)
        return self

    def skip(self, what: str) -> CheckResult:
        self.skipped.append(what)
        return self

    def text(self) -> str:
        lines = [f"{self.exercise_id}: what the check measured"]
        lines += [m.line() for m in self.measured]
        lines += [f"  [    ] not run: {s}" for s in self.skipped]
        lines.append("PASS" if self.passed else "FAIL")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return dict(exercise=self.exercise_id, passed=self.passed,
                    measured=[m.to_dict() for m in self.measured], skipped=self.skipped)


@dataclass(frozen=True)
class Exercise:
    """One exercise: a statement and a check.

    Args:
        id: short name (`python -m walking.exercises check ID`).
        number: its place in the course (the list is sorted by it).
        title: one line.
        concept: the concept it teaches, in a few words.
        statement: what to do, what to hand in, which tab or flag helps (plain text, a
            blank line between paragraphs; the app shows it as markdown).
        answer: ANSWER_GAIT or ANSWER_FILE.
        check: answer -> CheckResult; the answer is a WalkParams (ANSWER_GAIT) or a path
            (ANSWER_FILE); raises BadAnswer for an answer that is not what is asked.
        start_preset: a gait exercise's starting values: this preset (walking.presets)
            with `start_changes`; the answer's NAME=VALUE change them. "" for a file
            exercise.
        template: a file exercise's starting file (the statement shows it).
    """

    id: str
    number: int
    title: str
    concept: str
    statement: str
    answer: str
    check: Callable[..., CheckResult]
    start_preset: str = ""
    start_changes: dict[str, Any] = field(default_factory=dict)
    template: str = ""

    def __post_init__(self) -> None:
        if self.answer not in ANSWER_KINDS:
            raise ValueError(f"exercise {self.id!r}: answer {self.answer!r}, expected one of "
                             f"{list(ANSWER_KINDS)}")
        if (self.answer == ANSWER_GAIT) != bool(self.start_preset):
            raise ValueError(f"exercise {self.id!r}: a gait exercise needs its starting "
                             "preset (start_preset), a file exercise none")
        if self.start_preset and self.start_preset not in PRESETS:
            raise ValueError(f"exercise {self.id!r}: start_preset {self.start_preset!r} is "
                             f"not one of {sorted(PRESETS)}")

    @property
    def start(self) -> WalkParams | None:
        """A gait exercise's starting values (None for a file exercise)."""
        if not self.start_preset:
            return None
        return PRESETS[self.start_preset].replace(**self.start_changes)

    def paragraphs(self) -> list[str]:
        """The statement's paragraphs, each on one line."""
        return [" ".join(p.split()) for p in self.statement.strip().split("\n\n")]

    def text(self) -> str:
        """The statement as `show` prints it."""
        how = ("Hand in: a gait. Headless: python -m walking.exercises check "
               f"{self.id} NAME=VALUE ... (changes to the starting values below; --preset "
               "NAME starts from a preset instead). In the app: the sliders' gait, or "
               "NAME=VALUE in the Exercises tab's answer field."
               if self.answer == ANSWER_GAIT else
               f"Hand in: a Python file. Headless: python -m walking.exercises check "
               f"{self.id} path/to/hand_in.py. In the app: the file's path in the "
               "Exercises tab's answer field.")
        parts = [f"{self.number}. {self.title}  [{self.id}: {self.concept}]"]
        for paragraph in [*self.paragraphs(), how]:
            parts += ["", textwrap.fill(paragraph, TEXT_WIDTH)]
        if self.start_preset:
            parts += ["", textwrap.fill(f"Starting values: {self.starting_values_text()}",
                                        TEXT_WIDTH)]
        if self.template:
            parts += ["", "Starting file:", "", self.template.rstrip()]
        return "\n".join(parts)


    def starting_values_text(self) -> str:
        """The starting values in words: the preset and the changes to it."""
        changes = " ".join(f"{k}={v}" for k, v in self.start_changes.items())
        return f"the preset {self.start_preset}" + (f" with {changes}" if changes else "")


def parse_changes(words: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """NAME=VALUE words -> {name: value} of WalkParams fields, typed by the field.

    Raises:
        BadAnswer: a word that is not NAME=VALUE, an unknown name, a value of the wrong
            type or out of range (the message says which).
    """
    changes: dict[str, Any] = {}
    for word in words:
        name, sep, text = word.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or not name:
            raise BadAnswer(f"answer {word!r}: expected NAME=VALUE (a parameter of "
                            "python -m walking --help, e.g. t_dsp=0.5)")
        try:
            f = param_field(name)
        except ParameterError as err:
            raise BadAnswer(str(err)) from None
        kind = f.metadata["kind"]
        text = text.strip()
        value: Any = text
        if kind == "float":
            try:
                value = float(text)
            except ValueError:
                raise BadAnswer(f"answer {word!r}: {name} needs a number") from None
        elif kind == "bool":
            if text.lower() not in ("true", "false", "1", "0", "on", "off"):
                raise BadAnswer(f"answer {word!r}: {name} needs true or false")
            value = text.lower() in ("true", "1", "on")
        try:
            value, notice = clamp_value(name, value)
        except ParameterError as err:
            raise BadAnswer(f"answer {word!r}: {err}") from None
        if notice:
            raise BadAnswer(f"answer {word!r}: {name} is outside its range "
                            f"[{f.metadata['lo']:g}, {f.metadata['hi']:g}]")
        changes[name] = value
    return changes


def gait_answer(start: WalkParams, words: list[str] | tuple[str, ...]) -> WalkParams:
    """The starting values with the NAME=VALUE changes of `words` (BadAnswer if they do
    not make a valid gait)."""
    try:
        return start.replace(**parse_changes(words))
    except ParameterError as err:
        raise BadAnswer(f"answer: {err}") from None

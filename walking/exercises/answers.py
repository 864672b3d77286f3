"""Answer files: a Python file that defines the function an exercise names. Loading one
runs the file (as `python file.py` would, but with its own module name); anything that is
not what the exercise asks for is a BadAnswer in one line."""

from __future__ import annotations

import importlib.util
import itertools
import traceback
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from walking.exercises.core import BadAnswer

_counter = itertools.count()


def load_answer_file(path: str | Path) -> ModuleType:
    """Run the answer file at `path` and return it as a module."""
    file = Path(path).expanduser()
    if file.suffix != ".py":
        raise BadAnswer(f"{file}: an answer file is a Python file (.py)")
    if not file.is_file():
        raise BadAnswer(f"{file}: no such file")
    spec = importlib.util.spec_from_file_location(f"_exercise_answer_{next(_counter)}", file)
    if spec is None or spec.loader is None:
        raise BadAnswer(f"{file}: cannot be read as a Python file")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as err:  # noqa: BLE001 -- the student's file failed to run
        where = traceback.extract_tb(err.__traceback__)
        line = next((f" (line {frame.lineno})" for frame in reversed(where)
                     if frame.filename == str(file)), "")
        if isinstance(err, SyntaxError):
            line = f" (line {err.lineno})"
        raise BadAnswer(f"{file.name} does not run{line}: {type(err).__name__}: {err}") \
            from None
    return module


def answer_function(path: str | Path, name: str, signature: str) -> Callable[..., Any]:
    """The function `name` the answer file defines (`signature` is how the statement
    writes it, e.g. "make_task(robot)")."""
    module = load_answer_file(path)
    fn = getattr(module, name, None)
    if not callable(fn):
        raise BadAnswer(f"{Path(path).name} defines no {signature}")
    return fn


def made(path: str | Path, fn: Callable[..., Any], signature: str, wanted: type,
         *args: Any) -> Any:
    """`fn(*args)`, checked to be a `wanted` (BadAnswer otherwise)."""
    try:
        value = fn(*args)
    except Exception as err:  # noqa: BLE001 -- the student's function failed
        raise BadAnswer(f"{Path(path).name}: {signature} failed: {type(err).__name__}: "
                        f"{err}") from None
    if not isinstance(value, wanted):
        raise BadAnswer(f"{Path(path).name}: {signature} returned "
                        f"{type(value).__name__}, not a {wanted.__module__}."
                        f"{wanted.__qualname__}")
    return value

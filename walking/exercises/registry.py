"""Every exercise of this folder: the modules named ex_NN_<name>.py, each defining
EXERCISE, sorted by their number (a teacher's new file is found like the others)."""

from __future__ import annotations

import functools
import importlib
import importlib.util
import re
from pathlib import Path

from walking.exercises.core import BadAnswer, Exercise

MODULE_NAME = re.compile(r"ex_\d+_\w+\.py$")
FOLDER = Path(__file__).resolve().parent


def exercises_in(folder: Path, package: str | None = None) -> tuple[Exercise, ...]:
    """The exercises of the ex_NN_<name>.py files in `folder`, in course order (imported
    as `package`.<name> when given, else each from its path). A module that defines no
    EXERCISE, or two that share an id or a number, is an error naming the file."""
    found: list[Exercise] = []
    for path in sorted(folder.iterdir()):
        if not MODULE_NAME.match(path.name):
            continue
        if package is not None:
            module = importlib.import_module(f"{package}.{path.stem}")
        else:
            spec = importlib.util.spec_from_file_location(f"_exercise_{path.stem}", path)
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        ex = getattr(module, "EXERCISE", None)
        if not isinstance(ex, Exercise):
            raise TypeError(f"{path} defines no EXERCISE (a walking.exercises.core.Exercise)")
        for other in found:
            if other.id == ex.id or other.number == ex.number:
                raise ValueError(f"{path}: exercise {ex.id!r} (number {ex.number}) clashes "
                                 f"with {other.id!r} (number {other.number})")
        found.append(ex)
    return tuple(sorted(found, key=lambda e: e.number))


@functools.lru_cache(maxsize=1)
def all_exercises() -> tuple[Exercise, ...]:
    """This folder's exercises, in course order."""
    return exercises_in(FOLDER, "walking.exercises")


def exercise(exercise_id: str) -> Exercise:
    """The exercise `exercise_id` (BadAnswer listing the ids if there is none)."""
    for ex in all_exercises():
        if ex.id == exercise_id:
            return ex
    raise BadAnswer(f"no exercise {exercise_id!r}; there are: "
                    f"{', '.join(e.id for e in all_exercises())}")

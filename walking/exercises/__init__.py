"""Exercises a class can do, each checked against the physics (python -m walking.exercises).

One module per exercise in this folder, named `ex_NN_<name>.py`, defining `EXERCISE`
(a `walking.exercises.core.Exercise`: a statement and a check function). The registry
(`walking.exercises.registry`) finds every such module, so a teacher adds an exercise by
adding one file; it then appears in `list`, `show`, `check` and the app's Exercises tab.
Shared measurements (a walk and what DART's state says of it, answer files) live in
`walking.exercises.runs` and `walking.exercises.answers`. Reference solutions are not
here: they are in tests/test_exercises.py.
"""

from walking.exercises.core import (
    ANSWER_FILE,
    ANSWER_GAIT,
    BadAnswer,
    CheckResult,
    Exercise,
    Measured,
)
from walking.exercises.registry import all_exercises, exercise

__all__ = ["ANSWER_FILE", "ANSWER_GAIT", "BadAnswer", "CheckResult", "Exercise", "Measured",
           "all_exercises", "exercise"]

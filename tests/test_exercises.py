"""The exercises (walking.exercises) and their command line: each check passes on a
reference answer (the answers live here and in tests/exercise_answers/, not in the
exercises' folder) and fails on the starting values and on a plausible wrong answer;
non-answers exit with code 2 and one line saying what is missing.

Checks run real walks and feasibility checks, so each answer is checked once: where an
answer fails on its stated requirements the check stops before walking (it says so)."""

from __future__ import annotations

import json
import pathlib

import pytest

from cli.exercises import EXIT_BAD_INPUT, EXIT_FAIL, EXIT_PASS, main
from walking.exercises import ANSWER_GAIT, all_exercises, exercise
from walking.exercises.core import BadAnswer, gait_answer
from walking.presets import PRESETS

ANSWERS = pathlib.Path(__file__).resolve().parent / "exercise_answers"

# Reference answers of the gait exercises: NAME=VALUE changes to the starting values
# (or to a preset, "--preset NAME" first).
RIGHT = {
    "com-offset": ["spread=0.05", "offset=0.01"],
    "dsp-timing": ["t_dsp=0.5", "spread=0.05", "offset=0.027", "com_height=0.40"],
    "friction": ["mu=0.1", "t_dsp=1.0"],
    "swing-rules": ["t_ssp=0.3", "step_length=0.07", "swing_height=0.02"],
    # seed-feasible's own weights and gains on the exercise's 0.3 s gait
    "weights": [f"{name}={getattr(PRESETS['seed-feasible'], name)}" for name in (
        "w_com_stand", "w_com_dsp", "w_com_ssp", "w_foot_stand", "w_foot_dsp",
        "w_foot_swing", "w_foot_stance", "w_pelvis", "kp_foot")],
    "limits": ["--preset", "seed-feasible", "t_dsp=0.2", "t_ssp=0.2"],
    "capture-point": ["spread=0.09"],  # the next foot lands out under the capture point
    "preview-horizon": ["preview_horizon=0.8"],
}
# Plausible wrong answers, and what is wrong with them.
WRONG = {
    "com-offset": ["offset=0.01"],  # inside the foot, but it sways 100 mm
    "dsp-timing": ["t_dsp=0.5"],  # quicker, and nothing else moved: the ZMP leaves the feet
    "friction": ["mu=0.1", "cone=outer", "t_dsp=1.0"],  # outer: edges at mu sqrt 2
    "swing-rules": ["t_ssp=0.3", "step_length=0.07", "swing_height=0.02",
                    "swing_rule=finite-difference"],  # 8 D / T^2 instead of 6 D / T^2
    "weights": ["--preset", "seed-feasible"],  # the preset: its gait is not the exercise's
    "limits": ["torque_limits=false"],  # the method's gait on motors without limits
    "capture-point": ["spread=0.07"],  # out, but not far enough: it still falls
    "preview-horizon": ["preview_horizon=0.5"],  # too short: 11 mm outside the feet
}


def _check(exercise_id: str, words: list[str]):
    preset = None
    if words[:1] == ["--preset"]:
        preset, words = words[1], words[2:]
    ex = exercise(exercise_id)
    start = PRESETS[preset] if preset else ex.start
    return ex.check(gait_answer(start, words), lambda _text: None)


def test_list_has_every_concept_in_order(capsys):
    assert main(["list"]) == EXIT_PASS
    lines = capsys.readouterr().out.splitlines()
    ids = [line.split()[0] for line in lines]
    assert ids == ["com-offset", "dsp-timing", "friction", "swing-rules", "weights",
                   "limits", "capture-point", "hand-up", "zmp-planner", "preview-horizon"]
    assert [e.number for e in all_exercises()] == sorted(e.number for e in all_exercises())


def test_show_prints_the_statement_and_how_to_answer(capsys):
    assert main(["show", "hand-up"]) == EXIT_PASS
    out = capsys.readouterr().out
    assert "make_task(robot)" in out and "l_hand" in out and "def make_task" in out
    assert main(["show", "com-offset"]) == EXIT_PASS
    assert "Starting values: the preset classroom" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["show", "nope"], "no exercise 'nope'"),
    (["check", "com-offset", "offset"], "expected NAME=VALUE"),
    (["check", "com-offset", "offset=9"], "outside its range"),
    (["check", "com-offset", "nope=1"], "unknown parameter 'nope'"),
    (["check", "hand-up"], "one answer"),
    (["check", "hand-up", "missing.py"], "missing.py: no such file"),
    (["check", "hand-up", str(ANSWERS / "zmp_planner_right.py")],
     "zmp_planner_right.py defines no make_task(robot)"),
    (["check", "zmp-planner", str(ANSWERS / "hand_up_right.py")],
     "hand_up_right.py defines no make_planner()"),
])
def test_non_answers_exit_2_with_one_line(argv, message, capsys):
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err


def test_an_answer_file_that_does_not_run_or_returns_the_wrong_thing(tmp_path, capsys):
    broken = tmp_path / "hand_in.py"
    broken.write_text("def make_task(robot):\n    return 1 +\n")
    assert main(["check", "hand-up", str(broken)]) == EXIT_BAD_INPUT
    assert "hand_in.py does not run (line 2): SyntaxError" in capsys.readouterr().err
    broken.write_text("def make_task(robot):\n    return 42\n")
    assert main(["check", "hand-up", str(broken)]) == EXIT_BAD_INPUT
    assert "returned int, not a walking.tasks.Task" in capsys.readouterr().err
    shipped = tmp_path / "shipped.py"
    shipped.write_text("from walking.com_planners import ZMPPreviewPlanner\n"
                       "def make_planner():\n    return ZMPPreviewPlanner()\n")
    assert main(["check", "zmp-planner", str(shipped)]) == EXIT_BAD_INPUT
    assert "a planner of your own" in capsys.readouterr().err


# (exercise, preset) pairs that meet the exercise's stated requirements, so that only a
# walk or a plan can fail them: com-offset's every preset (it states none), dsp-timing's
# hermite presets with short phases (their plans' ZMP is 0.39 m and more outside the
# feet), seed in limits (its starting values: it falls, tested below).
RUN_TO_FAIL = {("dsp-timing", "seed"), ("dsp-timing", "seed-feasible"), ("limits", "seed")}


def test_no_preset_meets_a_gait_exercise_s_requirements():
    """The requirements a gait exercise states fail for every preset (and so for the
    starting values, each a preset or a preset changed), before anything runs, but for
    RUN_TO_FAIL and com-offset."""
    for ex in all_exercises():
        if ex.answer != ANSWER_GAIT or ex.id == "com-offset":
            continue
        for name in PRESETS:
            if (ex.id, name) in RUN_TO_FAIL:
                continue
            try:
                result = ex.check(PRESETS[name], lambda _text: None)
            except BadAnswer as err:  # noqa: PERF203
                pytest.fail(f"{ex.id} on {name}: {err}")
            assert result.failing and result.skipped, (ex.id, name, result.text())


@pytest.mark.slow
@pytest.mark.parametrize("exercise_id", list(RIGHT))
def test_gait_exercise_passes_on_a_reference_answer(exercise_id):
    result = _check(exercise_id, RIGHT[exercise_id])
    assert result.passed, result.text()
    assert all(m.passed for m in result.measured if m.passed is not None)


@pytest.mark.slow
@pytest.mark.parametrize("exercise_id", list(WRONG))
def test_gait_exercise_fails_on_a_plausible_wrong_answer(exercise_id):
    result = _check(exercise_id, WRONG[exercise_id])
    assert not result.passed, result.text()
    assert result.failing, result.text()  # a judged number failed, not only a skip


@pytest.mark.slow
@pytest.mark.parametrize("exercise_id", ["com-offset", "weights", "limits"])
def test_gait_exercise_fails_on_its_starting_values_after_running(exercise_id):
    """The starting values that pass every stated requirement fail on the run itself
    (classroom's CoM 10.5 mm inside the foot; the method's weights and seed fall)."""
    result = _check(exercise_id, [])
    assert not result.passed and result.failing and not result.skipped, result.text()


@pytest.mark.slow
@pytest.mark.parametrize("exercise_id, answer, code", [
    ("hand-up", "hand_up_right.py", EXIT_PASS),
    ("hand-up", "hand_up_wrong_hand.py", EXIT_FAIL),
    ("hand-up", "template", EXIT_FAIL),
    ("zmp-planner", "zmp_planner_right.py", EXIT_PASS),
    ("zmp-planner", "zmp_planner_lowered.py", EXIT_FAIL),
    ("zmp-planner", "template", EXIT_FAIL),
])
def test_file_exercises_through_the_command_line(exercise_id, answer, code, tmp_path,
                                                 capsys):
    if answer == "template":
        path = tmp_path / "hand_in.py"
        path.write_text(exercise(exercise_id).template)
    else:
        path = ANSWERS / answer
    assert main(["check", exercise_id, str(path), "--json"]) == code
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert all("progress" in line for line in lines[:-1]) and len(lines) > 1
    result = lines[-1]
    assert result["passed"] is (code == EXIT_PASS)
    names = [m["name"] for m in result["measured"]]
    if exercise_id == "hand-up":
        assert "the walk's outcome" in names and any("l_hand's distance" in n for n in names)
    else:
        assert "the plan's ZMP outside the support polygon" in names


def test_a_teacher_s_exercise_is_one_file(tmp_path):
    """The README's template, saved as one file beside the others, is an exercise the
    registry finds (in course order, by its number)."""
    from walking.exercises.registry import FOLDER, exercises_in

    readme = (pathlib.Path(__file__).resolve().parents[1] / "README.md").read_text()
    template = next(block for block in readme.split("```python\n")[1:]
                    if "EXERCISE = Exercise(" in block).split("```")[0]
    for path in FOLDER.glob("ex_*.py"):
        (tmp_path / path.name).write_text(path.read_text())
    (tmp_path / "ex_11_high_steps.py").write_text(template)
    found = exercises_in(tmp_path)
    assert [e.id for e in found][-2:] == ["preview-horizon", "high-steps"]
    assert len(found) == len(all_exercises()) + 1


def test_the_app_runs_checks_off_its_thread_one_per_page():
    """app.exercise_checks: a check runs in a child process and answers through the
    page's callback; a page's second request waits for its first to end."""
    import threading

    from app.exercise_checks import CheckRequest, ExerciseChecks
    from app.panels.exercises import result_markdown
    from tests.conftest import RUNAWAY_S

    checks = ExerciseChecks()
    done = threading.Event()
    results = []
    request = CheckRequest(1, "com-offset", ("offset=9",), lambda _text: None,
                           lambda result: (results.append(result), done.set()))
    try:
        assert checks.submit(request) == 0
        assert checks.submit(request) is None  # one at a time per page
        assert done.wait(RUNAWAY_S)
    finally:
        checks.stop()
    assert "outside its range" in results[0]["bad_answer"]
    shown = result_markdown(results[0], request.words)
    assert shown.startswith("**Not an answer:**")
    assert "`python -m walking.exercises check com-offset offset=9`" in shown

"""The Exercises tab: choose an exercise, read it, press Check (walking.exercises).

Every page gets its own chooser, answer field, Check button and result (viser's
per-client GUI, placed in the shared tab): in teacher mode a watcher checks its own
answers too, while only the teacher changes the shared walk. A gait exercise's answer is
the sliders' gait (the parameter store the sim process walks) or, typed in the answer
field, NAME=VALUE changes to the exercise's starting values; a file exercise's is the
path of the answer file on the machine running the app. The check runs off the GUI
thread, in a child process (`app.exercise_checks`); the page shows its progress, then
PASS or FAIL with every number it judged and the command that repeats it headless.
"""

from __future__ import annotations

import shlex
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser

from app.error_log import ErrorLog, guarded
from app.exercise_checks import CheckRequest, ExerciseChecks
from app.notices import NoticeBoard
from app.protocol import RunnerState
from walking.exercises import ANSWER_GAIT, Exercise, all_exercises
from walking.params import WalkParams

ANSWER_MAX_CHARS = 200  # what the guard lets a text control carry (app.guard)


def choice_label(ex: Exercise) -> str:
    return f"{ex.number}. {ex.title} ({ex.id})"


def statement_markdown(ex: Exercise) -> str:
    parts = [f"**{ex.number}. {ex.title}** ({ex.concept})", *ex.paragraphs()]
    if ex.answer == ANSWER_GAIT:
        parts.append(f"**Your answer:** leave the answer field empty to check the sliders' "
                     f"gait, or type NAME=VALUE changes to the starting values "
                     f"({ex.starting_values_text()}), e.g. `t_dsp=0.5 offset=0.03`.")
    else:
        parts.append("**Your answer:** the path of your answer file (on the machine running "
                     "the app). It starts from:")
        parts.append(f"```python\n{ex.template.rstrip()}\n```")
    return "\n\n".join(parts)


def gait_words(ex: Exercise, params: WalkParams) -> tuple[str, ...]:
    """NAME=VALUE of every field where `params` differs from the exercise's start."""
    start = ex.start
    assert start is not None  # a gait exercise
    return tuple(f"{name}={value}" for name, value in params.to_dict().items()
                 if value != getattr(start, name))


def result_markdown(result: dict[str, Any], words: tuple[str, ...]) -> str:
    """A check's result (walking.exercises.CheckResult.to_dict, or a bad answer or an
    error) as the page shows it."""
    exercise_id = result.get("exercise", "?")
    command = shlex.join(["python", "-m", "walking.exercises", "check", str(exercise_id),
                          *words])
    again = f"\n\nHeadless: `{command}`"
    if "bad_answer" in result:
        return f"**Not an answer:** {result['bad_answer']}{again}"
    if "error" in result:
        return f"**The check could not run:** {result['error']}{again}"
    rows = ["| | measured | value | needs |", "| --- | --- | --- | --- |"]
    for m in result.get("measured", []):
        mark = {True: "✓", False: "✗", None: ""}[m.get("passed")]
        value = m.get("value")
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        unit = f" {m['unit']}" if m.get("unit") else ""
        rows.append(f"| {mark} | {m.get('name')} | {shown}{unit} | {m.get('needs') or ''} |")
    rows += [f"| – | not run: {s} | | |" for s in result.get("skipped", [])]
    verdict = "**PASS**" if result.get("passed") else "**FAIL**"
    return f"{verdict}\n\n" + "\n".join(rows) + again


@dataclass
class Page:
    """One page's own controls."""

    choice: Any
    statement: Any
    answer: Any
    check: Any
    result: Any


class ExercisesPanel:
    """The tab's shared intro and, for every page that connects, its own controls.

    Args:
        server: the viser server (pages connect to it).
        tab: the Exercises tab (a container of the shared GUI).
        state: the latest state the sim process published (its parameter store is the
            sliders' gait).
        checks: where the checks run.
    """

    def __init__(self, server: viser.ViserServer, tab: Any,
                 state: Callable[[], RunnerState | None], checks: ExerciseChecks,
                 errors: ErrorLog, notices: NoticeBoard) -> None:
        self._server, self._tab, self._state, self._checks = server, tab, state, checks
        self._errors, self._notices = errors, notices
        self.exercises = {choice_label(ex): ex for ex in all_exercises()}
        self._lock = threading.Lock()
        # A tab is a context one thread at a time: pages connecting together take turns.
        self._build_lock = threading.Lock()
        self.pages: dict[int, Page] = {}
        # Built inside `tab`'s context (app.controls).
        server.gui.add_markdown(
            f"**{len(self.exercises)} exercises**, each checked against the physics: a "
            "walk in DART, the feasibility check. Choose one, read it, answer, press "
            "**Check**. Each page checks its own answers (one check runs at a time; the "
            "walk on screen goes on).")
        server.on_client_connect(guarded(errors, notices, "exercises page", self._build))
        server.on_client_disconnect(lambda client: self._forget(client.client_id))

    def _forget(self, client_id: int) -> None:
        with self._lock:
            self.pages.pop(client_id, None)

    def _guard(self, name: str, fn: Any) -> Any:
        return guarded(self._errors, self._notices, name, fn)

    def _build(self, client: viser.ClientHandle) -> None:
        gui = client.gui
        labels = list(self.exercises)
        first = self.exercises[labels[0]]
        with self._build_lock, self._tab:
            choice = gui.add_dropdown("exercise", labels, initial_value=labels[0])
            answer = gui.add_text("answer", "", hint="gait exercises: NAME=VALUE ... "
                                  "(empty: the sliders' gait); file exercises: the answer "
                                  "file's path")
            check = gui.add_button("Check", icon=viser.Icon.CHECKLIST, color="green",
                                   hint="judge the answer: a walk in DART, the feasibility "
                                   "check; the page stays live meanwhile")
            result = gui.add_markdown("*No check yet.*")
            statement = gui.add_markdown(statement_markdown(first))
        page = Page(choice, statement, answer, check, result)
        with self._lock:
            self.pages[client.client_id] = page
        choice.on_update(self._guard("exercise choice", lambda _e: self._on_choice(page)))
        check.on_click(self._guard("exercise check",
                                   lambda _e: self._on_check(client.client_id, page)))

    def _on_choice(self, page: Page) -> None:
        ex = self.exercises.get(page.choice.value)
        if ex is not None:
            page.statement.content = statement_markdown(ex)
            page.result.content = "*No check yet.*"

    def _on_check(self, client_id: int, page: Page) -> None:
        ex = self.exercises.get(page.choice.value)
        if ex is None:
            return
        text = str(page.answer.value)[:ANSWER_MAX_CHARS].strip()
        if ex.answer == ANSWER_GAIT:
            if text:
                words = tuple(shlex.split(text)) if _balanced(text) else (text,)
                source = "your NAME=VALUE answer"
            else:
                state = self._state()
                if state is None:
                    page.result.content = "*The simulation has not started yet.*"
                    return
                words = gait_words(ex, state.params)
                source = "the sliders' gait"
        else:
            if not text:
                page.result.content = "**Not an answer:** type the path of your answer file."
                return
            words, source = (text,), f"`{text}`"

        def progress(message: str) -> None:
            page.result.content = f"*Checking {source}: {message}...*"

        def done(result: dict[str, Any]) -> None:
            page.result.content = result_markdown(result, words)

        ahead = self._checks.submit(CheckRequest(client_id, ex.id, words, progress, done))
        if ahead is None:
            client = self._server.get_clients().get(client_id)
            if client is not None:
                client.add_notification("Check", "Your last check is still running.",
                                        auto_close_seconds=4.0, color="yellow")
            return
        page.result.content = (f"*Checking {source}: queued, {ahead} check(s) ahead...*"
                               if ahead else f"*Checking {source}: starting...*")


def _balanced(text: str) -> bool:
    """True if shlex can split `text` (no unclosed quote)."""
    try:
        shlex.split(text)
    except ValueError:
        return False
    return True

"""`python -m walking.exercises`: list the exercises, show one, check an answer.

    python -m walking.exercises list
    python -m walking.exercises show ID
    python -m walking.exercises check ID [ANSWER ...] [--preset NAME] [--json]

A gait exercise's ANSWER is NAME=VALUE changes to its starting values (or to --preset
NAME's); a file exercise's is the path of the answer file. `check` prints every number it
judged and PASS or FAIL (or, with --json, JSON lines: {"progress": ...} while it runs,
then the result, or {"bad_answer": ...}; the app reads them). Exit code
0 pass, 1 fail, 2 bad input (one line on stderr saying what is missing).
"""

from __future__ import annotations

import argparse
import json
import sys

from walking.exercises import ANSWER_GAIT, BadAnswer, all_exercises, exercise
from walking.exercises.core import CheckResult, Exercise, gait_answer
from walking.presets import PRESETS

EXIT_PASS, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m walking.exercises",
                     description="Exercises checked against the physics.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    commands.add_parser("list", help="one line per exercise: ID  title")
    show = commands.add_parser("show", help="an exercise's statement")
    show.add_argument("id")
    check = commands.add_parser("check", help="check an answer: PASS or FAIL with the "
                                "numbers judged")
    check.add_argument("id")
    check.add_argument("answer", nargs="*", help="gait exercises: NAME=VALUE ...; file "
                       "exercises: the answer file's path")
    check.add_argument("--preset", choices=sorted(PRESETS), default=None,
                       help="gait exercises: start from this preset instead of the "
                       "exercise's starting values")
    check.add_argument("--json", action="store_true",
                       help="print JSON lines: progress, then the result")
    return parser


def run_check(ex: Exercise, answer: list[str], preset: str | None = None,
              progress=None) -> CheckResult:
    """Check `answer` (the command line's words) for `ex`; BadAnswer for a non-answer."""
    say = progress or (lambda _text: None)
    if ex.answer == ANSWER_GAIT:
        assert ex.start is not None  # a gait exercise has starting values
        start = PRESETS[preset] if preset else ex.start
        return ex.check(gait_answer(start, answer), say)
    if preset:
        raise BadAnswer(f"{ex.id} takes an answer file, not --preset")
    if len(answer) != 1:
        raise BadAnswer(f"{ex.id} takes one answer: the path of your answer file "
                        f"(got {len(answer)} words)")
    return ex.check(answer[0], say)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "list":
            for ex in all_exercises():
                print(f"{ex.id:<16}{ex.number}. {ex.title}")
            return EXIT_PASS
        ex = exercise(args.id)
        if args.command == "show":
            print(ex.text())
            return EXIT_PASS
        if args.json:
            def progress(text: str) -> None:
                print(json.dumps({"progress": text}), flush=True)
        else:
            def progress(text: str) -> None:
                print(f"... {text}", flush=True)
        result = run_check(ex, args.answer, args.preset, progress)
    except BadAnswer as err:
        if getattr(args, "json", False):
            print(json.dumps({"exercise": args.id, "bad_answer": str(err)}))
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(json.dumps(result.to_dict()) if args.json else result.text())
    return EXIT_PASS if result.passed else EXIT_FAIL

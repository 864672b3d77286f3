"""Every Python snippet of the README runs as it stands: a student copies it into a file,
runs it from the repository, and it works (its imports included)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import RUNAWAY_S

REPO = Path(__file__).resolve().parent.parent
SNIPPET = re.compile(r"```python\n(.*?)```", re.DOTALL)
# What each snippet prints first, when its walk ends standing.
WALKED = "walked"
EXERCISE_FILE = "EXERCISE = Exercise("  # but an exercise's file, which walks nothing


def snippets() -> list[str]:
    return SNIPPET.findall((REPO / "README.md").read_text())


def test_the_readme_has_its_snippets():
    found = snippets()
    assert len(found) >= 4, "the student section's snippets are gone"
    for code in found:
        assert code.lstrip().startswith(("import", "from")), code[:80]


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(snippets())))
def test_snippet_runs_as_it_stands(index, tmp_path):
    script = tmp_path / f"snippet_{index}.py"
    script.write_text(snippets()[index])
    env = {**os.environ, "PYTHONPATH": str(REPO)}  # as if the file sat in the repository
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         cwd=REPO, timeout=RUNAWAY_S, env=env)
    assert run.returncode == 0, run.stderr
    if EXERCISE_FILE in snippets()[index]:
        return  # a teacher's exercise file defines it (tests/test_exercises.py finds it)
    assert run.stdout.startswith(WALKED), run.stdout

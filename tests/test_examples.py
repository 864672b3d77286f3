"""Every example runs to completion (short settings) and prints its table."""

import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import RUNAWAY_S

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

pytestmark = pytest.mark.slow


def run(*args):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True,
                          timeout=RUNAWAY_S, check=False)


def test_compare_swing_rules(tmp_path):
    out = tmp_path / "rules.png"
    res = run(EXAMPLES / "compare_swing_rules.py", "--distance", "0.1", "--out", out)
    assert res.returncode == 0, res.stderr
    assert "finite-difference" in res.stdout and "continuous-acceleration" in res.stdout
    assert "fell=False" in res.stdout and out.stat().st_size > 10_000


def test_sweep_step_length():
    res = run(EXAMPLES / "sweep_step_length.py", "--lengths", "0.04", "0.06",
              "--distance", "0.1")
    assert res.returncode == 0, res.stderr
    rows = [line for line in res.stdout.splitlines()[1:] if line.strip()]
    assert len(rows) == 2 and all("False" in r for r in rows)


def test_sweep_rejects_bad_length():
    res = run(EXAMPLES / "sweep_step_length.py", "--lengths", "9")
    assert res.returncode == 2 and "step_length" in res.stderr


def test_custom_task_raises_the_arm_while_walking():
    res = run(EXAMPLES / "custom_task.py", "--distance", "0.15")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "target -0.800 rad" in res.stdout and "walk: walked" in res.stdout
    assert "tick median with the task" in res.stdout


def test_custom_task_beyond_the_joint_range_is_not_reached():
    """A target past l_shoulder_pitch's upper limit (0.087 rad): the joint limits hold the
    arm at the limit, and the example says it did not get there (exit 1)."""
    import re

    res = run(EXAMPLES / "custom_task.py", "--target", "2.0", "--distance", "0.05")
    assert res.returncode == 1, res.stdout + res.stderr
    end = float(re.search(r"at the end ([+-][0-9.]+) rad", res.stdout).group(1))
    assert end <= 0.087 + 0.001


def test_custom_planner_walks_on_quintics():
    import re

    res = run(EXAMPLES / "custom_planner.py", "--distance", "0.1")
    assert res.returncode == 0, res.stdout + res.stderr
    jumps = [float(x) for x in re.findall(r"acceleration jump in 2 ms: ([0-9.]+)", res.stdout)]
    assert len(jumps) == 2 and res.stdout.count("walked") == 2
    assert jumps[1] < 0.1 * jumps[0]  # the quintic's plan does not jump where phases meet


def test_custom_swing_rule_lifts_before_it_steps():
    """A student's swing rule (walking.swing.SwingPlanner) walks through the Walker, and
    lifting first moves the foot forward less while it is close to the ground."""
    import re

    res = run(EXAMPLES / "custom_swing.py", "--distance", "0.1")
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.count("walked") == 2
    travel = [float(x) for x in re.findall(r"of the ground ([0-9.]+) mm", res.stdout)]
    errors = [float(x) for x in re.findall(r"RMS error ([0-9.]+) mm", res.stdout)]
    assert len(travel) == 2 and travel[1] < travel[0]
    assert max(errors) < 5.0


def test_cartesian_task_holds_the_hand_up():
    """A Cartesian task of a student's (a frame Jacobian row, the drift): the right hand
    held 8 cm above its start over the walk's second half, and the walk walks."""
    import re

    res = run(EXAMPLES / "cartesian_task.py", "--distance", "0.1")
    assert res.returncode == 0, res.stdout + res.stderr
    start, target = (float(x) for x in re.search(r"starts at ([0-9.]+) m, target ([0-9.]+) m",
                                                 res.stdout).groups())
    assert target - start == pytest.approx(0.08, abs=1e-3)
    low, high = (float(x) for x in re.search(r"walk ([0-9.]+) \.\. ([0-9.]+) m",
                                             res.stdout).groups())
    assert abs(low - target) <= 0.005 and abs(high - target) <= 0.005
    assert "walk: walked" in res.stdout

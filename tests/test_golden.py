"""Golden-trajectory regression: a short walk must reproduce a recorded run.

Catches silent behaviour changes (a refactor, an "optimization", a dependency update).
After an intended change of behaviour, regenerate with
`python -m tests.test_golden --update [CASE ...]` and say why in the commit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from tests.conftest import RUNAWAY_S
from walking._proxsuite import ENVIRONMENT_VARIABLE
from walking.presets import PRESETS
from walking.walker import Walker

GOLDEN_DIR = Path(__file__).parent / "golden"
# Each golden run is a preset's whole walk, compared sample by sample, with a tolerance
# [m] per time window ((window end [s], tolerance [m]), ...). DART's results
# depend at the last bit on heap layout (contact order: the same run launched with stdout
# to a file or to a pipe differs by 1 ulp), and a reordered sum in the loop changes bits
# too. The calm classroom walk shrugs that off: a 1-ulp change of its regularization
# moves it by at most 1.6e-15 m over all of its 15.9 s (measured at T_DSP 0.7 s; at
# 0.75 s, since issue 23, the walk takes about 16.5 s). seed-feasible, saturating its
# ankles, amplifies it: four fresh processes of the same walk agree exactly up to
# t = 2.15 s, then differ from the golden run by up to 2.9e-4 m by 4 s and 1.6e-3 m in
# its last steps (measured). So its windows are 1e-6 m to 2 s, 3e-3 m to 4 s and 2e-2 m
# after (about 10 times the spread); the phase sequence must match throughout, so a
# missed or late step fails anywhere. A real change, even a small one, shows: 1% more
# CoM stiffness moves the classroom CoM by 2e-5 m within 2 s and 2.8e-4 m by the end,
# 280 times its tolerance (test_golden_detects_a_small_change looks at its first 2 s),
# and seed-feasible by 3.7e-3 m within 2 s.
#
# DART's contact solver: the two cases above run on its dantzig solver (the default),
# whose pivoting is exact, so only the contact order moves bits. The coulomb solver sweeps
# contact by contact to a tolerance of 1e-5 m/s, so the contact order moves its result by
# about that: classroom still reproduces bit for bit (three fresh processes, measured), and
# is recorded with it too ("classroom-coulomb"); seed-feasible amplifies it past these
# windows (two fresh processes 4e-4 m apart by 4 s, another pair one phase sample apart),
# so it has no coulomb case. Its case walks 0.1 m (two steps and the stop: every phase and
# both feet on the coulomb solver) instead of classroom's 0.5 m: the whole walk cost the
# suite 29-45 s on a quiet machine (up to 167 s beside other tests), the short one a third.


class GoldenCase(NamedTuple):
    preset: str
    contact_solver: str
    windows: tuple[tuple[float, float], ...]  # ((window end [s], tolerance [m]), ...)
    distance_m: float | None = None  # None: the preset's


CASES = {"classroom": GoldenCase("classroom", "dantzig", ((float("inf"), 1e-6),)),
         "seed-feasible": GoldenCase("seed-feasible", "dantzig",
                                     ((2.0, 1e-6), (4.0, 3e-3), (float("inf"), 2e-2))),
         "classroom-coulomb": GoldenCase("classroom", "coulomb", ((float("inf"), 1e-6),),
                                         distance_m=0.1)}
SAMPLE_EVERY_TICKS = 50
# proxsuite's AVX builds round depending on where a solver's buffers sit in memory (up to
# 7e-10 in x between two new solvers of one QP, RESEARCH.md): fresh processes of one walk
# then differ by chance, and a clean-clone suite once saw classroom-coulomb 7.9e-6 m and
# seed-feasible 2.0e-6 m (within 2 s) from their golden runs. The portable build does not
# (walking._proxsuite), so the golden runs are recorded and replayed on it.
GOLDEN_PROXSUITE_BUILD = "portable"


def record(name: str) -> dict:
    """The case's whole walk (Walker.run: its preset on its contact solver), sampled every
    SAMPLE_EVERY_TICKS ticks."""
    case = CASES[name]
    params = PRESETS[case.preset].replace(contact_solver=case.contact_solver)
    if case.distance_m is not None:
        params = params.replace(distance=case.distance_m)
    w = Walker(params)
    w.run()
    a = w.log.arrays()
    idx = np.arange(0, len(w.log), SAMPLE_EVERY_TICKS)
    return {
        "preset": case.preset,
        "outcome": w.outcome,
        "seconds": w.time_s,
        "t": a["t"][idx].round(6).tolist(),
        "phase": a["phase"][idx].tolist(),
        "com": a["com"][idx].round(9).tolist(),
        "left": a["left"][idx].round(9).tolist(),
        "right": a["right"][idx].round(9).tolist(),
    }


def record_in_fresh_process(name: str) -> dict:
    """`record` in a new interpreter: a second identical walk in the same process differs
    from the first by 1 ulp after about 600 ticks (DART keeps process-wide state), then
    diverges, so a reproducible run is the first of its process."""
    env = {**os.environ, ENVIRONMENT_VARIABLE: GOLDEN_PROXSUITE_BUILD}
    out = subprocess.run([sys.executable, "-m", "tests.test_golden", "--print", name],
                         capture_output=True, text=True, timeout=RUNAWAY_S, check=True,
                         cwd=Path(__file__).parent.parent, env=env)
    return json.loads(out.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_trajectory(name):
    golden = json.loads((GOLDEN_DIR / f"{name}.json").read_text())
    now = record_in_fresh_process(name)
    assert golden["outcome"] == "walked" and now["outcome"] == golden["outcome"]
    assert now["t"] == golden["t"]  # the whole walk, to its last sample
    assert now["phase"] == golden["phase"]
    t = np.array(golden["t"])
    start = -np.inf
    for end, tolerance in CASES[name].windows:
        window = (t > start) & (t <= end)
        for key in ("com", "left", "right"):
            err = np.abs(np.array(now[key])[window] - np.array(golden[key])[window]).max()
            assert err < tolerance, (f"{key} differs from the golden run by {err:.2e} m "
                                     f"in t in ({start}, {end}] s")
        start = end


DETECT_WALK_S = 2.0  # the changed walk's first seconds are enough to show it


@pytest.mark.slow
def test_golden_detects_a_small_change():
    """A 1% change of one gain moves the classroom walk well beyond the tolerance within
    its first DETECT_WALK_S (by 1.9e-5 m, 19 times the tolerance; 2.3e-5 m by 8 s,
    measured): the comparison can fail."""
    golden = json.loads((GOLDEN_DIR / "classroom.json").read_text())
    p = PRESETS["classroom"].replace(contact_solver=CASES["classroom"].contact_solver)
    w = Walker(p.replace(kp_com=p.kp_com * 1.01))
    w.run(max_sim_time_s=DETECT_WALK_S)
    com = w.log.arrays()["com"][::SAMPLE_EVERY_TICKS]
    n = min(len(com), len(golden["com"]))
    tolerance = CASES["classroom"].windows[0][1]
    assert np.abs(com[:n] - np.array(golden["com"])[:n]).max() > 10 * tolerance


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--print":
        print(json.dumps(record(sys.argv[2])))
    elif sys.argv[1:2] == ["--update"]:
        GOLDEN_DIR.mkdir(exist_ok=True)
        for name in sys.argv[2:] or CASES:
            (GOLDEN_DIR / f"{name}.json").write_text(
                json.dumps(record_in_fresh_process(name)) + "\n")
            print(f"wrote {GOLDEN_DIR / name}.json")
    else:
        sys.exit("usage: python -m tests.test_golden --update [CASE ...] | --print CASE")

"""Golden-trajectory regression: a short walk must reproduce a recorded run.

Catches silent behaviour changes (a refactor, an "optimization", a dependency update).
After an intended change of behaviour, regenerate with
`python -m tests.test_golden --update` and say why in the commit.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from walking.presets import PRESETS
from walking.walker import Walker

GOLDEN_DIR = Path(__file__).parent / "golden"
# preset -> (simulated seconds, tolerance [m]). DART's results depend at the last bit on
# heap layout (contact order: the same run launched with stdout to a file or to a pipe
# differs by 1 ulp), and a reordered sum in the loop changes bits too. The calm gait stays
# identical to 1e-9 m. seed-feasible, saturating its ankles, does not: a 1-ulp change of
# its regularization leaves the first 1.5 s unchanged to 1e-9 m, then moves a foot by
# 2e-6 m at 1.55 s and 3e-4 m at 1.85 s (measured). Its window ends before that, so that
# only a real change can fail it. A real change, even a small one, shows: 1% more CoM
# stiffness moves the classroom CoM by 2e-5 m, 20 times its tolerance
# (test_golden_detects_a_small_change).
CASES = {"classroom": (3.0, 1e-6), "seed-feasible": (1.5, 1e-4)}
SAMPLE_EVERY_TICKS = 50


def record(preset: str, seconds: float) -> dict:
    w = Walker(PRESETS[preset])
    n = int(round(seconds * 1000))
    for _ in range(n):
        w.tick()
    a = w.log.arrays()
    idx = np.arange(0, len(w.log), SAMPLE_EVERY_TICKS)
    return {
        "preset": preset,
        "seconds": seconds,
        "phase": a["phase"][idx].tolist(),
        "com": a["com"][idx].round(9).tolist(),
        "left": a["left"][idx].round(9).tolist(),
        "right": a["right"][idx].round(9).tolist(),
    }


def record_in_fresh_process(preset: str) -> dict:
    """`record` in a new interpreter: a second identical walk in the same process differs
    from the first by 1 ulp after about 600 ticks (DART keeps process-wide state), then
    diverges, so a reproducible run is the first of its process."""
    out = subprocess.run([sys.executable, "-m", "tests.test_golden", "--print", preset],
                         capture_output=True, text=True, timeout=120, check=True,
                         cwd=Path(__file__).parent.parent)
    return json.loads(out.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("preset", sorted(CASES))
def test_golden_trajectory(preset):
    golden = json.loads((GOLDEN_DIR / f"{preset}.json").read_text())
    now = record_in_fresh_process(preset)
    assert now["phase"] == golden["phase"]
    tolerance = CASES[preset][1]
    for key in ("com", "left", "right"):
        err = np.abs(np.array(now[key]) - np.array(golden[key])).max()
        assert err < tolerance, f"{key} differs from the golden run by {err:.2e} m"


@pytest.mark.slow
def test_golden_detects_a_small_change():
    """A 1% change of one gain moves the classroom walk well beyond the tolerance: the
    comparison can fail."""
    golden = json.loads((GOLDEN_DIR / "classroom.json").read_text())
    p = PRESETS["classroom"]
    w = Walker(p.replace(kp_com=p.kp_com * 1.01))
    for _ in range(int(round(CASES["classroom"][0] * 1000))):
        w.tick()
    com = w.log.arrays()["com"][::SAMPLE_EVERY_TICKS]
    assert np.abs(com - np.array(golden["com"])).max() > 10 * CASES["classroom"][1]


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--print":
        print(json.dumps(record(sys.argv[2], CASES[sys.argv[2]][0])))
    elif sys.argv[1:] == ["--update"]:
        GOLDEN_DIR.mkdir(exist_ok=True)
        for name in CASES:
            (GOLDEN_DIR / f"{name}.json").write_text(
                json.dumps(record_in_fresh_process(name)) + "\n")
            print(f"wrote {GOLDEN_DIR / name}.json")
    else:
        sys.exit("usage: python -m tests.test_golden --update | --print PRESET")

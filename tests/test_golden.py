"""Golden-trajectory regression: a short walk must reproduce a recorded run.

Catches silent behaviour changes (a refactor, an "optimization", a dependency update).
After an intended change of behaviour, regenerate with
`python -m tests.test_golden --update` and say why in the commit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from walking.presets import PRESETS
from walking.walker import Walker

GOLDEN_DIR = Path(__file__).parent / "golden"
CASES = {"classroom": 2.5, "seed-feasible": 1.5}  # preset -> simulated seconds
SAMPLE_EVERY_TICKS = 50
# Same code, same libraries: agreement to round-off amplified over a few seconds of
# closed loop. A behaviour change moves these by millimetres.
TOLERANCE_M = 1e-5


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


@pytest.mark.slow
@pytest.mark.parametrize("preset", sorted(CASES))
def test_golden_trajectory(preset):
    golden = json.loads((GOLDEN_DIR / f"{preset}.json").read_text())
    now = record(preset, CASES[preset])
    assert now["phase"] == golden["phase"]
    for key in ("com", "left", "right"):
        err = np.abs(np.array(now[key]) - np.array(golden[key])).max()
        assert err < TOLERANCE_M, f"{key} differs from the golden run by {err:.2e} m"


if __name__ == "__main__":
    if "--update" not in sys.argv:
        sys.exit("usage: python -m tests.test_golden --update")
    GOLDEN_DIR.mkdir(exist_ok=True)
    for name, secs in CASES.items():
        (GOLDEN_DIR / f"{name}.json").write_text(json.dumps(record(name, secs)) + "\n")
        print(f"wrote {GOLDEN_DIR / name}.json")

"""Largest pelvis push survived, standing and walking, per preset and direction.

    python benchmarks/pushes.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.fsm import INITIAL_STAND_S  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.pushes import DIRECTIONS, largest_survived, try_push  # noqa: E402
from walking.walker import Walker  # noqa: E402

# Walking pushes land in the middle of the second single support.
CASES = {
    "classroom standing": (PRESETS["classroom"].replace(distance=0.0), 1.0),
    "classroom walking": (PRESETS["classroom"],
                          INITIAL_STAND_S + 2 * PRESETS["classroom"].t_dsp
                          + 1.5 * PRESETS["classroom"].t_ssp),
    "seed-feasible walking": (PRESETS["seed-feasible"],
                              INITIAL_STAND_S + 2 * PRESETS["seed-feasible"].t_dsp
                              + 1.5 * PRESETS["seed-feasible"].t_ssp),
}
# Above the threshold, a fall must be detected every time.
OVER_FACTORS = (1.25, 1.5, 2.0)


def main() -> int:
    results = []
    for case, (params, t_push) in CASES.items():
        w = Walker(params, log=False)
        for direction in DIRECTIONS:
            survived, failing = largest_survived(params, direction, t_push, w)
            over = [try_push(params, survived * f, direction, t_push, w) for f in OVER_FACTORS]
            detected = all(o.fell for o in over)
            results.append({"case": case, "direction": direction, "push_time_s": t_push,
                            "largest_survived_ns": survived,
                            "first_failure": failing.__dict__,
                            "larger_pushes_detected_as_falls": detected,
                            "larger": [o.__dict__ for o in over]})
            print(f"{case:24s} {direction:9s} survives {survived:5.2f} N s; "
                  f"x{OVER_FACTORS} detected as falls: {detected} "
                  f"({failing.reason})")
    out = Path(__file__).resolve().parent / "push_results.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

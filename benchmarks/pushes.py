"""Largest pelvis push survived, standing and walking, per preset and direction.

    python benchmarks/pushes.py [--cases SUBSTRING]

`fast` is pushed in the middle of its second double support and of its second single
support, on both CoM planners.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.fsm import INITIAL_STAND_S  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.pushes import DIRECTIONS, largest_survived, try_push  # noqa: E402
from walking.walker import Walker  # noqa: E402


def mid_second_ssp_s(p) -> float:
    return INITIAL_STAND_S + 2 * p.t_dsp + 1.5 * p.t_ssp


def mid_second_dsp_s(p) -> float:
    return INITIAL_STAND_S + 1.5 * p.t_dsp + p.t_ssp


FAST = PRESETS["fast"]
FAST_HERMITE = FAST.replace(com_planner="hermite")
# Walking pushes land in the middle of the second single support (and for `fast` also of
# the second double support).
CASES = {
    "classroom standing": (PRESETS["classroom"].replace(distance=0.0), 1.0),
    "classroom walking": (PRESETS["classroom"],
                          INITIAL_STAND_S + 2 * PRESETS["classroom"].t_dsp
                          + 1.5 * PRESETS["classroom"].t_ssp),
    "seed-feasible walking": (PRESETS["seed-feasible"],
                              INITIAL_STAND_S + 2 * PRESETS["seed-feasible"].t_dsp
                              + 1.5 * PRESETS["seed-feasible"].t_ssp),
    "fast zmp-preview DSP": (FAST, mid_second_dsp_s(FAST)),
    "fast zmp-preview SSP": (FAST, mid_second_ssp_s(FAST)),
    "fast hermite DSP": (FAST_HERMITE, mid_second_dsp_s(FAST)),
    "fast hermite SSP": (FAST_HERMITE, mid_second_ssp_s(FAST)),
}
# Above the threshold, a fall must be detected every time.
OVER_FACTORS = (1.25, 1.5, 2.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", default="", help="only the cases whose name contains this")
    args = parser.parse_args()
    out = Path(__file__).resolve().parent / "push_results.json"
    kept = json.loads(out.read_text()) if out.exists() else []
    results = [r for r in kept if args.cases not in r["case"]] if args.cases else []
    for case, (params, t_push) in CASES.items():
        if args.cases not in case:
            continue
        w = Walker(params, log=False)
        unpushed = try_push(params, 0.0, "forward", t_push, w)
        if unpushed.fell:  # nothing to measure: it falls without a push
            results.append({"case": case, "push_time_s": t_push, "largest_survived_ns": None,
                            "falls_unpushed": unpushed.__dict__})
            print(f"{case:24s} falls without a push ({unpushed.reason})")
            continue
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
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Largest pelvis push survived, with and without DCM step adjustment, from 8 directions.

    python benchmarks/pushes.py [--presets fast,classroom] [--settings off,dcm]
        [--moments ssp,dsp] [--directions 0,45,...,315] [--steps 4] [--out FILE]

For each preset, setting (`--step-adjustment`), moment (the middle of the second single
support, "ssp", and of the second double support, "dsp", at their nominal times) and
direction (0 = +x, 90 = +y, in the world's ground plane): the largest impulse survived,
by bisection over [0, MAX_NS] in --steps halvings (a push is survived when no fall
follows within WINDOW_S: walking.pushes), then OVER_FACTORS times it, each of which must
be detected as a fall. Results go to a JSON file (default benchmarks/dcm_push_results.json,
rows of other presets, settings and moments kept); benchmarks/plot_pushes.py draws them.
Prints the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.fsm import mid_second_double_support_s, mid_second_single_support_s  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.pushes import largest_survived, try_push  # noqa: E402
from walking.walker import Walker  # noqa: E402

MAX_NS = 16.0  # the bisection's range [0, MAX_NS] N s
WINDOW_S = 3.0  # survived: no fall within this long after the push [s]
OVER_FACTORS = (1.25, 1.5, 2.0)  # beyond the threshold, each must fall
# The walks are long enough that a push survived is followed by several steps.
DISTANCE_M = {"fast": 1.0, "classroom": 0.3}


def moment_s(p, moment: str) -> float:
    """The nominal middle of the second single ("ssp") or double ("dsp") support [s]."""
    if moment == "ssp":
        return mid_second_single_support_s(p.t_dsp, p.t_ssp)
    return mid_second_double_support_s(p.t_dsp, p.t_ssp)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--presets", default="fast,classroom")
    parser.add_argument("--settings", default="off,dcm")
    parser.add_argument("--moments", default="ssp,dsp")
    parser.add_argument("--directions", default="0,45,90,135,180,225,270,315")
    parser.add_argument("--steps", type=int, default=4, help="bisection halvings")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parent / "dcm_push_results.json")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}", flush=True)
    rows = json.loads(args.out.read_text()) if args.out.exists() else []
    for name in args.presets.split(","):
        for setting in args.settings.split(","):
            params = PRESETS[name].replace(distance=DISTANCE_M.get(name, 1.0),
                                           step_adjustment=setting)
            w = Walker(params, log=False)
            for moment in args.moments.split(","):
                t_push = moment_s(params, moment)
                for direction in (float(d) for d in args.directions.split(",")):
                    start = time.perf_counter()
                    survived, failing = largest_survived(params, direction, t_push, w, MAX_NS,
                                                         args.steps, WINDOW_S)
                    over = [try_push(params, survived * f, direction, t_push, w, WINDOW_S)
                            for f in OVER_FACTORS] if survived > 0 else []
                    detected = all(o.fell for o in over)
                    row = {"preset": name, "step_adjustment": setting, "moment": moment,
                           "push_time_s": t_push, "direction_deg": direction,
                           "largest_survived_ns": survived,
                           "resolution_ns": MAX_NS / 2 ** args.steps,
                           "first_failure": failing.__dict__,
                           "larger_pushes_detected_as_falls": detected,
                           "larger": [o.__dict__ for o in over],
                           "wall_s": time.perf_counter() - start,
                           "load": os.getloadavg()[0]}
                    rows = [r for r in rows if (r["preset"], r["step_adjustment"],
                                                r["moment"], r["direction_deg"])
                            != (name, setting, moment, direction)] + [row]
                    args.out.write_text(json.dumps(rows, indent=1) + "\n")
                    print(f"{name:9s} {setting:3s} {moment} {direction:5.0f} deg: survives "
                          f"{survived:5.2f} N s; x{OVER_FACTORS} fall: {detected} "
                          f"({failing.reason}; {row['wall_s']:.0f} s, load "
                          f"{row['load']:.1f})", flush=True)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

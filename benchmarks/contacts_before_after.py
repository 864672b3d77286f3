"""metrics.json's contact figures of one walk, on either DART contact solver, with or
without the walker's hold of a foot that lands early (RESEARCH.md's before/after table).

    python benchmarks/contacts_before_after.py --preset fast                       # after
    python benchmarks/contacts_before_after.py --preset fast --no-touchdown-hold   # before
    python benchmarks/contacts_before_after.py --preset classroom --contact-solver coulomb

"Before" is the walker as it was: dantzig (the default) and no hold (TOUCHDOWN_EARLY_S =
0); the contact reading's fix moved no bit of any walk (tests/test_golden.py). Prints one
JSON object. No figure is asserted.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import walking.outcome as outcome  # noqa: E402
import walking.walker as walker_module  # noqa: E402
from walking.params import CONTACT_SOLVERS  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.report import compute_metrics  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="fast", choices=sorted(PRESETS))
    ap.add_argument("--contact-solver", default="dantzig", choices=CONTACT_SOLVERS)
    ap.add_argument("--no-touchdown-hold", action="store_true",
                    help="TOUCHDOWN_EARLY_S = 0: the walker before the hold")
    a = ap.parse_args()
    if a.no_touchdown_hold:
        outcome.TOUCHDOWN_EARLY_S = 0.0
    p = PRESETS[a.preset].replace(contact_solver=a.contact_solver)
    w = walker_module.Walker(p)
    start = time.perf_counter()
    w.run()
    m = compute_metrics(w.record(), time.perf_counter() - start, None)
    keys = ("outcome", "steps_completed", "steps_planned", "com_rms_error_m",
            "lfoot_swing_rms_error_m", "rfoot_swing_rms_error_m", "walking_speed_m_s",
            "com_z_max_m", "tick_us_median", "real_time_factor")
    out = {"preset": a.preset, "contact_solver": a.contact_solver,
           "touchdown_hold": not a.no_touchdown_hold, **{k: m[k] for k in keys},
           "contacts": m["contacts"]}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

"""How does the step length change the tracking? A small sweep, headless.

    python examples/sweep_step_length.py [--lengths 0.03 0.05 0.07] [--distance 0.2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.errors import ParameterError  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.report import compute_metrics  # noqa: E402
from walking.walker import Walker  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lengths", type=float, nargs="+", default=[0.03, 0.05, 0.07],
                        help="step lengths to try [m]")
    parser.add_argument("--distance", type=float, default=0.2, help="walk length [m]")
    parser.add_argument("--preset", default="classroom", choices=sorted(PRESETS))
    args = parser.parse_args()
    print(f"{'step [m]':>9} {'fell':>5} {'steps':>6} {'CoM RMS [mm]':>13} {'swing RMS [mm]':>15}")
    for length in args.lengths:
        try:
            params = PRESETS[args.preset].replace(distance=args.distance, step_length=length)
        except ParameterError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        walker = Walker(params)
        walker.run()
        m = compute_metrics(walker.record(), 1.0, None)
        swing = max(m["lfoot_swing_rms_error_m"], m["rfoot_swing_rms_error_m"])
        print(f"{length:9.3f} {m['fell']!s:>5} {m['steps_completed']:6d} "
              f"{m['com_rms_error_m'] * 1e3:13.2f} {swing * 1e3:15.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Compare the two swing-foot mid-point rules in closed loop.

    python examples/compare_swing_rules.py [--distance 0.2] [--out swing_rules.png]

Runs the classroom gait once with each rule and prints how well the swing foot tracked
its reference (RMS over the single supports) and the peak planned acceleration.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.presets import PRESETS  # noqa: E402
from walking.report import compute_metrics  # noqa: E402
from walking.swing import make_swing_planner, mid_walk_swing  # noqa: E402
from walking.walker import Walker  # noqa: E402

RULES = ("finite-difference", "continuous-acceleration")


def peak_planned_acceleration(params, rule: str) -> float:
    """Peak |acceleration| of one full swing (2 x step_length) [m/s^2]."""
    _, _, _, acceleration = mid_walk_swing(params, make_swing_planner(rule), 201)
    return float(np.linalg.norm(acceleration, axis=1).max())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distance", type=float, default=0.2, help="walk length [m]")
    parser.add_argument("--out", type=Path, default=None, help="optional PNG of the swing z")
    args = parser.parse_args()
    results = {}
    for rule in RULES:
        params = PRESETS["classroom"].replace(distance=args.distance, swing_rule=rule)
        walker = Walker(params)
        walker.run()
        m = compute_metrics(walker.record(), 1.0, None)
        results[rule] = (walker, m)
        print(f"{rule:24s} fell={m['fell']!s:5s} swing RMS L {m['lfoot_swing_rms_error_m']*1e3:.2f}"
              f" mm, R {m['rfoot_swing_rms_error_m']*1e3:.2f} mm; peak planned acceleration "
              f"{peak_planned_acceleration(params, rule):.2f} m/s^2")
    if args.out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(9, 4))
        for rule, (walker, _) in results.items():
            a = walker.log.arrays()
            ax.plot(a["t"], a["right"][:, 2], label=f"right foot z, {rule}")
        ax.set(xlabel="t [s]", ylabel="z [m]", title="swing height in closed loop")
        ax.legend()
        fig.savefig(args.out, dpi=90)
        print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

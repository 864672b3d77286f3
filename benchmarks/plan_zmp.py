"""Where the walk's own CoM plan puts the ZMP: outside the support, and when.

    python benchmarks/plan_zmp.py [--preset fast] [--distance 3]

The feasibility check (walking.feasibility) judges the plan with perfect timing. In the
walk a swing waits for DART's touchdown (walking.outcome: up to 0.1 s), and meanwhile the
CoM plan runs on into the next double support. This walks the preset and, at every tick,
takes the ZMP the walker's CoM reference asks for (p = c - (c_z / g) c_ddot, from the
reference's exact acceleration) against the support of the phase (its stance feet at
DART's poses). Prints the worst distance outside, within and outside the touchdown
waits, and how many ticks the swings waited.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking import model as M  # noqa: E402
from walking.feasibility import _distance_outside_box  # noqa: E402
from walking.observe import planned_zmp  # noqa: E402
from walking.params import GRAVITY_M_S2  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.walker import Walker  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fast", choices=sorted(PRESETS))
    parser.add_argument("--distance", type=float, default=3.0, help="walk length [m]")
    args = parser.parse_args()
    w = Walker(PRESETS[args.preset].replace(distance=args.distance), log=False)
    corners = M.foot_corners_in_centre_frame()
    worst = {True: (0.0, 0.0), False: (0.0, 0.0)}  # waiting -> (distance, time)
    waited = 0
    while not w.finished:
        w.tick()
        if w.finished:
            break
        com_ref, _ = w.references_now()
        zmp = planned_zmp(com_ref.position, com_ref.acceleration, GRAVITY_M_S2)[:2]
        spec = w.spec
        waiting = spec.phase.swing_side is not None and w.phase_time > spec.duration_s
        waited += waiting
        support = np.vstack([corners @ w.kin.rotation(w.robot.foot_frame_id[s]).T
                             + w.kin.position(w.robot.foot_frame_id[s])
                             for s in spec.phase.support_sides])
        outside = _distance_outside_box(zmp, support[:, :2])
        if outside > worst[waiting][0]:
            worst[waiting] = (outside, w.time_s)
    print(f"{args.preset} over {args.distance:g} m: {w.outcome}, "
          f"{w.stats.steps_completed} steps, {waited} ticks of swings waiting for touchdown")
    for waiting, label in ((False, "on schedule"), (True, "while a swing waits")):
        distance, t = worst[waiting]
        print(f"  the plan's ZMP outside the support {label}: at worst "
              f"{distance * 1000:.2f} mm" + (f" (t = {t:.3f} s)" if distance else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A swing rule of your own: the foot lifts, steps, then sets down.

    python examples/custom_swing.py [--lift 0.2] [--distance 0.15]

The method's rules move the swing foot forward and up at once, so it travels while its
sole is still close to the ground, and both start with an acceleration the stance ankle
must react at once. This rule lifts the foot straight up for the first `--lift` fraction
of the swing, moves it forward in the middle, and sets it straight down in the last
`--lift` fraction, on quintic blends: it starts and ends at rest with zero acceleration
too.

A swing rule is a `walking.swing.SwingPlanner`: `plan(ctx)` gets where the foot lifts off,
where it lands, the apex height and the swing's duration, and returns a
`walking.references.Trajectory`, whose `evaluate(t)` gives position, velocity and
acceleration. `Walker(params, swing_planner=...)` walks with it. The script walks the
classroom gait with the method's rule and with this one and prints, for each, the swing
foot's tracking error and how far it travels forward while its sole is within 5 mm of the
ground. Exits 0 when both walks walked.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.presets import PRESETS  # noqa: E402
from walking.references import Reference, Trajectory  # noqa: E402
from walking.report import compute_metrics  # noqa: E402
from walking.swing import MidpointHermite, SwingContext, SwingPlanner  # noqa: E402
from walking.walker import Walker  # noqa: E402

NEAR_GROUND_M = 0.005  # "within 5 mm of the ground" for the travel measured


def quintic(u: float) -> tuple[float, float, float]:
    """q(u) = 10 u^3 - 15 u^4 + 6 u^5 on [0, 1] and its first two derivatives: from 0 to 1
    with zero velocity and acceleration at both ends (held outside [0, 1])."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (10 * u**3 - 15 * u**4 + 6 * u**5, 30 * u**2 - 60 * u**3 + 30 * u**4,
            60 * u - 180 * u**2 + 120 * u**3)


def bump(s: float) -> tuple[float, float, float]:
    """b(s) = 64 s^3 (1 - s)^3 and its derivatives: 0 at both ends, 1 at s = 1/2, with zero
    velocity and acceleration at both ends. With g = s (1 - s): b = 64 g^3,
    b' = 192 g^2 (1 - 2 s), b'' = 384 g ((1 - 2 s)^2 - g)."""
    if s <= 0.0 or s >= 1.0:
        return 0.0, 0.0, 0.0
    g = s * (1.0 - s)
    return 64 * g**3, 192 * g**2 * (1 - 2 * s), 384 * g * ((1 - 2 * s) ** 2 - g)


class LiftThenStep(Trajectory):
    """Up and down over the whole swing (the bump); forward only between `lift` and
    1 - `lift` of it."""

    def __init__(self, p0: np.ndarray, p1: np.ndarray, height_m: float, duration_s: float,
                 lift: float) -> None:
        self.p0, self.p1, self.height_m = p0, p1, height_m
        self._duration_s, self.lift = duration_s, lift

    @property
    def duration_s(self) -> float:
        return self._duration_s

    def evaluate(self, t: float) -> Reference:
        T, f = self._duration_s, self.lift
        s = min(max(t / T, 0.0), 1.0)
        d = self.p1 - self.p0
        # forward: a quintic over the middle (1 - 2 f) of the swing, u = (s - f) / (1 - 2 f)
        q, dq, ddq = quintic((s - f) / (1.0 - 2.0 * f))
        scale = 1.0 / ((1.0 - 2.0 * f) * T)
        position = self.p0 + d * q
        velocity = d * dq * scale
        acceleration = d * ddq * scale**2
        # up: the bump over the whole swing, above the straight blend of the end heights
        b, db, ddb = bump(s)
        position[2] += self.height_m * b
        velocity[2] += self.height_m * db / T
        acceleration[2] += self.height_m * ddb / T**2
        return Reference(position, velocity, acceleration)


class LiftThenStepPlanner(SwingPlanner):
    name = "lift, step, set down"

    def __init__(self, lift: float) -> None:
        if not 0.0 <= lift < 0.5:
            raise ValueError(f"lift = {lift}: a fraction in [0, 0.5)")
        self.lift = lift

    def plan(self, ctx: SwingContext) -> Trajectory:
        return LiftThenStep(np.asarray(ctx.lift_off_world_m, float),
                            np.asarray(ctx.touchdown_world_m, float), ctx.params.swing_height,
                            ctx.duration_s, self.lift)


def travel_near_ground_m(walker: Walker) -> float:
    """How far the swing feet moved forward, over the walk, while within NEAR_GROUND_M of
    the ground in their swings (DART's state)."""
    log = walker.log.arrays()
    total = 0.0
    for side in ("left", "right"):
        swinging = log["phase"] == f"ssp_{side}"
        low = swinging[1:] & (log[side][1:, 2] < NEAR_GROUND_M)
        step = np.linalg.norm(np.diff(log[side][:, :2], axis=0), axis=1)
        total += float(step[low].sum())
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lift", type=float, default=0.2,
                        help="fraction of the swing spent lifting before moving forward "
                             "(and setting down after)")
    parser.add_argument("--distance", type=float, default=0.15, help="walk length [m]")
    args = parser.parse_args()
    params = PRESETS["classroom"].replace(distance=args.distance)
    walked = True
    for planner in (MidpointHermite(params.swing_rule), LiftThenStepPlanner(args.lift)):
        walker = Walker(params, swing_planner=planner)
        walker.run()
        m = compute_metrics(walker.record(), 1.0, None)
        swing_mm = 1000 * max(m["lfoot_swing_rms_error_m"], m["rfoot_swing_rms_error_m"])
        print(f"{planner.name:24s} {walker.outcome:7s} swing-foot RMS error {swing_mm:.2f} mm;"
              f" forward travel within {NEAR_GROUND_M * 1000:g} mm of the ground "
              f"{1000 * travel_near_ground_m(walker):.1f} mm")
        walked &= walker.outcome == "walked"
    return 0 if walked else 1


if __name__ == "__main__":
    sys.exit(main())

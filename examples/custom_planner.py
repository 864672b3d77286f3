"""A CoM planner of your own: the method's plan with a quintic instead of a cubic.

    python examples/custom_planner.py [--distance 0.25]

The method moves the CoM rest to rest on one cubic per double support: its acceleration
jumps at both ends, and so does the ZMP it asks for. A quintic with zero velocity and
acceleration at both ends starts and stops smoothly. The planner is a
`walking.com_planners.CoMPlanner` whose `phase_plan(ctx)` returns the phase's trajectory;
the walker calls it at every phase start (`Walker(params, com_planner=...)`). Prints both
planners' CoM tracking on the classroom gait; exits 0 when both walked.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from walking.com_planners import (  # noqa: E402
    CoMPlanner,
    HermitePlanner,
    PlanContext,
    com_target,
)
from walking.feasibility import nominal_plan  # noqa: E402
from walking.fsm import Phase  # noqa: E402
from walking.presets import PRESETS  # noqa: E402
from walking.references import Reference  # noqa: E402
from walking.report import compute_metrics  # noqa: E402
from walking.walker import Walker  # noqa: E402


class Quintic:
    """p0 -> p1 in T with zero velocity and acceleration at both ends:
    p = p0 + (p1 - p0) (10 s^3 - 15 s^4 + 6 s^5), s = t / T (held beyond T)."""

    def __init__(self, p0: np.ndarray, p1: np.ndarray, duration_s: float) -> None:
        self.p0, self.p1, self._duration_s = p0, p1, duration_s

    @property
    def duration_s(self) -> float:
        return self._duration_s

    def evaluate(self, t: float) -> Reference:
        T = self._duration_s
        s = min(max(t / T, 0.0), 1.0)
        d = self.p1 - self.p0
        shape = 10 * s**3 - 15 * s**4 + 6 * s**5
        rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        curvature = (60 * s - 180 * s**2 + 120 * s**3) / T**2
        return Reference(self.p0 + d * shape, d * rate, d * curvature)

    def positions(self, ts: np.ndarray) -> np.ndarray:
        return np.array([self.evaluate(t).position for t in ts])

    def samples(self, dt_s: float) -> np.ndarray:
        n = int(round(self._duration_s / dt_s)) + 1
        return np.array([np.array(self.evaluate(k * dt_s)) for k in range(n)])


class QuinticPlanner(CoMPlanner):
    """The method's targets (walking.com_planners.com_target, and between the feet at the
    end), reached on quintics; single supports and stands hold as the method's planner
    does."""

    name = "quintic"

    def __init__(self) -> None:
        self._method = HermitePlanner()

    def phase_plan(self, ctx: PlanContext):
        spec = ctx.spec
        if spec.phase is not Phase.DSP:
            return self._method.phase_plan(ctx)  # single supports and stands hold
        p, side, feet = ctx.params, spec.support_side, ctx.feet_world_m
        if side is None:  # the last double support: between the feet
            target = (feet["left"] + feet["right"]) / 2
            target[2] = p.com_height
        else:
            target = com_target(side, feet[side], ctx.feet_yaw_rad[side], p.offset,
                                p.com_height)
        return Quintic(np.asarray(ctx.com_world_m, float), target, spec.duration_s)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distance", type=float, default=0.25, help="walk length [m]")
    args = parser.parse_args()
    params = PRESETS["classroom"].replace(distance=args.distance)
    walked = True
    for label, planner in (("the method's cubic", HermitePlanner()),
                           ("a quintic", QuinticPlanner())):
        walker = Walker(params, com_planner=planner)
        walker.run()
        m = compute_metrics(walker.record(), 1.0, None)
        # The plan alone, sampled every 2 ms: how much its acceleration jumps between samples.
        plan = np.array([s.com for s in nominal_plan(params, planner)])
        jump = np.linalg.norm(np.diff(plan[:, 2], axis=0), axis=1).max()
        print(f"{label:20s} {walker.outcome:7s} CoM RMS error {m['com_rms_error_m'] * 1000:.2f}"
              f" mm; the plan's largest acceleration jump in 2 ms: {jump:.3f} m/s^2")
        walked &= walker.outcome == "walked"
    return 0 if walked else 1


if __name__ == "__main__":
    sys.exit(main())

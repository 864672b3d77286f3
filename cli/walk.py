"""`python -m walking`: one headless walk, results written to --out.

The flags are cli.flags' (every WalkParams field, a preset first); a bad value prints one
line naming the flag and its range and exits with code 2. The exit code says how the
walk ended (EXIT_CODES).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING

from cli.flags import EXIT_USAGE, build_parser, check_max_time, params_from_args
from view import REPLAY_FILE
from walking.errors import ParameterError

if TYPE_CHECKING:
    from cli.helpers import Helpers
    from walking.walker import Walker

# Walker.outcome -> exit code. "stopped": --max-time ended the run before the walk did.
EXIT_CODES = {"walked": 0, "fell": 3, "fault": 4, "stopped": 5}
# The QP's torques meet their bounds to its tolerance; the summary names joints beyond
# the limit by more than this fraction.
TORQUE_REPORT_SLACK = 1e-6


class _Stages:
    """Wall time of the CLI's stages [s], each from the end of the one before."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self._last = time.perf_counter()

    def done(self, name: str) -> None:
        now = time.perf_counter()
        self.seconds[name] = now - self._last
        self._last = now


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        params = params_from_args(args)
        check_max_time(args.max_time)
    except ParameterError as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_USAGE
    stages = _Stages()
    # Imported here so that --help and bad flags answer without loading the simulator
    # (walking.report, used once the walk is over, loads with the rest: "imports").
    from cli.helpers import Helpers
    from walking import report  # noqa: F401
    from walking.walker import Walker

    stages.done("imports")
    walker = Walker(params)
    walker.schedule_pushes(args.push)
    for push in args.push:
        print(f"push: {push}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
    stages.done("setup")
    # The feasibility check, the figures and replay.html are made beside the walk
    # (cli.helpers): the stages after the walk are the time waited for them.
    helpers = Helpers(walker, feasibility=not args.no_feasibility, out=args.out,
                      replay_file=None if args.no_replay else REPLAY_FILE,
                      plots=not args.no_plots)
    try:
        return _walk_and_write(args, walker, helpers, stages)
    except BaseException:  # Ctrl+C, or a bug: the helpers end with the CLI
        helpers.stop()
        raise


def _walk_and_write(args: argparse.Namespace, walker: Walker, helpers: Helpers,
                    stages: _Stages) -> int:
    """The walk, its summary and its files (`main`'s part once the helpers run)."""
    from walking import report

    start = time.perf_counter()
    walker.run(args.max_time, each_phase=lambda: helpers.send_log(walker))
    wall = time.perf_counter() - start
    stages.done("walk")
    feasibility = helpers.feasibility()
    if feasibility is not None:
        print(feasibility.summary())
    stages.done("feasibility")
    record = walker.record()
    metrics = report.compute_metrics(record, wall, feasibility)
    outcome, reason, when = walker.outcome, walker.outcome_reason, walker.outcome_time_s
    at = f"t = {when:.3f} s" if when is not None else ""
    status = {"walked": "walked and ended standing",
              "fell": f"FELL at {at} ({reason})",
              "fault": f"FAULT at {at}: the controller stopped the walk ({reason})",
              "stopped": f"STOPPED at {at} ({reason}) before the walk ended"}[outcome]
    print(f"preset {args.preset}: {status}")
    missed = metrics["missed_touchdowns"]
    print(f"  steps {metrics['steps_completed']}/{metrics['steps_planned']} landed"
          f"{f', {missed} swings timed out in the air' if missed else ''}, "
          f"CoM travel {metrics['distance_walked_m']:.3f} m at "
          f"{metrics['walking_speed_m_s']:.3f} m/s (first lift-off to last touchdown), "
          f"heading {metrics['final_heading_deg']:.1f} deg, sim {metrics['sim_time_s']:.2f} s, "
          f"wall {wall:.2f} s, real-time factor {metrics['real_time_factor']:.2f}")
    print(f"  CoM RMS error {metrics['com_rms_error_m'] * 1000:.1f} mm, "
          f"swing-foot RMS error L {metrics['lfoot_swing_rms_error_m'] * 1000:.1f} mm / "
          f"R {metrics['rfoot_swing_rms_error_m'] * 1000:.1f} mm")
    print(f"  QP solve median {metrics['qp_solve_us_median']:.0f} us, p99 "
          f"{metrics['qp_solve_us_p99']:.0f} us, failures {metrics['qp_failures']}")
    if walker.params.step_adjustment != "off" or metrics["adjusted_steps"]:
        print(f"  step adjustment: {metrics['adjusted_steps']} steps moved, "
              f"{metrics['step_adjustment_solves']} solves, "
              f"{metrics['step_adjustment_us_per_tick']:.1f} us per tick on average; the "
              f"DCM at most {metrics['dcm_error_max_m'] * 1000:.0f} mm from its plan")
    over_torque = [n for n, j in metrics["joints"].items() if j["tau_qp_peak_nm"]
                   > j["tau_limit_nm"] * (1 + TORQUE_REPORT_SLACK)]
    print(f"  joints: {metrics['joint_limit_violation_ticks']} ticks with a joint beyond its "
          f"range by more than {metrics['joint_limit_tolerance_rad'] * 1000:g} mrad; "
          + (f"the QP asked for more than the torque limit at {', '.join(over_torque)}"
             if over_torque else "QP torques within the limits"))
    if args.out is None:
        helpers.wait()
    else:
        out = args.out
        helpers.finish(walker)
        report.write_metrics(metrics, out / "metrics.json")
        stages.done("metrics")
        report.write_csv(record.log, out / "trajectory.csv")
        report.write_joints_csv(record.log, walker.robot.joint_names, out / "joints.csv")
        stages.done("csv")
        helper_seconds = helpers.wait()
        stages.done("figures_and_replay")
        # Again, with every stage's time (benchmarks/cli_stages.py reads them): the
        # CLI's own (the stages after the walk: what it waited for) and the helpers'.
        metrics["process_stages_s"] = stages.seconds
        metrics["helper_stages_s"] = helper_seconds
        report.write_metrics(metrics, out / "metrics.json")
        print(f"  results in {out}/")
    for warning in helpers.warnings:
        sys.stderr.write(f"warning: {warning}\n")
    return EXIT_CODES[outcome]

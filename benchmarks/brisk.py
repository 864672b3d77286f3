"""The search for `brisk`: a few gaits around it, each a `python -m walking` run over 10 m
judged from the files it wrote (DART's state in trajectory.csv and joints.csv, the plan's
feasibility check in metrics.json), against issue 22's bars.

    python benchmarks/brisk.py [--only SUBSTRING] [--distance 10] [--out DIR]

Bars: speed >= 0.4 m/s (CoM travel from the first lift-off to the last touchdown, over
that time), CoM RMS <= 10 mm and swing-foot RMS <= 5 mm against the plan, every joint
inside its range (at most POSITION_SLACK_RAD beyond it, DART's end stops are soft),
velocity and torque limit, and the plan passing walking.feasibility's check. Printed as a
markdown table and written to benchmarks/brisk_results.json (with the load).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.planners import judge, read_csv  # noqa: E402
from cli.walk import main as cli_main  # noqa: E402
from walking import model as M  # noqa: E402

SPEED_MIN_M_S = 0.4
COM_RMS_MAX_MM = 10.0
SWING_RMS_MAX_MM = 5.0
# DART's joint limits are soft stops: a few microradians beyond them are contact, not a
# range broken (planners.py's runs reach 0.03 mrad).
POSITION_SLACK_RAD = 1e-4

# name -> CLI arguments (each also gets --distance)
RUNS = {
    "fast, step 0.15 m, T_SSP 0.31 s, travel 0.1 m": [
        "--preset", "fast", "--step-length", "0.15", "--t-ssp", "0.31", "--zmp-travel", "0.1"],
    "fast, step 0.15 m, T_SSP 0.305 s, travel 0.1 m": [
        "--preset", "fast", "--step-length", "0.15", "--t-ssp", "0.305", "--zmp-travel", "0.1"],
    "brisk": ["--preset", "brisk"],  # the same at T_SSP 0.3 s, apex 0.015 m
}


def limits(out: Path) -> dict:
    """How close DART's joints came to their URDF position, velocity and torque limits."""
    jt = read_csv(out / "joints.csv")
    robot = M.load_robot_model()
    beyond, velocity, torque = 0.0, 0.0, 0.0
    for j, name in enumerate(robot.joint_names):
        q = jt[f"q_{name}"]
        beyond = max(beyond, float(np.max(np.maximum(robot.lower_position_rad[j] - q,
                                                     q - robot.upper_position_rad[j]))))
        velocity = max(velocity, float(np.abs(jt[f"dq_{name}"]).max()
                                       / robot.velocity_limit_rad_s[j]))
        torque = max(torque, float(np.abs(jt[f"tau_{name}"]).max() / robot.effort_limit_nm[j]))
    return {"joint_beyond_range_mrad": max(beyond, 0.0) * 1000,
            "velocity_over_limit": velocity, "torque_over_limit": torque}


def meets(r: dict) -> bool:
    return (r["outcome"] == "walked" and r["speed_m_s"] >= SPEED_MIN_M_S
            and r["com_rms_mm"] <= COM_RMS_MAX_MM and r["swing_rms_mm"] <= SWING_RMS_MAX_MM
            and r["joint_beyond_range_mrad"] <= POSITION_SLACK_RAD * 1000
            and r["velocity_over_limit"] <= 1.0 and r["torque_over_limit"] <= 1.0 + 1e-9
            and bool(r["plan_feasible"]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", default="", help="only the runs whose name contains this")
    parser.add_argument("--distance", default="10", help="walk length [m]")
    parser.add_argument("--out", type=Path, default=None, help="where the runs' files go")
    args = parser.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="brisk-"))
    results_path = Path(__file__).resolve().parent / "brisk_results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    print("| run | outcome | steps | speed [m/s] | CoM RMS [mm] | swing RMS [mm] | beyond "
          "range [mrad] | velocity / limit | torque / limit | plan check | all bars |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, flags in RUNS.items():
        if args.only not in name:
            continue
        flags = [*flags, "--distance", args.distance]
        out = root / name.replace(" ", "_").replace(",", "")
        load_before = os.getloadavg()[0]
        with contextlib.redirect_stdout(io.StringIO()):  # the table only
            cli_main([*flags, "--no-plots", "--no-replay", "--out", str(out)])
        r = judge(out) | limits(out)
        r["command"] = "python -m walking " + " ".join(flags)
        r["load_1min"] = [load_before, os.getloadavg()[0]]
        r["meets_every_bar"] = meets(r)
        results[name] = r
        print(f"| {name} | {r['outcome']} | {r['steps']} | {r['speed_m_s']:.3f} | "
              f"{r['com_rms_mm']:.1f} | {r['swing_rms_mm']:.1f} | "
              f"{r['joint_beyond_range_mrad']:.2f} | {r['velocity_over_limit']:.2f} | "
              f"{r['torque_over_limit']:.2f} | "
              f"{'passes' if r['plan_feasible'] else 'fails'} | "
              f"{'yes' if r['meets_every_bar'] else 'no'} |", flush=True)
    results_path.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {results_path}; load {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The two CoM planners side by side, and the speed and turning tables of the README.

    python benchmarks/planners.py [--only SUBSTRING] [--out DIR]

Every row is a `python -m walking` run (cli.walk.main, into DIR/<row>/), judged from
the files it wrote, as anyone would judge it: trajectory.csv and joints.csv for the walk
(DART's state), metrics.json for the plan's feasibility check. Printed as a markdown
table and written to benchmarks/planner_results.json.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cli.walk import main as cli_main  # noqa: E402
from walking import model as M  # noqa: E402

# name -> CLI arguments
RUNS = {
    "classroom, hermite": ["--preset", "classroom"],
    "classroom, zmp-preview": ["--preset", "classroom", "--com-planner", "zmp-preview"],
    "seed-feasible, hermite": ["--preset", "seed-feasible"],
    "seed-feasible, zmp-preview": ["--preset", "seed-feasible", "--com-planner", "zmp-preview"],
    "fast, hermite": ["--preset", "fast", "--com-planner", "hermite"],
    "fast, zmp-preview": ["--preset", "fast"],
    "fast 10 m": ["--preset", "fast", "--distance", "10"],
    "fast 10 m, T_SSP 0.3 s": ["--preset", "fast", "--distance", "10", "--t-ssp", "0.3"],
    "fast 10 m, step 0.15 m, T_SSP 0.25 s": ["--preset", "fast", "--distance", "10",
                                             "--step-length", "0.15", "--t-ssp", "0.25"],
    "classroom 1 m, turn 90 deg": ["--preset", "classroom", "--distance", "1",
                                   "--turn-deg", "90"],
    "fast 1 m, turn 90 deg": ["--preset", "fast", "--distance", "1", "--turn-deg", "90"],
    "fast 10 m, turn -175 deg": ["--preset", "fast", "--distance", "10",
                                 "--turn-deg", "-175"],
}


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    columns = {}
    for j, name in enumerate(header):
        values = [r[j] for r in body]
        try:
            columns[name] = np.array(values, dtype=float)
        except ValueError:
            columns[name] = np.array(values)
    return columns


def judge(out: Path) -> dict:
    """The walk's figures from its CSVs (and the plan's verdict from metrics.json)."""
    tr = read_csv(out / "trajectory.csv")
    jt = read_csv(out / "joints.csv")
    metrics = json.loads((out / "metrics.json").read_text())
    xyz = ("x", "y", "z")
    com = np.column_stack([tr[f"com_{a}"] for a in xyz])
    com_des = np.column_stack([tr[f"com_des_{a}"] for a in xyz])
    swinging = np.char.startswith(tr["phase"].astype(str), "ssp")
    first = int(np.argmax(swinging))
    last = min(len(swinging) - 1 - int(np.argmax(swinging[::-1])) + 1, len(swinging) - 1)
    speed = np.linalg.norm(com[last, :2] - com[first, :2]) / (tr["t"][last] - tr["t"][first])
    swing_rms = []
    for foot, side in (("lfoot", "left"), ("rfoot", "right")):
        mask = tr["phase"] == f"ssp_{side}"
        actual = np.column_stack([tr[f"{foot}_{a}"] for a in xyz])[mask]
        desired = np.column_stack([tr[f"{foot}_des_{a}"] for a in xyz])[mask]
        swing_rms.append(float(np.sqrt(np.mean(np.sum((actual - desired) ** 2, axis=1))))
                         if mask.any() else math.nan)
    robot = M.load_robot_model()
    beyond = 0.0
    torque_ratio = 0.0
    for j, name in enumerate(robot.joint_names):
        q = jt[f"q_{name}"]
        beyond = max(beyond, float(np.max(np.maximum(robot.lower_position_rad[j] - q,
                                                     q - robot.upper_position_rad[j]))))
        torque_ratio = max(torque_ratio, float(np.abs(jt[f"tau_{name}"]).max()
                                               / robot.effort_limit_nm[j]))
    feasibility = metrics["feasibility"]
    heading = math.degrees((tr["lfoot_yaw"][-1] + tr["rfoot_yaw"][-1]) / 2)
    return {
        "outcome": metrics["outcome"], "outcome_time_s": metrics["outcome_time_s"],
        "steps": f"{metrics['steps_completed']}/{metrics['steps_planned']}",
        "speed_m_s": float(speed),
        "com_rms_mm": float(np.sqrt(np.mean(np.sum((com - com_des) ** 2, axis=1)))) * 1000,
        "swing_rms_mm": max(swing_rms) * 1000,
        "joint_beyond_range_mrad": max(beyond, 0.0) * 1000,
        "torque_over_limit": torque_ratio,
        "final_heading_deg": heading,
        "plan_feasible": feasibility["feasible"] if feasibility else None,
        "plan_zmp_outside_mm": feasibility["max_zmp_outside_m"] * 1000 if feasibility else None,
        "plan_violations": [v["requirement"] for v in feasibility["violations"]]
        if feasibility else None,
        "wall_time_s": metrics["wall_time_s"], "sim_time_s": metrics["sim_time_s"],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", default="", help="only the runs whose name contains this")
    parser.add_argument("--out", type=Path, default=None, help="where the runs' files go")
    args = parser.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="planners-"))
    results_path = Path(__file__).resolve().parent / "planner_results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    print("| run | outcome | steps | speed [m/s] | CoM RMS [mm] | swing RMS [mm] | "
          "plan's ZMP outside [mm] | plan feasible | final heading [deg] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, flags in RUNS.items():
        if args.only not in name:
            continue
        out = root / name.replace(" ", "_").replace(",", "")
        with contextlib.redirect_stdout(io.StringIO()):  # the table only
            cli_main([*flags, "--no-plots", "--no-replay", "--out", str(out)])
        r = judge(out)
        r["command"] = "python -m walking " + " ".join(flags)
        results[name] = r
        print(f"| {name} | {r['outcome']} | {r['steps']} | {r['speed_m_s']:.3f} | "
              f"{r['com_rms_mm']:.1f} | {r['swing_rms_mm']:.1f} | "
              f"{r['plan_zmp_outside_mm']:.0f} | {r['plan_feasible']} | "
              f"{r['final_heading_deg']:.1f} |", flush=True)
    results_path.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {results_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The push target, checked from the files `python -m walking` writes.

    python benchmarks/dcm_target.py [--preset fast] [--distance 2] [--impulse 10]
        [--settings dcm,off] [--at ssp-mid] [--directions 0,45,...] [--out DIR]

For each setting and direction this runs, in a fresh process,

    python -m walking --preset P --distance D --step-adjustment S --push T:I:DIR \
        --no-plots --no-replay --no-feasibility --out OUT/S_T_DIR

and judges the run from its files: the exit code (0 = walked), the goal reached (the
feet's last positions in trajectory.csv side by side at the walk's end, x = distance,
within 2 cm), every joint inside its URDF range (joints.csv q against the model's limits,
1 mrad tolerance: DART's end stops let a joint sit a fraction of a milliradian past) and
every applied torque within its limit (joints.csv tau against the URDF effort). --at
names the moment: ssp-early / ssp-mid / ssp-late (25 / 50 / 75 % of the second single
support), dsp-mid (the second double support), ssp3-mid (the third single support, the
other foot swinging), all at their nominal times.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from walking.fsm import (  # noqa: E402
    INITIAL_STAND_S,
    mid_second_double_support_s,
    mid_second_single_support_s,
)
from walking.model import load_robot_model  # noqa: E402
from walking.presets import PRESETS  # noqa: E402

GOAL_TOLERANCE_M = 0.02
JOINT_TOLERANCE_RAD = 1e-3
TORQUE_SLACK = 1e-6


def moment_s(p, at: str) -> float:
    """Nominal time of a moment of the walk (module docstring)."""
    ssp2 = INITIAL_STAND_S + 2 * p.t_dsp + p.t_ssp  # the second swing starts
    return {"ssp-early": ssp2 + 0.25 * p.t_ssp,
            "ssp-mid": mid_second_single_support_s(p.t_dsp, p.t_ssp),
            "ssp-late": ssp2 + 0.75 * p.t_ssp,
            "dsp-mid": mid_second_double_support_s(p.t_dsp, p.t_ssp),
            "ssp3-mid": ssp2 + p.t_ssp + p.t_dsp + 0.5 * p.t_ssp}[at]


def judge(out: Path, distance: float, spread: float, robot) -> dict:
    traj = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True, dtype=None,
                         encoding=None)
    last = traj[-1]
    feet = np.array([[last["lfoot_x"], last["lfoot_y"]], [last["rfoot_x"], last["rfoot_y"]]])
    goal = np.array([[distance, spread], [distance, -spread]])
    goal_error = float(np.abs(feet - goal).max())
    joints = np.loadtxt(out / "joints.csv", delimiter=",", skiprows=1)
    na = robot.na
    q = joints[:, 8:8 + na]
    tau = joints[:, 8 + 2 * na:8 + 3 * na]
    beyond = np.maximum(robot.lower_position_rad - q, q - robot.upper_position_rad).max()
    torque_ratio = (np.abs(tau) / robot.effort_limit_nm).max()
    metrics = json.loads((out / "metrics.json").read_text())
    return {"goal_error_m": goal_error, "goal_reached": goal_error <= GOAL_TOLERANCE_M,
            "joint_beyond_range_rad": float(beyond),
            "joints_in_range": bool(beyond <= JOINT_TOLERANCE_RAD),
            "torque_over_limit_ratio": float(torque_ratio),
            "torques_in_limits": bool(torque_ratio <= 1 + TORQUE_SLACK),
            "adjusted_steps": metrics.get("adjusted_steps"),
            "sim_time_s": metrics["sim_time_s"], "wall_time_s": metrics["wall_time_s"],
            "step_adjustment_us_per_tick": metrics.get("step_adjustment_us_per_tick"),
            "step_adjustment_solve_us_median": metrics.get("step_adjustment_solve_us_median"),
            "outcome_reason": metrics["outcome_reason"]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="fast")
    parser.add_argument("--distance", type=float, default=2.0)
    parser.add_argument("--impulse", type=float, default=10.0)
    parser.add_argument("--settings", default="dcm,off")
    parser.add_argument("--at", default="ssp-mid")
    parser.add_argument("--directions", default="0,45,90,135,180,225,270,315")
    parser.add_argument("--out", type=Path, default=Path("runs/dcm_target"))
    args = parser.parse_args()
    robot = load_robot_model()
    p = PRESETS[args.preset]
    at_s = round(moment_s(p, args.at), 4)
    rows = []
    for setting in args.settings.split(","):
        for direction in args.directions.split(","):
            out = args.out / f"{args.preset}_{setting}_{args.at}_{direction}"
            cmd = [sys.executable, "-m", "walking", "--preset", args.preset, "--distance",
                   f"{args.distance:g}", "--step-adjustment", setting, "--push",
                   f"{at_s:g}:{args.impulse:g}:{direction}", "--no-plots", "--no-replay",
                   "--no-feasibility", "--out", str(out)]
            done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
            row = {"command": " ".join(cmd[1:]), "setting": setting, "at": args.at,
                   "push_time_s": at_s, "direction_deg": float(direction),
                   "exit_code": done.returncode}
            row.update(judge(out, args.distance, p.spread, robot))
            row["passed"] = (done.returncode == 0 and row["goal_reached"]
                             and row["joints_in_range"] and row["torques_in_limits"])
            rows.append(row)
            print(f"{setting:3s} {args.at} {direction:>3s} deg: exit {done.returncode}, goal "
                  f"{row['goal_error_m'] * 1000:.0f} mm, joints beyond "
                  f"{row['joint_beyond_range_rad'] * 1000:.2f} mrad, |tau|/limit "
                  f"{row['torque_over_limit_ratio']:.3f}, adjusted {row['adjusted_steps']}, "
                  f"{row['outcome_reason']}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    name = f"{args.preset}_{args.at}_{args.impulse:g}ns.json"
    (args.out / name).write_text(json.dumps(rows, indent=1) + "\n")
    print(f"written {args.out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

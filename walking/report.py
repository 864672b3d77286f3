"""What a run writes: metrics.json, trajectory.csv and joints.csv, from a RunRecord of the
walk (walking.run_record); the method's figures are walking.figures'."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from walking import model as M
from walking.contact_metrics import contact_metrics
from walking.feasibility import FeasibilityReport
from walking.joints import JOINT_LIMIT_TOLERANCE_RAD, violation_rad
from walking.recorder import Recorder
from walking.run_record import RunRecord

CSV_COLUMNS = (
    ["t", "phase"]
    + [f"com_des_{a}" for a in "xyz"] + [f"com_{a}" for a in "xyz"]
    + [f"lfoot_des_{a}" for a in "xyz"] + [f"lfoot_{a}" for a in "xyz"]
    + [f"rfoot_des_{a}" for a in "xyz"] + [f"rfoot_{a}" for a in "xyz"]
    + ["f_left_z", "f_right_z", "qp_solve_us", "qp_status"]
    + ["lfoot_yaw_des", "lfoot_yaw", "rfoot_yaw_des", "rfoot_yaw"]
    + ["dcm_x", "dcm_y", "dcm_des_x", "dcm_des_y"]
)
# joints.csv's floating-base columns: Pinocchio's q[:7] from DART's state (position [m],
# orientation quaternion x y z w).
BASE_COLUMNS = ("base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw")


def joints_csv_columns(joint_names: tuple[str, ...]) -> list[str]:
    """joints.csv's header: t, the floating base (BASE_COLUMNS), then q_<joint>,
    dq_<joint>, tau_<joint> for every actuated joint (URDF names, the model's order)."""
    return (["t", *BASE_COLUMNS] + [f"q_{n}" for n in joint_names]
            + [f"dq_{n}" for n in joint_names] + [f"tau_{n}" for n in joint_names])


def rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS of the Euclidean distance between two (n, 3) position series."""
    if len(a) == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def walking_speed_m_s(t_s: np.ndarray, phases: np.ndarray, com_m: np.ndarray) -> float:
    """The walk's average speed: the CoM's horizontal displacement (DART's) from the first
    lift-off to the last touchdown, over that time. NaN without a completed swing."""
    swinging = np.char.startswith(phases.astype(str), "ssp")
    if swinging.sum() < 2:
        return float("nan")
    first = int(np.argmax(swinging))
    last = len(swinging) - 1 - int(np.argmax(swinging[::-1]))  # the last swinging tick
    last = min(last + 1, len(swinging) - 1)  # touchdown: the tick after it
    elapsed = t_s[last] - t_s[first]
    if elapsed <= 0:
        return float("nan")
    return float(np.linalg.norm(com_m[last, :2] - com_m[first, :2]) / elapsed)


def compute_metrics(record: RunRecord, wall_time_s: float,
                    feasibility: FeasibilityReport | None) -> dict[str, Any]:
    """metrics.json's content for `record` (walking.run_record; `Walker.record()`), whose
    walk took `wall_time_s` (NaN where it is not known: the app paces its walk)."""
    arr = record.log.arrays()
    stats = record.stats
    solve = stats.qp_solve_us.values() if len(stats.qp_solve_us) else np.array([np.nan])
    tick = stats.tick_us.values() if len(stats.tick_us) else np.array([np.nan])
    iterations = stats.qp_iterations.values()
    adjust_us = stats.step_adjustment_us.values()
    robot = record.robot
    names = robot.joint_names
    swing_err = {}
    for s in M.SIDES:
        mask = np.array([ph == f"ssp_{s}" for ph in arr["phase"]], dtype=bool)
        swing_err[s] = rms(arr[s][mask], arr[f"{s}_des"][mask]) if mask.any() else float("nan")
    com = arr["com"]
    sim_time = record.time_s
    beyond = violation_rad(arr["q_joints"], robot.lower_position_rad, robot.upper_position_rad)
    joints = joint_metrics(record, arr, beyond)
    return {
        "outcome": record.outcome or "running",
        "outcome_reason": record.outcome_reason,
        "outcome_time_s": record.outcome_time_s,
        "fell": record.fell,
        "fall_time_s": record.fall_time_s,
        "fall_reason": record.fall_reason,
        "fault": record.fault,
        "finished_standing": record.outcome == "walked",
        # the CoM's horizontal displacement over the run, from DART
        "distance_walked_m": float(np.linalg.norm(com[-1, :2] - com[0, :2])) if len(com)
        else 0.0,
        "walking_speed_m_s": walking_speed_m_s(arr["t"], arr["phase"], com),
        # the feet's mean heading at the end (DART's state) [deg]
        "final_heading_deg": float(np.degrees((arr["left_yaw"][-1] + arr["right_yaw"][-1]) / 2))
        if len(com) else float("nan"),
        # swings that ended with DART reporting the foot on the ground / in the air
        "steps_completed": stats.steps_completed,
        "missed_touchdowns": stats.missed_touchdowns,
        "steps_planned": sum(1 for s in record.schedule if s.phase.swing_side),
        "com_rms_error_m": rms(com, arr["com_des"]),
        "com_z_min_m": float(com[:, 2].min()) if len(com) else float("nan"),
        "com_z_max_m": float(com[:, 2].max()) if len(com) else float("nan"),
        "lfoot_rms_error_m": rms(arr["left"], arr["left_des"]),
        "rfoot_rms_error_m": rms(arr["right"], arr["right_des"]),
        "lfoot_swing_rms_error_m": swing_err["left"],
        "rfoot_swing_rms_error_m": swing_err["right"],
        "sim_time_s": sim_time,
        "wall_time_s": wall_time_s,
        "real_time_factor": sim_time / wall_time_s if wall_time_s > 0 else float("nan"),
        "tick_us_median": float(np.median(tick)),
        "tick_us_p99": float(np.percentile(tick, 99)),
        "qp_solve_us_median": float(np.median(solve)),
        "qp_solve_us_p99": float(np.percentile(solve, 99)),
        "qp_iterations_median": float(np.median(iterations)) if len(iterations)
        else float("nan"),
        "qp_failures": stats.qp_failures,
        # DCM step adjustment (walking.balance): steps that landed moved (and the walk
        # re-planned from them), its QP's failures, the ticks that solved it and their wall
        # time (QP and swing re-plan) [us], its wall time averaged over every tick [us]
        "adjusted_steps": stats.adjusted_steps,
        "step_adjustment_failures": stats.step_adjustment_failures,
        "step_adjustment_solves": len(adjust_us),
        "step_adjustment_solve_us_median": float(np.median(adjust_us)) if len(adjust_us)
        else float("nan"),
        "step_adjustment_us_per_tick": stats.step_adjustment_s * 1e6 / len(tick)
        if len(stats.tick_us) else float("nan"),
        # the measured DCM's largest distance to the plan's [m]
        "dcm_error_max_m": float(np.hypot(*(arr["dcm"] - arr["dcm_des"]).T).max())
        if len(com) else float("nan"),
        "qp_cold_restarts": stats.qp_cold_restarts,
        # the QP's torques before any clipping
        "peak_torque_nm": dict(zip(names, stats.peak_tau_nm.tolist(), strict=True)),
        "torque_limit_nm": dict(zip(names, robot.effort_limit_nm.tolist(), strict=True)),
        # ticks with any joint more than JOINT_LIMIT_TOLERANCE_RAD beyond its range
        "joint_limit_violation_ticks": int(np.count_nonzero(
            (beyond > JOINT_LIMIT_TOLERANCE_RAD).any(axis=1))),
        "joint_limit_tolerance_rad": JOINT_LIMIT_TOLERANCE_RAD,
        "joints": joints,
        # DART's contacts over the walk (contact_metrics) and its contact solver
        "contacts": {**contact_metrics(arr["contacts"], arr["phase"],
                                       record.params.ground_friction),
                     "contact_solver": record.params.contact_solver,
                     "contact_solver_stats": record.contact_solver_stats},
        "feasibility": feasibility.to_dict() if feasibility is not None else None,
        "parameters": record.params.to_dict(),
    }


def joint_metrics(record: RunRecord, arr: dict[str, np.ndarray], beyond: np.ndarray
                  ) -> dict[str, dict[str, Any]]:
    """Per actuated joint: its range and the positions reached (DART's state), the peak
    speed and its limit, the QP's peak |tau| before clipping and the applied peak, the
    torque limit, and the ticks spent more than JOINT_LIMIT_TOLERANCE_RAD beyond the
    range (`beyond`: violation_rad of the logged positions, (ticks, na))."""
    robot, stats = record.robot, record.stats
    q, dq, tau = arr["q_joints"], arr["dq_joints"], arr["tau"]
    ticks = len(q) > 0
    out = {}
    for j, name in enumerate(robot.joint_names):
        out[name] = {
            "lower_rad": float(robot.lower_position_rad[j]),
            "upper_rad": float(robot.upper_position_rad[j]),
            "q_min_rad": float(q[:, j].min()) if ticks else None,
            "q_max_rad": float(q[:, j].max()) if ticks else None,
            "max_beyond_range_rad": float(beyond[:, j].max()) if ticks else 0.0,
            "joint_limit_violation_ticks": int(np.count_nonzero(
                beyond[:, j] > JOINT_LIMIT_TOLERANCE_RAD)),
            "dq_peak_rad_s": float(np.abs(dq[:, j]).max()) if ticks else 0.0,
            "velocity_limit_rad_s": float(robot.velocity_limit_rad_s[j]),
            "tau_qp_peak_nm": float(stats.peak_tau_nm[j]),
            "tau_applied_peak_nm": float(np.abs(tau[:, j]).max()) if ticks else 0.0,
            "tau_limit_nm": float(robot.effort_limit_nm[j]),
        }
    return out


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def write_metrics(metrics: dict[str, Any], path: Path) -> None:
    path.write_text(json.dumps(_json_safe(metrics), indent=2) + "\n")


def write_csv(log: Recorder, path: Path) -> None:
    """trajectory.csv: one row per tick of `log` (CSV_COLUMNS)."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        a = log.arrays()
        numbers = np.column_stack([a["com_des"], a["com"], a["left_des"], a["left"],
                                   a["right_des"], a["right"]])
        for i in range(len(log)):
            writer.writerow(
                [f"{a['t'][i]:.4f}", a["phase"][i]]
                + [f"{v:.6f}" for v in numbers[i]]
                + [f"{a['f_left_z'][i]:.3f}", f"{a['f_right_z'][i]:.3f}",
                   f"{a['qp_solve_us'][i]:.1f}", a["qp_status"][i]]
                + [f"{a[k][i]:.6f}" for k in ("left_yaw_des", "left_yaw", "right_yaw_des",
                                              "right_yaw")]
                + [f"{v:.6f}" for v in (*a["dcm"][i], *a["dcm_des"][i])])


def write_joints_csv(log: Recorder, joint_names: tuple[str, ...], path: Path) -> None:
    """joints.csv: one row per tick of `log`, t, the floating base's pose, then every
    actuated joint's (`joint_names`, the model's order) position [rad] and velocity
    [rad/s] from DART's state and the torque applied [N m]."""
    a = log.arrays()
    table = np.column_stack([a["t"], a["q_base"], a["q_joints"], a["dq_joints"], a["tau"]])
    na = len(joint_names)
    fmt = (["%.4f"] + ["%.6f"] * len(BASE_COLUMNS) + ["%.6f"] * na + ["%.5f"] * na
           + ["%.4f"] * na)
    np.savetxt(path, table, fmt=fmt, delimiter=",",
               header=",".join(joints_csv_columns(joint_names)), comments="")

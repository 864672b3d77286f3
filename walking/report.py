"""What a run writes: metrics.json, trajectory.csv, joints.csv and the method's figures as
PNGs."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from walking import model as M
from walking.feasibility import FeasibilityReport
from walking.joints import JOINT_LIMIT_TOLERANCE_RAD, violation_rad
from walking.observe import CONTACT_READING_FIELDS, NO_NORMAL_FORCE_N
from walking.params import TIME_STEP_S, WalkParams
from walking.walker import Walker

CSV_COLUMNS = (
    ["t", "phase"]
    + [f"com_des_{a}" for a in "xyz"] + [f"com_{a}" for a in "xyz"]
    + [f"lfoot_des_{a}" for a in "xyz"] + [f"lfoot_{a}" for a in "xyz"]
    + [f"rfoot_des_{a}" for a in "xyz"] + [f"rfoot_{a}" for a in "xyz"]
    + ["f_left_z", "f_right_z", "qp_solve_us", "qp_status"]
    + ["lfoot_yaw_des", "lfoot_yaw", "rfoot_yaw_des", "rfoot_yaw"]
)
# joints.csv's floating-base columns: Pinocchio's q[:7] from DART's state (position [m],
# orientation quaternion x y z w).
BASE_COLUMNS = ("base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw")


def joints_csv_columns(joint_names: tuple[str, ...]) -> list[str]:
    """joints.csv's header: t, the floating base (BASE_COLUMNS), then q_<joint>,
    dq_<joint>, tau_<joint> for every actuated joint (URDF names, the model's order)."""
    return (["t", *BASE_COLUMNS] + [f"q_{n}" for n in joint_names]
            + [f"dq_{n}" for n in joint_names] + [f"tau_{n}" for n in joint_names])


SWING_FIGURE_SAMPLES = 400  # points of each swing figure's curves
# The figures' margins, as fractions of the figure (matplotlib's subplots_adjust): fixed
# ones, which fit the labels, cost about 0.13 s less per figure than tight_layout.
SWING_FIGURE_MARGINS = dict(left=0.03, right=0.98, bottom=0.13, top=0.9, wspace=0.3)
TRACKING_FIGURE_MARGINS = dict(left=0.1, right=0.97, bottom=0.08, top=0.95, hspace=0.12)


def log_arrays(walker: Walker) -> dict[str, np.ndarray]:
    return walker.log.arrays()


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


# A foot's friction ratio |F_t| / F_n is taken where its normal force is above this [N]
# (FootContact.in_contact's threshold; below it the ratio of two roundings says nothing),
# and a foot is on the ground from when its normal force exceeds it until it has none.
FOOT_LOADED_N = 1.0
# Friction counts as beyond the cone of coefficient mu above mu (1 + this): the cone's
# edge itself, where a sliding contact sits, is within rounding of mu.
COULOMB_TOLERANCE = 1e-9
# A lift-off after which the foot is on the ground again within this long [s] is a short
# contact loss: a touchdown bounce, a loaded foot dropping out for a tick.
SHORT_LOSS_S = 0.02
_C = {name: i for i, name in enumerate(CONTACT_READING_FIELDS)}


def lift_offs(normal_n: np.ndarray) -> tuple[int, int]:
    """(lift-offs, short losses) of one foot from its normal force per tick (n,): a
    lift-off is a tick with no normal force (at most NO_NORMAL_FORCE_N) while the foot is
    on the ground, i.e. after its force last exceeded FOOT_LOADED_N (a foot whose force
    flickers about zero is not on the ground); a short loss is one after which the foot is
    on the ground again within SHORT_LOSS_S."""
    window = int(round(SHORT_LOSS_S / TIME_STEP_S))
    on_ground = False
    count = short = 0
    loaded = normal_n > FOOT_LOADED_N
    none = normal_n <= NO_NORMAL_FORCE_N
    for k in range(len(normal_n)):
        if loaded[k]:
            on_ground = True
        elif none[k] and on_ground:
            on_ground = False
            count += 1
            short += bool(loaded[k + 1:k + 1 + window].any())
    return count, short


def contact_metrics(contacts: np.ndarray, phases: np.ndarray, ground_friction: float
                    ) -> dict[str, Any]:
    """What DART's contacts did over a walk, from the log's contact readings (n,
    CONTACT_READING_FIELDS; row k: the contacts of the step before tick k) and phases:

    - flight_ticks: ticks with no normal force on either foot (after the first tick,
      which no step precedes);
    - lift_offs (walking.report.lift_offs), over both feet; per swing started, and
      extra_lift_offs beyond the one each swing plans; short_contact_losses: those after
      which the foot was back on the ground within SHORT_LOSS_S (touchdown bounces, a
      loaded foot dropping out for a tick);
    - friction_beyond_coulomb_ticks: ticks where a foot's |F_t| / F_n (its summed
      friction over its summed normal force, F_n > FOOT_LOADED_N) exceeds the ground
      friction, and the worst such ratio; contact_worst_friction_ratio the same for single
      contacts carrying normal force;
    - friction_without_normal_*: contact-ticks with friction at a contact that carries no
      normal force, the largest such friction [N] and its impulse [N s].
    """
    c = np.asarray(contacts, float)
    if len(c) <= 1:
        return {"flight_ticks": 0, "lift_offs": 0, "swings": 0, "lift_offs_per_swing": None,
                "extra_lift_offs": 0, "short_contact_losses": 0,
                "friction_beyond_coulomb_ticks": 0,
                "friction_beyond_coulomb_worst_ratio": 0.0,
                "contact_worst_friction_ratio": 0.0,
                "friction_without_normal_contact_ticks": 0,
                "friction_without_normal_worst_n": 0.0,
                "friction_without_normal_impulse_ns": 0.0, "ground_friction": ground_friction}
    c = c[1:]
    normal = c[:, [_C["normal_left"], _C["normal_right"]]]
    per_foot = [lift_offs(normal[:, k]) for k in range(2)]
    n_lift = sum(n for n, _ in per_foot)
    swinging = np.char.startswith(np.asarray(phases).astype(str), "ssp")
    swings = int(np.count_nonzero(swinging[1:] & ~swinging[:-1]) + (1 if swinging[0] else 0))
    ratios = np.zeros_like(normal)
    for k, side in enumerate(("left", "right")):
        friction = np.hypot(c[:, _C[f"friction_{side}_x"]], c[:, _C[f"friction_{side}_y"]])
        enough = normal[:, k] > FOOT_LOADED_N
        ratios[enough, k] = friction[enough] / normal[enough, k]
    beyond = (ratios > ground_friction * (1.0 + COULOMB_TOLERANCE)).any(axis=1)
    return {
        "flight_ticks": int(np.count_nonzero((normal <= NO_NORMAL_FORCE_N).all(axis=1))),
        "lift_offs": n_lift,
        "swings": swings,
        "lift_offs_per_swing": n_lift / swings if swings else None,
        "extra_lift_offs": n_lift - swings,
        "short_contact_losses": sum(s for _, s in per_foot),
        "friction_beyond_coulomb_ticks": int(np.count_nonzero(beyond)),
        "friction_beyond_coulomb_worst_ratio": float(ratios.max()),
        "contact_worst_friction_ratio": float(c[:, _C["contact_ratio_max"]].max()),
        "friction_without_normal_contact_ticks": int(c[:, _C["unloaded_friction_contacts"]]
                                                     .sum()),
        "friction_without_normal_worst_n": float(c[:, _C["unloaded_friction_max"]].max()),
        "friction_without_normal_impulse_ns": float(c[:, _C["unloaded_friction_sum"]].sum()
                                                    * TIME_STEP_S),
        "ground_friction": ground_friction,
    }


def compute_metrics(walker: Walker, wall_time_s: float,
                    feasibility: FeasibilityReport | None) -> dict[str, Any]:
    arr = log_arrays(walker)
    stats = walker.stats
    solve = stats.qp_solve_us.values() if len(stats.qp_solve_us) else np.array([np.nan])
    tick = stats.tick_us.values() if len(stats.tick_us) else np.array([np.nan])
    iterations = stats.qp_iterations.values()
    robot = walker.robot
    names = robot.joint_names
    swing_err = {}
    for s in M.SIDES:
        mask = np.array([ph == f"ssp_{s}" for ph in arr["phase"]], dtype=bool)
        swing_err[s] = rms(arr[s][mask], arr[f"{s}_des"][mask]) if mask.any() else float("nan")
    com = arr["com"]
    sim_time = walker.time_s
    beyond = violation_rad(arr["q_joints"], robot.lower_position_rad, robot.upper_position_rad)
    joints = joint_metrics(walker, arr, beyond)
    return {
        "outcome": walker.outcome or "running",
        "outcome_reason": walker.outcome_reason,
        "outcome_time_s": walker.outcome_time_s,
        "fell": walker.fell,
        "fall_time_s": walker.fall_time_s,
        "fall_reason": walker.fall_reason,
        "fault": walker.fault,
        "finished_standing": walker.outcome == "walked",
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
        "steps_planned": sum(1 for s in walker.schedule if s.phase.swing_side),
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
                                       walker.params.ground_friction),
                     "contact_solver": walker.params.contact_solver,
                     "contact_solver_stats": walker.contact_solver_stats},
        "feasibility": feasibility.to_dict() if feasibility is not None else None,
        "parameters": walker.params.to_dict(),
    }


def joint_metrics(walker: Walker, arr: dict[str, np.ndarray], beyond: np.ndarray
                  ) -> dict[str, dict[str, Any]]:
    """Per actuated joint: its range and the positions reached (DART's state), the peak
    speed and its limit, the QP's peak |tau| before clipping and the applied peak, the
    torque limit, and the ticks spent more than JOINT_LIMIT_TOLERANCE_RAD beyond the
    range (`beyond`: violation_rad of the logged positions, (ticks, na))."""
    robot, stats = walker.robot, walker.stats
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


def write_csv(walker: Walker, path: Path) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        a = walker.log.arrays()
        numbers = np.column_stack([a["com_des"], a["com"], a["left_des"], a["left"],
                                   a["right_des"], a["right"]])
        for i in range(len(walker.log)):
            writer.writerow(
                [f"{a['t'][i]:.4f}", a["phase"][i]]
                + [f"{v:.6f}" for v in numbers[i]]
                + [f"{a['f_left_z'][i]:.3f}", f"{a['f_right_z'][i]:.3f}",
                   f"{a['qp_solve_us'][i]:.1f}", a["qp_status"][i]]
                + [f"{a[k][i]:.6f}" for k in ("left_yaw_des", "left_yaw", "right_yaw_des",
                                              "right_yaw")])


def write_joints_csv(walker: Walker, path: Path) -> None:
    """joints.csv: one row per tick, t, the floating base's pose, then every actuated
    joint's position [rad] and velocity [rad/s] from DART's state and the torque applied
    [N m]."""
    a = walker.log.arrays()
    table = np.column_stack([a["t"], a["q_base"], a["q_joints"], a["dq_joints"], a["tau"]])
    na = walker.robot.na
    fmt = (["%.4f"] + ["%.6f"] * len(BASE_COLUMNS) + ["%.6f"] * na + ["%.5f"] * na
           + ["%.4f"] * na)
    np.savetxt(path, table, fmt=fmt, delimiter=",",
               header=",".join(joints_csv_columns(walker.robot.joint_names)), comments="")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_swing_plots(p: WalkParams, out_dir: Path) -> list[Path]:
    """The method's swing figures: the swing trajectory, its velocity and acceleration for
    both mid-point rules (a full step mid-walk: 2 x step_length forward); they need the
    parameters only, so the CLI draws them while the robot walks."""
    from walking.params import SWING_RULES
    from walking.trajectories import mid_walk_swing

    plt = _pyplot()
    written = []
    for rule in SWING_RULES:
        ts, pos, vel, acc = mid_walk_swing(p.step_length, p.spread, p.swing_height, p.t_ssp,
                                           rule, SWING_FIGURE_SAMPLES)
        fig = plt.figure(figsize=(13, 4))
        ax = fig.add_subplot(1, 3, 1, projection="3d")
        ax.plot(pos[:, 0], pos[:, 1], pos[:, 2])
        ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title=f"swing path ({rule})")
        for k, (data, label) in enumerate(((vel, "velocity [m/s]"),
                                           (acc, "acceleration [m/s^2]"))):
            ax2 = fig.add_subplot(1, 3, 2 + k)
            for i, a in enumerate("xyz"):
                ax2.plot(ts, data[:, i], label=a)
            ax2.axvline(p.t_ssp / 2, color="grey", lw=0.5)
            ax2.set(xlabel="t [s]", ylabel=label, title=label.split()[0])
            ax2.legend()
        fig.subplots_adjust(**SWING_FIGURE_MARGINS)
        path = out_dir / f"swing_{rule}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def write_tracking_plots(arr: Mapping[str, np.ndarray], out_dir: Path) -> list[Path]:
    """The CoM and each foot, desired vs actual (DART's), from a log's arrays
    (`Recorder.arrays`)."""
    plt = _pyplot()
    written = []
    for key, title in (("com", "CoM"), ("left", "left foot"), ("right", "right foot")):
        fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        for i, a in enumerate("xyz"):
            axes[i].plot(arr["t"], arr[f"{key}_des"][:, i], "--", label="desired")
            axes[i].plot(arr["t"], arr[key][:, i], label="actual (DART)")
            axes[i].set_ylabel(f"{a} [m]")
        axes[0].legend()
        axes[0].set_title(f"{title}: desired vs actual")
        axes[-1].set_xlabel("t [s]")
        fig.subplots_adjust(**TRACKING_FIGURE_MARGINS)
        path = out_dir / f"{key if key == 'com' else key + '_foot'}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written

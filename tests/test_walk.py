"""Closed-loop walks in DART (slow: each is seconds to tens of seconds).

Every walk here is judged from DART's state as logged (the same numbers as
trajectory.csv and joints.csv): it lands every step, ends standing, keeps every joint
inside its range and the QP's torques inside their limits.
"""

import numpy as np
import pytest

from walking.joints import JOINT_LIMIT_TOLERANCE_RAD, violation_rad
from walking.presets import PRESETS
from walking.report import compute_metrics
from walking.walker import Walker

# A walk takes 2-15 s here (plus a first compile); a runaway one is stopped long before
# the minutes it would take.
pytestmark = pytest.mark.slow
# The QP meets its torque bounds to its tolerance (walking.qp.QP_EPS_ABS, in N m).
TORQUE_TOLERANCE_NM = 1e-5


def walk(params):
    w = Walker(params)
    w.run()
    return w, compute_metrics(w.record(), 1.0, None), w.log.arrays()


# How far the CoM may leave its planned height: calm gaits hold it within a few mm; the
# method's geometry at T = 0.25 s lifts it up to 17.5 mm during its 0.1 m, 0.25 s swings.
COM_Z_BAND_CALM_M = 0.01
COM_Z_BAND_FAST_M = 0.025


def assert_within_limits(w, arr):
    """Every joint inside its URDF range to JOINT_LIMIT_TOLERANCE_RAD at every tick (DART's
    state), and every torque the QP asked for inside its limit."""
    robot = w.robot
    beyond = violation_rad(arr["q_joints"], robot.lower_position_rad,
                           robot.upper_position_rad)
    worst = beyond.max(axis=0)
    j = int(np.argmax(worst))
    assert worst[j] <= JOINT_LIMIT_TOLERANCE_RAD, \
        f"{robot.joint_names[j]} {worst[j] * 1000:.2f} mrad beyond its range"
    over = w.stats.peak_tau_nm - robot.effort_limit_nm
    j = int(np.argmax(over))
    assert over[j] <= TORQUE_TOLERANCE_NM, \
        f"{robot.joint_names[j]}: the QP asked for {w.stats.peak_tau_nm[j]:.3f} N m"


def assert_walked(w, m, arr, params, com_z_band_m=COM_Z_BAND_CALM_M):
    assert not w.fell, w.fall_reason
    assert m["outcome"] == "walked" and m["finished_standing"], m["outcome_reason"]
    assert m["steps_completed"] == m["steps_planned"] > 0
    assert m["missed_touchdowns"] == 0
    assert_within_limits(w, arr)
    assert m["joint_limit_violation_ticks"] == 0
    for side in ("left", "right"):
        final = arr[side][-1]
        assert final[0] == pytest.approx(params.distance, abs=0.015)
        assert abs(final[1]) == pytest.approx(params.spread, abs=0.01)
        assert final[2] == pytest.approx(0.0, abs=0.003)
    assert np.all(np.abs(arr["com"][:, 2] - params.com_height) < com_z_band_m)
    assert m["qp_failures"] <= 2


@pytest.fixture(scope="module")
def classroom():
    return walk(PRESETS["classroom"])


def test_classroom_walks_and_tracks(classroom):
    w, m, arr = classroom
    p = PRESETS["classroom"]
    assert_walked(w, m, arr, p)
    assert m["com_rms_error_m"] < 0.01
    assert m["lfoot_swing_rms_error_m"] < 0.01 and m["rfoot_swing_rms_error_m"] < 0.01
    # the swing feet reach the apex height and footprints advance by step_length
    for side in ("left", "right"):
        mask = arr["phase"] == f"ssp_{side}"
        assert arr[side][mask, 2].max() == pytest.approx(p.swing_height, abs=0.005)
    landed_x = sorted({round(fs.x, 6) for fs in w.footsteps})
    assert np.allclose(np.diff(landed_x)[:-1], p.step_length)


@pytest.fixture(scope="module")
def seed_feasible():
    return walk(PRESETS["seed-feasible"])


@pytest.mark.parametrize("preset", ["classroom", "seed-feasible"])
def test_peak_torques_within_urdf_limits(classroom, seed_feasible, preset):
    """The QP's own torques, before any clipping, stay inside the URDF limits. On
    seed-feasible the bounds bind (a joint sits at its limit), so without them the QP
    asks for more and this fails."""
    w, m, _ = classroom if preset == "classroom" else seed_feasible
    over = {n: m["peak_torque_nm"][n] - m["torque_limit_nm"][n] for n in m["peak_torque_nm"]}
    worst = max(over, key=over.get)
    assert over[worst] <= TORQUE_TOLERANCE_NM, f"{worst}: {m['peak_torque_nm'][worst]} N m"
    if preset == "seed-feasible":
        assert over[worst] > -TORQUE_TOLERANCE_NM  # at the limit


def test_seed_falls_and_the_fall_is_reported():
    w, m, _ = walk(PRESETS["seed"])
    assert w.fell and m["fell"] and m["outcome"] == "fell"
    assert not m["finished_standing"]
    assert m["fall_reason"] and m["outcome_reason"] == m["fall_reason"]
    assert m["fall_time_s"] < w.planned_duration_s()
    assert w.finished  # the run ended cleanly
def test_seed_feasible_walks(seed_feasible):
    p = PRESETS["seed-feasible"]
    w, m, arr = seed_feasible
    assert_walked(w, m, arr, p, COM_Z_BAND_FAST_M)
    assert m["com_rms_error_m"] < 0.0176
    assert m["lfoot_swing_rms_error_m"] < 0.0023 and m["rfoot_swing_rms_error_m"] < 0.0023


# Parameter sets across the ranges, each a short walk (not one hand-tuned point): calm
# gaits around the classroom preset, and the method's geometry at neighbouring speeds.
GRID = {
    "short steps, narrow": dict(preset="classroom", step_length=0.03, spread=0.05),
    "long steps, wide": dict(preset="classroom", step_length=0.07, spread=0.07,
                             swing_height=0.04),
    "finite-difference swing, outer cone": dict(preset="classroom",
                                                swing_rule="finite-difference", cone="outer"),
    "calm, T 0.4 s": dict(preset="classroom", t_dsp=0.4, t_ssp=0.4),
    "method geometry, T 0.3 s": dict(preset="seed-feasible", t_dsp=0.3, t_ssp=0.3),
    "method geometry, T 0.2 s": dict(preset="seed-feasible", t_dsp=0.2, t_ssp=0.2),
    "method geometry, step 0.07 m": dict(preset="seed-feasible", step_length=0.07),
    # Low friction is the ground's and the QP's: DART's ground_friction and the cone's mu.
    "method geometry, wide, low friction": dict(preset="seed-feasible", spread=0.07, mu=0.5,
                                                ground_friction=0.5),
}


@pytest.mark.parametrize("name", sorted(GRID))
def test_grid_walks(name):
    changes = dict(GRID[name])
    base = PRESETS[changes.pop("preset")]
    p = base.replace(distance=0.3, **changes)
    w, m, arr = walk(p)
    fast = p.t_ssp < 0.4
    assert_walked(w, m, arr, p, COM_Z_BAND_FAST_M if fast else COM_Z_BAND_CALM_M)


# --- the zmp-preview planner (walking.com_planners) ---
FAST_SPEED_M_S = 0.3  # issue 13's bar for the `fast` preset, CoM travel over time
FAST_COM_RMS_M = 0.010
FAST_SWING_RMS_M = 0.005


def steady_speed_m_s(arr, skip_steps=2):
    """The CoM's mean horizontal speed between the lift-off of step skip_steps + 1 and
    the last touchdown but skip_steps (the steady gait, without starting and stopping)."""
    swinging = np.array([ph.startswith("ssp") for ph in arr["phase"]])
    lifts = np.flatnonzero(swinging[1:] & ~swinging[:-1]) + 1
    lands = np.flatnonzero(~swinging[1:] & swinging[:-1]) + 1
    i0, i1 = lifts[skip_steps], lands[-1 - skip_steps]
    travel = np.linalg.norm(arr["com"][i1, :2] - arr["com"][i0, :2])
    return travel / (arr["t"][i1] - arr["t"][i0])


def test_fast_walks_at_its_speed_and_tracks_its_plan():
    p = PRESETS["fast"].replace(distance=1.3)
    w, m, arr = walk(p)
    assert_walked(w, m, arr, p)
    assert m["com_rms_error_m"] <= FAST_COM_RMS_M
    assert max(m["lfoot_swing_rms_error_m"], m["rfoot_swing_rms_error_m"]) <= FAST_SWING_RMS_M
    assert steady_speed_m_s(arr) >= FAST_SPEED_M_S


FAST_GRID = {
    "step 0.14 m": dict(step_length=0.14),
    "T_SSP 0.3 s": dict(t_ssp=0.3),
    "wide, low friction": dict(spread=0.07, mu=0.5, ground_friction=0.5),  # both, as above
    "CoM at 0.47 m, apex 0.03 m": dict(com_height=0.47, swing_height=0.03),
}


@pytest.mark.parametrize("name", sorted(FAST_GRID))
def test_fast_neighbours_walk(name):
    p = PRESETS["fast"].replace(distance=1.0, **FAST_GRID[name])
    w, m, arr = walk(p)
    assert_walked(w, m, arr, p)
    assert m["com_rms_error_m"] <= FAST_COM_RMS_M


def test_the_fast_gait_on_the_methods_planner_falls():
    """Same robot, same QP, same gait: the rest-to-rest Hermite CoM plan cannot walk it
    (without step adjustment; with it, walking.balance catches every step: README)."""
    w, m, _ = walk(PRESETS["fast"].replace(distance=1.0, com_planner="hermite",
                                           step_adjustment="off"))
    assert w.fell and m["outcome"] == "fell"


TURN_HEADING_TOLERANCE_DEG = 5.0


@pytest.mark.parametrize("turn_deg", [90.0, -60.0])
def test_a_turning_walk_ends_heading_the_turn(turn_deg):
    p = PRESETS["fast"].replace(distance=1.0, turn_deg=turn_deg)
    w = Walker(p)
    w.run()
    m, arr = compute_metrics(w.record(), 1.0, None), w.log.arrays()
    assert m["outcome"] == "walked", m["outcome_reason"]
    assert m["steps_completed"] == m["steps_planned"] > 0
    assert_within_limits(w, arr)
    for side in ("left", "right"):
        heading = np.degrees(arr[f"{side}_yaw"][-1])  # DART's state, as trajectory.csv has it
        assert heading == pytest.approx(turn_deg, abs=TURN_HEADING_TOLERANCE_DEG)
        planned = [s for s in w.footsteps if s.side == side][-1]
        assert np.linalg.norm(arr[side][-1][:2] - planned.position_world_m[:2]) < 0.015
    assert m["com_rms_error_m"] <= FAST_COM_RMS_M


# --- brisk: the fast gait with the ZMP reference rolling heel to toe ---
BRISK_SPEED_M_S = 0.4  # issue 22's bar (over 10 m; here the steady steps of a short walk)


def csv_columns(path):
    """A CSV written by walking.report as {column: array}: numbers as floats, the text
    columns (the phase, the QP's status) as text."""
    header = path.read_text().split("\n", 1)[0].split(",")
    text = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=str)
    columns = {}
    for j, name in enumerate(header):
        try:
            columns[name] = text[:, j].astype(float)
        except ValueError:
            columns[name] = text[:, j]
    return columns


def test_brisk_walks_fast_on_its_plan_within_every_limit(tmp_path):
    """A short brisk walk through the CLI, judged from its trajectory.csv and joints.csv
    (DART's state): the steady steps' speed, the CoM and swing-foot RMS errors against the
    plan, and every joint's range, velocity and torque limit."""
    from cli.walk import main as cli_main
    from walking import model as M

    out = tmp_path / "brisk"
    assert cli_main(["--preset", "brisk", "--distance", "2.4", "--no-feasibility",
                     "--no-plots", "--no-replay", "--out", str(out)]) == 0
    tr = csv_columns(out / "trajectory.csv")
    jt = csv_columns(out / "joints.csv")
    xyz = ("x", "y", "z")
    arr = {"phase": tr["phase"], "t": tr["t"],
           "com": np.column_stack([tr[f"com_{a}"] for a in xyz])}
    assert steady_speed_m_s(arr) >= BRISK_SPEED_M_S
    com_des = np.column_stack([tr[f"com_des_{a}"] for a in xyz])
    com_rms = np.sqrt(np.mean(np.sum((arr["com"] - com_des) ** 2, axis=1)))
    assert com_rms <= FAST_COM_RMS_M
    for foot, side in (("lfoot", "left"), ("rfoot", "right")):
        swinging = tr["phase"] == f"ssp_{side}"
        error = np.column_stack([tr[f"{foot}_{a}"] - tr[f"{foot}_des_{a}"] for a in xyz])
        assert np.sqrt(np.mean(np.sum(error[swinging] ** 2, axis=1))) <= FAST_SWING_RMS_M
    robot = M.load_robot_model()
    for j, name in enumerate(robot.joint_names):
        q = jt[f"q_{name}"]
        assert q.min() >= robot.lower_position_rad[j] - JOINT_LIMIT_TOLERANCE_RAD, name
        assert q.max() <= robot.upper_position_rad[j] + JOINT_LIMIT_TOLERANCE_RAD, name
        assert np.abs(jt[f"dq_{name}"]).max() <= robot.velocity_limit_rad_s[j], name
        assert np.abs(jt[f"tau_{name}"]).max() <= robot.effort_limit_nm[j] + 1e-3, name

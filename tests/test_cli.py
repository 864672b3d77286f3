import subprocess
import sys

import numpy as np
import pytest

from cli.flags import build_parser, params_from_args
from cli.walk import EXIT_CODES, main
from tests.conftest import RUNAWAY_S
from walking.errors import ParameterError
from walking.params import WalkParams, clamp_value
from walking.presets import PRESETS


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "walking", *args], capture_output=True,
                          text=True, timeout=RUNAWAY_S)


@pytest.mark.parametrize("args, flag", [
    (["--step-length", "9"], "--step-length"),
    (["--t-ssp", "nan"], "--t-ssp"),
    (["--mu", "inf"], "--mu"),
    (["--cone", "round"], "--cone"),
    (["--swing-rule", "magic"], "--swing-rule"),
    (["--preset", "nope"], "--preset"),
    (["--spread", "abc"], "--spread"),
    (["--com-planner", "dcm"], "--com-planner"),
    (["--preview-horizon", "-0.5"], "--preview-horizon"),
    (["--distance", "0.1", "--turn-deg", "90"], "--turn-deg"),  # the feet would cross
    (["--turn-deg", "400"], "--turn-deg"),
])
def test_bad_flags_one_line_exit_2(args, flag):
    res = run_cli(*args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0], res.stderr


def test_preset_then_flags_override():
    args = build_parser().parse_args(["--preset", "seed", "--t-ssp", "0.4", "--swing-rule",
                                      "finite-difference"])
    p = params_from_args(args)
    assert p.t_ssp == 0.4 and p.t_dsp == PRESETS["seed"].t_dsp
    assert p.swing_rule == "finite-difference"


def test_seed_preset_is_the_method():
    p = PRESETS["seed"]
    assert (p.t_dsp, p.t_ssp, p.offset, p.com_height, p.swing_height, p.distance, p.spread,
            p.step_length) == (0.1, 0.1, 0.05, 0.47, 0.1, 0.5, 0.06, 0.08)
    assert (p.w_com_stand, p.w_com_dsp, p.w_com_ssp) == (2, 5, 1)
    assert (p.w_foot_stand, p.w_foot_dsp, p.w_foot_swing, p.w_foot_stance) == (3, 5, 3, 1)


def test_params_validation_and_clamping():
    with pytest.raises(ParameterError, match="step_length"):
        WalkParams(step_length=-1.0)
    with pytest.raises(ParameterError):
        WalkParams(cone="square")
    assert clamp_value("step_length", 1.0)[0] == 0.15
    assert clamp_value("step_length", 0.05) == (0.05, None)
    for bad in (float("nan"), float("inf"), "0.1", None, True):
        with pytest.raises(ParameterError):
            clamp_value("step_length", bad)
    with pytest.raises(ParameterError):
        clamp_value("no_such_field", 1.0)


ISSUE_CSV_COLUMNS = (
    "t,phase,com_des_x,com_des_y,com_des_z,com_x,com_y,com_z,lfoot_des_x,lfoot_des_y,"
    "lfoot_des_z,lfoot_x,lfoot_y,lfoot_z,rfoot_des_x,rfoot_des_y,rfoot_des_z,rfoot_x,rfoot_y,"
    "rfoot_z,f_left_z,f_right_z,qp_solve_us,qp_status")
METRIC_KEYS = ("outcome", "outcome_reason", "outcome_time_s", "missed_touchdowns",
               "joint_limit_violation_ticks", "joints", "fell", "distance_walked_m",
               "steps_completed", "com_rms_error_m",
               "lfoot_rms_error_m", "rfoot_rms_error_m", "sim_time_s", "wall_time_s",
               "real_time_factor", "qp_solve_us_median", "qp_solve_us_p99", "qp_failures",
               "parameters", "walking_speed_m_s", "final_heading_deg", "process_stages_s")


@pytest.mark.slow
def test_seed_run_writes_everything_and_reports_the_fall(tmp_path):
    import json

    from walking.model import load_robot_model
    from walking.report import joints_csv_columns

    out = tmp_path / "seed"
    res = run_cli("--preset", "seed", "--out", str(out))
    assert res.returncode == EXIT_CODES["fell"] == 3, res.stderr
    assert "FELL at t =" in res.stdout and "feasibility" in res.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    for key in METRIC_KEYS:
        assert key in metrics, key
    assert metrics["outcome"] == "fell" and metrics["finished_standing"] is False
    assert metrics["outcome_time_s"] == metrics["fall_time_s"]
    assert metrics["fell"] is True and metrics["fall_time_s"] > 0 and metrics["fall_reason"]
    assert metrics["feasibility"]["feasible"] is False
    params = metrics["parameters"]
    assert params["step_length"] == 0.08 and params["swing_height"] == 0.1
    assert params["com_height"] == 0.47 and params["t_dsp"] == 0.1
    lines = (out / "trajectory.csv").read_text().splitlines()
    # the issue's columns first, then the feet's headings (desired and DART's) [rad], then
    # the capture point, measured and planned [m]
    assert lines[0] == (ISSUE_CSV_COLUMNS + ",lfoot_yaw_des,lfoot_yaw,rfoot_yaw_des,rfoot_yaw"
                        + ",dcm_x,dcm_y,dcm_des_x,dcm_des_y")
    n_ticks = round(metrics["sim_time_s"] / 0.001)
    assert abs(len(lines) - 1 - n_ticks) <= 1
    # joints.csv: a row per tick (the same ticks as trajectory.csv), every actuated joint
    joint_lines = (out / "joints.csv").read_text().splitlines()
    robot = load_robot_model()
    assert joint_lines[0].split(",") == joints_csv_columns(robot.joint_names)
    # t, the floating base (position, quaternion), then q, dq and tau of every joint
    assert len(joint_lines[0].split(",")) == 1 + 7 + 3 * robot.na
    base = np.array([r.split(",")[1:8] for r in joint_lines[1:]], dtype=float)
    assert np.allclose(np.linalg.norm(base[:, 3:], axis=1), 1.0, atol=1e-5)  # unit quaternions
    assert abs(base[0, 2] - 0.58) < 0.05  # the pelvis stands about 0.58 m up at the start
    assert len(joint_lines) == len(lines)
    assert [r.split(",")[0] for r in joint_lines[1:]] == [r.split(",")[0] for r in lines[1:]]
    for name, j in metrics["joints"].items():
        assert j["q_min_rad"] <= j["q_max_rad"] and j["tau_limit_nm"] > 0, name
    for name in ("swing_finite-difference", "swing_continuous-acceleration", "com",
                 "left_foot", "right_foot"):
        assert (out / f"{name}.png").stat().st_size > 10_000


def test_help_documents_the_exit_codes():
    text = build_parser().format_help()
    for code, what in ((0, "walked"), (2, "bad input"), (3, "fell"), (4, "fault"),
                       (5, "stopped")):
        assert f"{code} {what}" in " ".join(text.split()), what


def _main_quiet(args, capsys):
    code = main(["--no-feasibility", "--no-plots", *args])
    return code, capsys.readouterr().out


def test_a_fault_is_not_a_success(tmp_path, monkeypatch, capsys):
    """With every QP solve failing the walk stops (a fault): exit 4, outcome "fault", not
    finished standing, no step counted."""
    import json

    from walking.errors import QPError
    from walking.qp import WholeBodyQP

    def broken(*args, **kwargs):
        raise QPError("MAX_ITER_REACHED", "injected")

    monkeypatch.setattr(WholeBodyQP, "solve", broken)
    code, out = _main_quiet(["--preset", "classroom", "--out", str(tmp_path)], capsys)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert code == EXIT_CODES["fault"] == 4
    assert "FAULT at t =" in out and "walked" not in out
    assert metrics["outcome"] == "fault" and metrics["finished_standing"] is False
    assert metrics["steps_completed"] == 0 and "QP failed" in metrics["outcome_reason"]


def test_a_time_limit_before_the_end_is_stopped(tmp_path, capsys):
    import json

    code, out = _main_quiet(["--preset", "classroom", "--max-time", "0.2", "--out",
                             str(tmp_path)], capsys)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert code == EXIT_CODES["stopped"] == 5 and "STOPPED at t = 0.200 s" in out
    assert metrics["outcome"] == "stopped" and metrics["finished_standing"] is False

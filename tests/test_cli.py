import subprocess
import sys

import pytest

from walking.cli import build_parser, params_from_args
from walking.errors import ParameterError
from walking.params import WalkParams, clamp_value
from walking.presets import PRESETS


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "walking", *args], capture_output=True,
                          text=True, timeout=60)


@pytest.mark.parametrize("args, flag", [
    (["--step-length", "9"], "--step-length"),
    (["--t-ssp", "nan"], "--t-ssp"),
    (["--mu", "inf"], "--mu"),
    (["--cone", "round"], "--cone"),
    (["--swing-rule", "magic"], "--swing-rule"),
    (["--preset", "nope"], "--preset"),
    (["--spread", "abc"], "--spread"),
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
METRIC_KEYS = ("fell", "distance_walked_m", "steps_completed", "com_rms_error_m",
               "lfoot_rms_error_m", "rfoot_rms_error_m", "sim_time_s", "wall_time_s",
               "real_time_factor", "qp_solve_us_median", "qp_solve_us_p99", "qp_failures",
               "parameters")


@pytest.mark.slow
def test_seed_run_writes_everything_and_reports_the_fall(tmp_path):
    import json

    out = tmp_path / "seed"
    res = run_cli("--preset", "seed", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "FELL at t =" in res.stdout and "feasibility" in res.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    for key in METRIC_KEYS:
        assert key in metrics, key
    assert metrics["fell"] is True and metrics["fall_time_s"] > 0 and metrics["fall_reason"]
    assert metrics["feasibility"]["feasible"] is False
    params = metrics["parameters"]
    assert params["step_length"] == 0.08 and params["swing_height"] == 0.1
    assert params["com_height"] == 0.47 and params["t_dsp"] == 0.1
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert lines[0] == ISSUE_CSV_COLUMNS
    n_ticks = round(metrics["sim_time_s"] / 0.001)
    assert abs(len(lines) - 1 - n_ticks) <= 1
    for name in ("swing_finite-difference", "swing_continuous-acceleration", "com",
                 "left_foot", "right_foot"):
        assert (out / f"{name}.png").stat().st_size > 10_000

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

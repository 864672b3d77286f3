"""Closed-loop walks in DART (slow: each is seconds to tens of seconds)."""

import numpy as np
import pytest

from walking.presets import PRESETS
from walking.report import compute_metrics, log_arrays
from walking.walker import Walker

pytestmark = pytest.mark.slow


def walk(params):
    w = Walker(params)
    w.run()
    return w, compute_metrics(w, 1.0, None), log_arrays(w)


def assert_walked(w, m, arr, params):
    assert not w.fell, w.fall_reason
    assert m["finished_standing"]
    assert m["steps_completed"] == m["steps_planned"] > 0
    for side in ("left", "right"):
        final = arr[side][-1]
        assert final[0] == pytest.approx(params.distance, abs=0.015)
        assert abs(final[1]) == pytest.approx(params.spread, abs=0.01)
        assert final[2] == pytest.approx(0.0, abs=0.003)
    assert np.all(np.abs(arr["com"][:, 2] - params.com_height) < 0.015)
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


def test_peak_torques_within_urdf_limits(classroom):
    w, m, _ = classroom
    for name, peak in m["peak_torque_nm"].items():
        assert peak <= m["torque_limit_nm"][name] + 1e-9, name


def test_seed_falls_and_the_fall_is_reported():
    w, m, _ = walk(PRESETS["seed"])
    assert w.fell and m["fell"]
    assert m["fall_reason"]
    assert m["fall_time_s"] < w.planned_duration_s()
    assert w.finished  # the run ended cleanly

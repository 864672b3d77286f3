"""Closed-loop checks of the capture point and the DCM step adjustment (walking.balance):
the logged DCM against its definition, and a sideways push in single support that falls
with `off`, walks with `dcm`, and falls again when the adjustment is disabled in the code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from walking.balance import Balance
from walking.params import GRAVITY_M_S2
from walking.presets import PRESETS
from walking.push_spec import PushSpec
from walking.walker import Walker

pytestmark = pytest.mark.slow

FAST = PRESETS["fast"].replace(distance=0.6)
# 10 N s from the side in the middle of fast's second single support, toward the foot
# that carries (the right; the left swings): the swing foot cannot land under the DCM
# (it may not cross), so two steps catch it, the second one out beyond the right foot.
# `off` falls; `dcm` walks on (benchmarks/dcm_target.py). Here (0.6 m) it falls without
# the long double support or without the engaged weights (walking.balance); on 1 m and
# 2 m walks, without the capture row (walking.step_adjustment; its unit test checks it).
SIDEWAYS = PushSpec(0.925, 10.0, 270.0)


@pytest.fixture(scope="module")
def walker():
    return Walker(FAST)


def walk(w: Walker, setting: str) -> str:
    w.reset(FAST.replace(step_adjustment=setting))
    w.schedule_pushes([SIDEWAYS])
    w.run()
    return w.outcome


@pytest.fixture(scope="module")
def pushed_off(walker):
    """The sideways push with `off`: its outcome and its log."""
    outcome = walk(walker, "off")
    return outcome, walker.log.arrays()


def test_logged_dcm_is_its_definition(pushed_off):
    _, a = pushed_off
    omega = math.sqrt(GRAVITY_M_S2 / FAST.com_height)
    for measured, com in (("dcm", "com"), ("dcm_des", "com_des")):
        c = a[com][:, :2]
        velocity = np.gradient(c, a["t"], axis=0)  # finite differences of the logged CoM
        error = np.hypot(*(a[measured] - (c + velocity / omega)).T)
        assert np.median(error) < 1e-3, measured
    # and the push moved the measured DCM far from the plan's (the check is not trivial)
    assert np.hypot(*(a["dcm"] - a["dcm_des"]).T).max() > 0.05


def test_sideways_push_falls_off_walks_with_dcm(walker, pushed_off):
    assert pushed_off[0] == "fell"
    assert walk(walker, "dcm") == "walked"
    assert walker.stats.adjusted_steps >= 1
    feet = {s: walker.kin.position(walker.robot.foot_frame_id[s]) for s in ("left", "right")}
    assert abs((feet["left"][0] + feet["right"][0]) / 2 - FAST.distance) < 0.02  # the goal


def test_the_push_falls_with_the_adjustment_disabled_in_the_code(walker, monkeypatch):
    """"dcm" with Balance._adjust doing nothing falls like "off": what walks is the
    adjustment (a walk of its own: one test's walks stay under pytest's runaway guard on
    a busy machine)."""
    monkeypatch.setattr(Balance, "_adjust", lambda *args: None)
    assert walk(walker, "dcm") == "fell"
    assert walker.stats.adjusted_steps == 0

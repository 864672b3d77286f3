"""The sim loop's pacing (app.pacing.Pacer) by itself: two clocks, no simulation."""

import math

import pytest

from app.pacing import MAX_LAG_S, RATE_WINDOW_S, Pacer
from app.protocol import Speed
from walking.params import TIME_STEP_S

HALF_TICK_S = TIME_STEP_S / 2  # keeps the expected counts clear of rounding


def test_ticks_due_keep_sim_time_at_the_speed():
    pacer = Pacer()
    pacer.reanchor(wall_s=100.0, sim_s=2.0)
    wall_s = 100.0 + 50 * TIME_STEP_S + HALF_TICK_S
    assert pacer.ticks_due(Speed.REAL_TIME.factor, wall_s, 2.0) == 50
    # slow motion: a quarter of the ticks; some already run: only the rest
    assert pacer.ticks_due(Speed.SLOW_MOTION.factor, 100.0 + 0.04 + 4 * HALF_TICK_S,
                           2.0) == 10
    assert pacer.ticks_due(Speed.REAL_TIME.factor, wall_s, 2.0 + 30 * TIME_STEP_S) == 20
    assert pacer.ticks_due(Speed.REAL_TIME.factor, wall_s, 2.0 + 50 * TIME_STEP_S) == 0


def test_as_fast_as_possible_has_every_tick_due():
    assert Pacer().ticks_due(Speed.AS_FAST_AS_POSSIBLE.factor, 0.0, 0.0) == math.inf


def test_too_far_behind_it_reanchors_instead_of_catching_up():
    pacer = Pacer()
    pacer.reanchor(wall_s=0.0, sim_s=0.0)
    assert pacer.ticks_due(1.0, 2 * MAX_LAG_S, 0.0) == 0  # gave up the lag
    assert pacer.ticks_due(1.0, 2 * MAX_LAG_S + 10 * TIME_STEP_S + HALF_TICK_S, 0.0) == 10


def test_the_wait_when_no_tick_is_due_is_one_tick_of_wall_time_at_most():
    assert Pacer.wait_s(1.0) == pytest.approx(TIME_STEP_S)
    assert Pacer.wait_s(0.25) == pytest.approx(4 * TIME_STEP_S)


def test_real_time_factor_over_the_window():
    pacer = Pacer()
    assert pacer.real_time_factor() == 0.0
    for i in range(30):
        pacer.record(wall_s=0.1 * i, sim_s=0.05 * i)  # half real time
    assert pacer.real_time_factor() == pytest.approx(0.5)
    pacer.record(wall_s=2.9 + RATE_WINDOW_S, sim_s=1.45 + 2 * RATE_WINDOW_S)  # then 2x
    assert pacer.real_time_factor() == pytest.approx(2.0)
    pacer.reanchor(0.0, 0.0)
    assert pacer.real_time_factor() == 0.0

"""The walker's fault handling, reset, pushes and live parameter changes."""

import numpy as np
import pinocchio as pin
import pytest

import walking.outcome
import walking.walker
from walking.errors import QPError
from walking.outcome import NON_FOOT_CHECK_EVERY_TICKS
from walking.presets import PRESETS
from walking.walker import QP_HOLD_MAX_TICKS, Walker

# Each test runs at most a few seconds of simulation; a broken fall detector or a stuck
# loop fails on this limit instead of running on.


@pytest.fixture(scope="module")
def walker():
    return Walker(PRESETS["classroom"])


def test_reset_restores_exactly_the_initial_state(walker):
    walker.reset()
    q0 = walker.sim.skel.getPositions().copy()
    v0 = walker.sim.skel.getVelocities().copy()
    for _ in range(300):
        walker.tick()
    assert not np.allclose(walker.sim.skel.getPositions(), q0)
    walker.reset()
    assert np.array_equal(walker.sim.skel.getPositions(), q0)
    assert np.array_equal(walker.sim.skel.getVelocities(), v0)
    assert walker.time_s == 0.0 and walker.phase_index == 0 and len(walker.log) == 0


def test_qp_failure_holds_last_command_then_stops(walker, monkeypatch):
    walker.reset()
    for _ in range(50):
        walker.tick()
    good_tau = walker.last_solution.tau_nm.copy()
    applied = []
    original_step = walker.sim.step

    def record_step(tau):
        applied.append(np.array(tau))
        original_step(tau)

    def broken(*args, **kwargs):
        raise QPError("MAX_ITER_REACHED", "injected")

    monkeypatch.setattr(walker.sim, "step", record_step)
    for qp in walker.controllers.values():
        monkeypatch.setattr(qp, "solve", broken)
    for _ in range(QP_HOLD_MAX_TICKS + 5):
        walker.tick()
    assert len(applied) == QP_HOLD_MAX_TICKS
    assert all(np.array_equal(t, np.clip(good_tau, -walker.robot.effort_limit_nm,
                                          walker.robot.effort_limit_nm)) for t in applied)
    assert walker.fault and "QP failed" in walker.message
    assert "inside the feet" in walker.fault  # standing: the capture point is over them
    assert walker.finished and not walker.fell
    assert walker.outcome == "fault" and walker.outcome_time_s == pytest.approx(0.07)
    assert walker.stats.qp_failures == QP_HOLD_MAX_TICKS + 1


# A sideways push that sends the capture point beyond the feet [N s] (about 0.6 m/s of the
# CoM: 0.13 m beyond it at classroom's omega), and how long it acts [s].
OFF_THE_FEET_IMPULSE_NS = 20.0
OFF_THE_FEET_PUSH_S = 0.05


def test_a_qp_that_fails_with_the_capture_point_off_the_feet_is_a_fall(walker, monkeypatch):
    """The same failure after a push that sent the DCM beyond the feet: no CoP under them
    can stop the CoM and no controller is left to step, so the verdict is a fall."""
    walker.reset()
    for _ in range(50):
        walker.tick()
    walker.push(np.array([0.0, OFF_THE_FEET_IMPULSE_NS, 0.0]), OFF_THE_FEET_PUSH_S)
    for _ in range(round(OFF_THE_FEET_PUSH_S / walking.walker.TIME_STEP_S)):
        walker.tick()

    def broken(*args, **kwargs):
        raise QPError("MAX_ITER_REACHED", "injected")

    for qp in walker.controllers.values():
        monkeypatch.setattr(qp, "solve", broken)
    for _ in range(QP_HOLD_MAX_TICKS + 5):
        walker.tick()
    assert walker.fell and not walker.fault and walker.outcome == "fell"
    assert walker.fall_reason.startswith("falling: the capture point")
    assert "outside the feet when the QP failed for 21 ticks" in walker.fall_reason


def test_nan_state_is_detected_as_a_fall(walker):
    walker.reset()
    walker.tick()
    q = walker.sim.skel.getPositions()
    q[10] = np.nan
    walker.sim.skel.setPositions(q)
    walker.tick()
    assert walker.fell and "non-finite" in walker.fall_reason


@pytest.mark.slow
def test_push_small_survived_large_detected(walker):
    walker.reset(PRESETS["classroom"].replace(distance=0.0))
    for _ in range(300):
        walker.tick()
    walker.push(np.array([0.0, 2.0, 0.0]))  # 2 N s sideways
    for _ in range(1500):
        walker.tick()
    assert walker.time_s == pytest.approx(1.8)
    assert not walker.fell
    walker.reset()
    for _ in range(300):
        walker.tick()
    t_push = walker.time_s
    walker.push(np.array([40.0, 0.0, 0.0]))  # 40 N s: 1.4 m/s for a 28 kg robot
    for _ in range(3000):
        walker.tick()
        if walker.fell:
            break
    assert walker.fell and walker.fall_time_s - t_push < 2.0
    walker.reset(PRESETS["classroom"])


def test_live_weight_change_applies_next_tick_gait_change_from_next_step(walker):
    walker.reset()
    for _ in range(100):
        walker.tick()
    p = walker.params
    walker.set_params(p.replace(w_com_dsp=42.0, step_length=0.06))
    assert walker.params.w_com_dsp == 42.0
    assert walker.params.step_length == p.step_length  # not yet: from the next step
    # The next DSP starts within 1.3 s; bounded, since a fallen walker keeps its phase.
    for _ in range(2000):
        if walker.spec.phase.value == "dsp":
            break
        walker.tick()
    assert walker.params.step_length == 0.06
    xs = sorted({round(s.x, 6) for s in walker.footsteps})
    assert np.allclose(np.diff(xs)[:-1], 0.06)


def test_reset_forgets_the_previous_contacts(walker):
    walker.reset()
    for _ in range(200):
        walker.tick()
    assert len(walker.snapshot().contact_points) > 0
    walker.reset()
    snap = walker.snapshot()
    assert len(snap.contact_points) == 0 and snap.feet_in_contact == ("left", "right")


@pytest.mark.parametrize("fault", ["height", "tilt", "body"])
def test_each_fall_test_triggers(walker, monkeypatch, fault):
    """Each of the fall detector's tests (walking.outcome) ends the walk from tick() (the
    tilt's acos runs only when the pelvis is not clearly upright)."""
    walker.reset()
    walker.tick()
    q = walker.sim.skel.getPositions()  # DART: [rotation vector, position, joints]
    if fault == "height":
        q[5] = 0.2  # the pelvis below FALL_PELVIS_HEIGHT_M
    elif fault == "tilt":
        # Tipped 1 rad about the world x axis (more than FALL_TILT_RAD), in the air.
        q[:3] = pin.log3(pin.exp3(np.array([1.0, 0.0, 0.0])) @ pin.exp3(q[:3]))
        q[5] += 0.5
    else:
        # A foot counted as a non-foot body: it is at the ground, the body test's case.
        monkeypatch.setattr(walker.falls, "non_foot_frame_ids",
                            [walker.robot.foot_frame_id["left"]])
    walker.sim.skel.setPositions(q)
    assert not walker.fell
    for _ in range(NON_FOOT_CHECK_EVERY_TICKS + 1):
        walker.tick()
        if walker.fell:
            break
    expected = {"height": "pelvis height", "tilt": "pelvis tilt", "body": "non-foot body"}
    assert walker.fell and expected[fault] in walker.fall_reason, walker.fall_reason


@pytest.mark.slow
def test_steps_count_at_touchdown_only(monkeypatch):
    """A swing counts as a step only when DART reports the foot on the ground: with a
    touchdown threshold no foot can reach, every swing times out in the air and is
    counted as a missed touchdown, none as a step."""
    monkeypatch.setattr(walking.outcome, "TOUCHDOWN_FORCE_N", 1e9)
    w = Walker(PRESETS["classroom"].replace(distance=0.1))
    w.run()
    planned = sum(1 for s in w.schedule if s.phase.swing_side)
    assert planned > 0
    assert w.stats.steps_completed == 0 and w.stats.missed_touchdowns == planned
    monkeypatch.undo()
    w2 = Walker(PRESETS["classroom"].replace(distance=0.1))
    w2.run()
    assert w2.stats.steps_completed == planned and w2.stats.missed_touchdowns == 0


def test_a_walk_that_runs_past_its_plan_is_a_fault(monkeypatch):
    """Walker.run gives a walk RUN_OVERTIME_S past its plan; one still going then is a
    fault (the controller never got it to its end), not a success."""
    monkeypatch.setattr(walking.walker, "RUN_OVERTIME_S", 0.1)
    w = Walker(PRESETS["classroom"].replace(distance=0.3))
    monkeypatch.setattr(w, "planned_duration_s", lambda: 0.1)
    w.run()
    assert w.outcome == "fault" and "had not ended" in w.outcome_reason
    assert w.time_s == pytest.approx(0.2) and w.outcome_time_s == pytest.approx(0.2)
    assert not w.standing_at_end


@pytest.mark.slow
def test_walking_again_off_the_ground_is_refused(monkeypatch):
    """A walk whose path would leave DART's ground box does not start."""
    w = Walker(PRESETS["classroom"].replace(distance=0.0), log=False)
    w.run()
    assert w.outcome == "walked"
    w.params = w.params.replace(distance=0.5)
    monkeypatch.setattr(walking.walker, "WALK_AREA_HALF_M", 0.3)
    assert not w.walk_again(1.0) and "leave the ground" in w.message
    assert w.walk_again(-1.0) is False  # 0.5 m back is outside too
    monkeypatch.setattr(walking.walker, "WALK_AREA_HALF_M", 1.0)
    assert w.walk_again(1.0)


def _swings(arr):
    """(side, first row, last row) of each single support in a log's arrays."""
    phases = arr["phase"]
    out, start = [], None
    for k in range(len(phases) + 1):
        now = phases[k] if k < len(phases) else ""
        before = phases[k - 1] if k > 0 else ""
        if now != before:
            if start is not None and before.startswith("ssp"):
                out.append((before[4:], start, k - 1))
            start = k
    return out


@pytest.mark.slow
@pytest.mark.parametrize("early", [True, False])
def test_a_foot_landed_early_stays_down(monkeypatch, early):
    """On fast the swing foot lands a few milliseconds before its planned swing end; held
    where it landed, it stays on the ground to the end of the swing, and each swing still
    lasts as planned (a single tick without force is a loaded foot's dropout, which
    walking.report counts apart; a bounce is the foot in the air for several). With no
    early window (TOUCHDOWN_EARLY_S = 0, as before) every such swing bounced: the foot,
    landed, was lifted back to its reference (still above the ground) and landed a second
    time."""
    import walking.outcome
    from walking.params import TIME_STEP_S

    if not early:
        monkeypatch.setattr(walking.outcome, "TOUCHDOWN_EARLY_S", 0.0)
    p = PRESETS["fast"].replace(distance=0.5)
    w = Walker(p)
    w.run()
    assert w.outcome == "walked"
    arr = w.log.arrays()
    swings = _swings(arr)
    assert len(swings) >= 4
    landed_early = bounces = 0
    planned_ticks = round(p.t_ssp / TIME_STEP_S)
    for side, first, last in swings:
        force = arr[f"f_{side}_z"]
        assert last - first + 1 >= planned_ticks  # no swing ends before its plan
        lifted = first + int(np.argmax(force[first:last + 1] <= 0.0))  # the lift-off
        landed = lifted + np.flatnonzero(force[lifted:last + 1]
                                         > walking.outcome.TOUCHDOWN_FORCE_N)
        if len(landed):  # off the ground for 2 ticks or more after the first touchdown
            landed_early += landed[0] < first + planned_ticks
            off = force[landed[0]:last + 1] <= 0.0
            bounces += bool((off[1:] & off[:-1]).any())
    assert landed_early >= len(swings) - 1
    assert bounces == 0 if early else bounces >= len(swings) - 1

"""The DCM step adjustment's math (walking.step_adjustment), the swing it re-plans
(walking.swing_retarget), the capture regions (walking.balance), the re-planned
footsteps and the push spec. No simulation."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from walking.balance import (
    ENGAGED_COM_OVER_SWING,
    ENGAGED_UPPER_BODY_SCALE,
    RECOVERY_DSP_S,
    Balance,
    clip_convex,
    foot_rectangle,
    inside_distance,
)
from walking.errors import ParameterError
from walking.footsteps import plan_footsteps
from walking.fsm import Phase, PhaseSpec
from walking.params import WalkParams
from walking.push_spec import PushSpec
from walking.step_adjustment import (
    CAPTURE_OUTWARD_MAX_M,
    LATERAL_MIN_M,
    StepAdjuster,
    StepLimits,
    clip_to_foot,
    dcm,
    steady_dcm_offset,
    unconstrained_solution,
)
from walking.swing_retarget import RetargetedSwing, quintic_coefficients

OMEGA = math.sqrt(9.81 / 0.46)
WIDE = StepLimits(forward_m=10.0, back_m=10.0, lateral_min_m=-10.0, lateral_max_m=10.0,
                  swing_speed_m_s=1e3, time_left_min_s=0.0, time_left_max_s=5.0,
                  outward_offset_max_m=math.inf)


def test_dcm_is_its_definition():
    c, cd = np.array([0.1, -0.02, 0.46]), np.array([0.3, 0.1, 0.0])
    assert np.allclose(dcm(c, cd, OMEGA), c[:2] + cd[:2] / OMEGA)


def solve(adjuster, xi, cop, stance, side, u_nom, b_nom, t_nom, limits, yaw=0.0):
    return adjuster.solve(np.array(xi), OMEGA, np.array(cop), np.array(stance), yaw, side,
                          np.array(u_nom), np.array(b_nom), t_nom, np.array(u_nom), t_nom,
                          limits)


def test_a_dcm_on_its_way_to_the_nominal_offset_keeps_the_plan():
    """A DCM that (1) brings to u_nom + b_nom at the plan's time is answered by the plan's
    footstep and time."""
    cop, u_nom, t_nom = np.array([0.1, -0.06]), np.array([0.26, 0.06]), 0.17
    b_nom = steady_dcm_offset(0.13, 0.12, 0.35, 0.05, OMEGA, "left", 0.0, -0.03)
    xi = cop + (u_nom + b_nom - cop) / math.exp(OMEGA * t_nom)
    answer = solve(StepAdjuster(), xi, cop, [0.13, -0.06], "left", u_nom, b_nom, t_nom,
                   StepLimits(time_left_min_s=0.05, time_left_max_s=0.3))
    assert np.allclose(answer.step_world_m, u_nom, atol=1e-6)
    assert answer.time_left_s == pytest.approx(t_nom, abs=1e-6)
    assert np.allclose(answer.dcm_offset_m, b_nom, atol=1e-6)


@pytest.mark.parametrize("xi", [[0.2, 0.05], [0.1, -0.1], [0.25, 0.0]])
def test_qp_matches_the_closed_form_without_active_bounds(xi):
    cop, u_nom, b_nom, t_nom = [0.1, -0.06], [0.26, 0.06], [-0.02, -0.03], 0.17
    adjuster = StepAdjuster((1.0, 0.1, 100.0))
    answer = solve(adjuster, xi, cop, [0.13, -0.06], "left", u_nom, b_nom, t_nom, WIDE)
    u, tau, b = unconstrained_solution(np.array(xi), np.array(cop), np.array(u_nom),
                                       math.exp(OMEGA * t_nom), np.array(b_nom),
                                       (1.0, 0.1, 100.0))
    assert np.allclose(answer.step_world_m, u, atol=1e-6)
    assert answer.tau == pytest.approx(tau, abs=1e-6)
    assert np.allclose(answer.dcm_offset_m, b, atol=1e-6)
    # The DCM dynamics hold: u + b = p + (xi - p) tau.
    p = np.array(cop)
    assert np.allclose(answer.step_world_m + answer.dcm_offset_m,
                       p + (np.array(xi) - p) * answer.tau, atol=1e-7)


@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_the_step_stays_in_its_reach_and_never_crosses(yaw):
    """A DCM pushed hard toward the stance side: the swing foot goes as far inward as it
    may (LATERAL_MIN_M from the stance foot, on its own side), never across."""
    adjuster = StepAdjuster()
    stance = np.array([0.13, -0.06])
    left_of = np.array([-math.sin(yaw), math.cos(yaw)])
    ahead = np.array([math.cos(yaw), math.sin(yaw)])
    u_nom = stance + 0.13 * ahead + 0.12 * left_of
    xi = stance + 0.05 * ahead - 0.15 * left_of  # far to the stance foot's outer side
    limits = StepLimits(time_left_min_s=0.17, time_left_max_s=0.17)
    answer = solve(adjuster, xi, stance, stance, "left", u_nom, [0.0, 0.0], 0.17, limits,
                   yaw)
    rel = answer.step_world_m - stance
    assert rel @ left_of == pytest.approx(LATERAL_MIN_M, abs=1e-6)
    # and a push the other way is bounded by the leg's reach
    xi = stance + 0.05 * ahead + 0.6 * left_of
    answer = solve(adjuster, xi, stance, stance, "left", u_nom, [0.0, 0.0], 0.17, limits,
                   yaw)
    rel = answer.step_world_m - stance
    assert rel @ left_of == pytest.approx(limits.lateral_max_m, abs=1e-6)
    assert -limits.back_m - 1e-9 <= rel @ ahead <= limits.forward_m + 1e-9


def test_the_timing_stays_in_its_bounds_and_a_blocked_step_comes_sooner():
    adjuster = StepAdjuster((1.0, 0.1, 100.0))
    stance = np.array([0.13, -0.06])
    limits = StepLimits(time_left_min_s=0.05, time_left_max_s=0.25)
    # pushed toward the stance side: the step cannot follow, so it is taken earlier
    answer = solve(adjuster, [0.17, -0.12], stance, stance, "left", [0.26, 0.06],
                   [-0.02, -0.027], 0.17, limits)
    assert limits.time_left_min_s - 1e-9 <= answer.time_left_s < 0.17
    assert answer.time_left_s <= limits.time_left_max_s + 1e-9


def test_the_capture_row_keeps_the_dcm_inside_the_new_foots_outer_edge():
    """Pushed toward the stance side of a right swing (the swing foot's outer side): at the
    plan's time the foot would meet its reach and the DCM land beyond it; the capture row
    takes the step sooner, the DCM lands at most b_out outward of the new foot's centre."""
    adjuster = StepAdjuster()
    stance = np.array([0.25, 0.02])  # the left foot carries, the right swings
    cop = stance + [0.0, -0.02]  # at its inner edge
    xi, u_nom, b_nom, t_nom = [0.23, -0.10], [0.375, -0.06], [-0.022, 0.027], 0.34
    limits = StepLimits(time_left_min_s=0.175, time_left_max_s=0.42)
    without = solve(adjuster, xi, cop, stance, "right", u_nom, b_nom, t_nom,
                    replace(limits, outward_offset_max_m=math.inf))
    assert -without.dcm_offset_m[1] > CAPTURE_OUTWARD_MAX_M + 0.02  # beyond the outer edge
    answer = solve(adjuster, xi, cop, stance, "right", u_nom, b_nom, t_nom, limits)
    assert answer.captured
    assert -answer.dcm_offset_m[1] <= CAPTURE_OUTWARD_MAX_M + 1e-6
    assert answer.time_left_s < without.time_left_s - 0.02  # sooner
    assert limits.time_left_min_s - 1e-9 <= answer.time_left_s
    assert stance[1] - answer.step_world_m[1] <= limits.lateral_max_m + 1e-6  # in reach
    # (1) holds: u + b = p + (xi - p) tau
    p = np.asarray(cop)
    assert np.allclose(answer.step_world_m + answer.dcm_offset_m,
                       p + (np.asarray(xi) - p) * answer.tau, atol=1e-6)
    # Pushed so far that no step within reach and time catches it: the row is dropped
    # and the foot goes as far as it may.
    far = solve(adjuster, [0.23, -0.3], cop, stance, "right", u_nom, b_nom, t_nom, limits)
    assert not far.captured
    assert stance[1] - far.step_world_m[1] == pytest.approx(limits.lateral_max_m, abs=1e-6)


def test_a_long_double_support_only_when_the_feet_can_bring_the_dcm_back():
    balance = Balance()
    params = WalkParams(t_dsp=0.05)
    feet = {"left": np.array([0.25, 0.02]), "right": np.array([0.31, -0.25])}
    yaw = {"left": 0.0, "right": 0.0}
    balance.dcm = np.array([0.3, -0.26])  # inside the right sole
    assert balance.recovery_dsp_s(params, feet, yaw) == RECOVERY_DSP_S
    balance.dcm = np.array([0.3, -0.30])  # beyond its outer edge
    assert balance.recovery_dsp_s(params, feet, yaw) == params.t_dsp
    # inside_distance: positive inside, negative outside, in metres
    sole = foot_rectangle(np.zeros(2), 0.3)
    assert inside_distance(np.zeros(2), sole) > 0.02
    assert inside_distance(np.array([0.0, 0.5]), sole) < -0.4


def test_engaged_weights_hold_the_com_and_free_the_upper_body():
    balance = Balance()
    params = WalkParams(w_foot_swing=300.0)
    weights = (30.0, 300.0, 100.0, 1.0, 10.0, 0.01)
    assert balance.task_weights(params, weights) == weights  # not engaged: the plan's
    balance.retargeted = RetargetedSwing(0.175, 0.02, 0.35, np.array([0.26, 0.06]))
    w = balance.task_weights(params, weights)
    assert w[0] == ENGAGED_COM_OVER_SWING * 300.0 and w[1:3] == weights[1:3]
    assert w[3:5] == (ENGAGED_UPPER_BODY_SCALE * 1.0, ENGAGED_UPPER_BODY_SCALE * 10.0)
    assert w[5] == weights[5]


def test_steady_offset_limits_and_periodicity():
    # Khadiv et al.'s formula when the double support vanishes
    b = steady_dcm_offset(0.13, 0.12, 0.35, 0.0, OMEGA, "right", 0.0)
    e = math.exp(OMEGA * 0.35)
    assert np.allclose(b, [0.13 / (e - 1), 0.12 / (1 + e)])
    # With a double support, integrating the DCM over one step (CoP from the old foot to
    # the new one, then on it) brings the offset back, mirrored.
    L, W, t_s, t_d = 0.13, 0.12, 0.35, 0.05
    b_right = steady_dcm_offset(L, W, t_s, t_d, OMEGA, "right", 0.0)
    old, new = np.array([0.0, W / 2]), np.array([L, -W / 2])
    xi = new + b_right
    dt = 1e-5
    for k in range(int(round(t_d / dt))):
        p = old + (new - old) * (k + 0.5) * dt / t_d
        xi = xi + OMEGA * (xi - p) * dt
    for _ in range(int(round(t_s / dt))):
        xi = xi + OMEGA * (xi - new) * dt
    b_left = steady_dcm_offset(L, W, t_s, t_d, OMEGA, "left", 0.0)
    assert np.allclose(xi - (new + np.array([L, W])), b_left, atol=2e-4)


def test_clip_to_foot():
    centre = np.array([1.0, 2.0])
    assert np.allclose(clip_to_foot(np.array([1.01, 2.0]), centre, 0.0, 0.07, 0.02),
                       [1.01, 2.0])
    assert np.allclose(clip_to_foot(np.array([1.5, 1.0]), centre, 0.0, 0.07, 0.02),
                       [1.07, 1.98])
    assert np.allclose(clip_to_foot(np.array([1.0, 3.0]), centre, math.pi / 2, 0.07, 0.02),
                       [1.0, 2.07])


def test_quintic_meets_its_end_conditions():
    c = np.zeros((6, 2))
    quintic_coefficients(*(np.array(x) for x in ([0.1, 0.2], [1.0, -1.0], [3.0, 4.0],
                                                  [0.5, 0.1], [0.2, 0.0], [-1.0, 0.0])),
                         0.2, c)
    T = 0.2
    pos = sum(c[k] * T ** k for k in range(6))
    vel = sum(k * c[k] * T ** (k - 1) for k in range(1, 6))
    acc = sum(k * (k - 1) * c[k] * T ** (k - 2) for k in range(2, 6))
    assert np.allclose(c[0], [0.1, 0.2]) and np.allclose(c[1], [1.0, -1.0])
    assert np.allclose(2 * c[2], [3.0, 4.0])
    assert np.allclose(pos, [0.5, 0.1]) and np.allclose(vel, [0.2, 0.0])
    assert np.allclose(acc, [-1.0, 0.0], atol=1e-9)


def test_retargeted_swing_is_continuous_and_consistent():
    state = np.array([[0.1, 0.2, 0.005], [0.3, 0.1, 0.1], [1.0, 2.0, 3.0]])
    swing = RetargetedSwing(0.175, 0.02, 0.35, np.array([0.3, 0.25]))
    swing.retarget(0.05, state, np.array([0.3, 0.25]), 0.3)
    out = np.zeros((3, 3))
    swing.evaluate(0.05, 0.2, out)
    assert np.allclose(out, state)  # continuous in position, velocity and acceleration
    heights = []
    for t in np.arange(0.05, 0.3, 0.005):
        swing.evaluate(t, 0.2, out)
        heights.append(out[0, 2])
    assert max(heights) == pytest.approx(0.02, abs=1e-4)  # the apex is kept
    swing.evaluate(0.3, 0.2, out)
    assert np.allclose(out[0], [0.3, 0.25, 0.0], atol=1e-12)
    # re-planned from its own state to the same footstep and end: the same curve
    swing.evaluate(0.2, 0.2, out)
    again = RetargetedSwing(0.175, 0.02, 0.35, np.array([0.3, 0.25]))
    again.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v)
                           for k, v in swing.__dict__.items()})
    again.retarget(0.2, out.copy(), np.array([0.3, 0.25]), 0.3)
    a, b = np.zeros((3, 3)), np.zeros((3, 3))
    for t in (0.22, 0.25, 0.29):
        swing.evaluate(t, 0.2, a)
        again.evaluate(t, 0.2, b)
        assert np.allclose(a, b, atol=1e-9)


def test_replanned_footsteps_come_back_to_the_line_and_end_at_the_goal():
    feet = {"left": np.array([0.29, -0.19, 0.0]), "right": np.array([0.29, -0.477, 0.0])}
    steps = plan_footsteps(feet, 1.0, 0.13, 0.06, "left", None, alternate=True,
                           lateral_step_max_m=0.03)
    assert steps[0].side == "left"
    assert all(a.side != b.side for a, b in zip(steps, steps[1:], strict=False))
    mids = []
    last = dict(feet)
    for step in steps:
        last[step.side] = step.position_world_m
        mids.append((last["left"][1] + last["right"][1]) / 2)
    assert all(abs(b - a) <= 0.03 + 0.06 + 1e-9 for a, b in zip(mids, mids[1:], strict=False))
    final = {s.side: s.position_world_m for s in steps[-2:]}
    assert np.allclose(final["left"], [1.0, 0.06, 0.0]) and np.allclose(
        final["right"], [1.0, -0.06, 0.0])


@pytest.mark.parametrize("spec", ["1:2", "a:1:2", "1:2:3:4", "-1:2:3", "1:-2:3", "1:200:0",
                                  "1:2:nan", "inf:1:1", "1:2:400"])
def test_bad_push_specs(spec):
    with pytest.raises(ParameterError):
        PushSpec.parse(spec)


def test_push_spec_direction():
    push = PushSpec.parse("0.9:10:90")
    assert push.at_s == 0.9 and np.allclose(push.impulse_world_ns, [0.0, 10.0, 0.0])


@pytest.mark.parametrize("spec", ["1:2", "1:x:3", "1:200:0"])
def test_cli_rejects_a_bad_push_in_one_line(spec, capsys):
    from cli.walk import EXIT_USAGE, main

    with pytest.raises(SystemExit) as exit_:
        main(["--push", spec])
    assert exit_.value.code == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--push" in err


def test_capture_regions():
    """Standing on the right foot with the DCM over it, the robot is captured: the
    1-step region is inside the reach box; with the DCM far out, no step can capture it."""
    from walking.footsteps import Footstep
    balance = Balance()
    params = WalkParams(t_ssp=0.35)
    spec = PhaseSpec(Phase.SSP_LEFT, 0.35, Footstep("left", np.array([0.2, 0.06, 0.0]), 0.0),
                     "right")
    balance.start_phase(spec)
    balance.omega = OMEGA
    stance = np.array([0.1, -0.06])
    sole = stance + np.array([[0.078, -0.03], [0.078, 0.03], [-0.078, 0.03], [-0.078, -0.03]])
    balance.dcm = stance + [0.0, 0.02]
    zero, one = balance.capture_regions(params, spec, 0.1, sole, stance, 0.0)
    assert len(zero) == 4 and len(one) >= 3
    assert (one[:, 1] >= stance[1] + LATERAL_MIN_M - 1e-9).all()  # never across
    balance.dcm = stance + [0.0, -0.3]  # far beyond the outer edge
    assert len(balance.capture_regions(params, spec, 0.1, sole, stance, 0.0)[1]) == 0


def test_clip_convex():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    half = clip_convex(square, square * [0.5, 2.0] - [0.0, 0.5])
    x, y = half.T
    assert np.isclose(0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)), 0.5)  # its area
    assert len(clip_convex(square, square + 2.0)) == 0

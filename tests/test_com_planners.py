"""The CoM planners against their analytic properties (walking.com_planners)."""

import math

import numpy as np
import pytest

from walking import model as M
from walking.com_planners import (
    FINAL_STAND_PLAN_S,
    PREVIEW_DT_S,
    PlanContext,
    PreviewCoM,
    com_target,
    make_planner,
    preview_gains,
    zmp_reference,
)
from walking.errors import ParameterError
from walking.feasibility import convex_hull, nominal_plan
from walking.footsteps import yaw_rotation
from walking.gait_plan import GaitPlan
from walking.params import GRAVITY_M_S2
from walking.presets import preset

# The cart-table ZMP of the preview plan stays this far inside the support polygon [m].
# The reference is 0.03 m from the sole's side edges; the jerk-limited pendulum overshoots
# it sideways as it arrives on a foot, by up to 0.023 m after `fast`'s 0.05 s double
# supports (measured: 6.8 mm inside at the worst, 15-29 mm on slower gaits).
ZMP_PLAN_MARGIN_M = 0.005

GAITS = {
    "fast": preset("fast"),
    "fast turning 90 deg over 3 m": preset("fast").replace(turn_deg=90.0),
    "classroom on zmp-preview": preset("classroom").replace(com_planner="zmp-preview"),
    "seed-feasible on zmp-preview": preset("seed-feasible").replace(com_planner="zmp-preview"),
}


def inside_margin(point, polygon_points):
    """Signed distance of a 2D point inside the convex hull of points (< 0 outside)."""
    hull = convex_hull(polygon_points)
    margin = math.inf
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        edge = b - a
        outward = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)
        margin = min(margin, -float((point - a) @ outward))
    return margin


def support_polygon(sample):
    corners = M.foot_corners_in_centre_frame()[:, :2]
    return np.vstack([corners @ yaw_rotation(sample.feet_yaw[s])[:2, :2].T
                      + sample.feet[s][:2] for s in sample.phase.support_sides])


@pytest.mark.parametrize("name", GAITS)
def test_preview_plan_keeps_its_zmp_inside_the_support_polygon(name):
    params = GAITS[name]
    samples = nominal_plan(params)
    worst = math.inf
    for s in samples:
        zmp = s.com[0, :2] - params.com_height / GRAVITY_M_S2 * s.com[2, :2]
        worst = min(worst, inside_margin(zmp, support_polygon(s)))
    assert worst >= ZMP_PLAN_MARGIN_M


def test_the_methods_plan_needs_a_zmp_outside_the_feet():
    """The same gait on the Hermite planner: the pendulum's ZMP leaves the polygon."""
    params = preset("fast").replace(com_planner="hermite")
    worst = min(inside_margin(s.com[0, :2] - params.com_height / GRAVITY_M_S2 * s.com[2, :2],
                              support_polygon(s)) for s in nominal_plan(params))
    assert worst < -0.1


@pytest.mark.parametrize("name", ["fast", "fast turning 90 deg over 3 m"])
def test_preview_plan_ends_at_rest_between_the_feet(name):
    params = GAITS[name]
    planner = make_planner("zmp-preview")
    last = nominal_plan(params, planner)[-1]
    assert last.phase.value == "stand"
    end = planner.last_plan.evaluate(FINAL_STAND_PLAN_S)  # the final stand's plan
    mid = (last.feet["left"] + last.feet["right"]) / 2
    # the zmp reference is zmp_forward_offset ahead of each foot's centre
    ahead = params.zmp_forward_offset * np.array([math.cos(last.feet_yaw["left"]),
                                                  math.sin(last.feet_yaw["left"])])
    assert np.allclose(end.position[:2], mid[:2] + ahead, atol=1e-3)
    assert np.linalg.norm(end.velocity) < 1e-3 and end.position[2] == params.com_height


@pytest.mark.parametrize("name", ["brisk", "fast"])
def test_the_zmp_reference_rolls_heel_to_toe_in_single_support(name):
    """In every single support but the walk's last the reference goes along the stance
    sole from zmp_forward_offset - zmp_travel / 2 to + zmp_travel / 2, linearly in time
    (fast: zmp_travel 0, a still point); each double support starts where the single
    support before it ended (the toe) and ends where the next starts (the heel)."""
    params = preset(name).replace(distance=1.2)
    gait = GaitPlan(params)
    ctx = PlanContext(params, tuple(gait.schedule), 0, np.array([0.0, 0.0, params.com_height]),
                      np.zeros(3), {s: gait.feet_landed[s].copy() for s in M.SIDES},
                      dict(gait.feet_yaw), None, 0.0)
    ref = zmp_reference(ctx, PREVIEW_DT_S, gait.planned_duration_s())
    feet = {s: gait.feet_landed[s][:2].copy() for s in M.SIDES}
    swings = [j for j, spec in enumerate(gait.schedule) if spec.phase.swing_side is not None]
    k, toe = 0, None
    for j, spec in enumerate(gait.schedule[:-1]):
        n = round(spec.duration_s / PREVIEW_DT_S)
        if spec.phase.swing_side is not None:
            travel = params.zmp_travel if j != swings[-1] else 0.0
            along = params.zmp_forward_offset + travel * (np.arange(n) / n - 0.5)
            stance = feet[spec.support_side]
            expected = stance + along[:, None] * np.array([1.0, 0.0])  # a straight walk
            np.testing.assert_allclose(ref[k:k + n], expected, atol=1e-12)
            if toe is not None:  # the double support before came from the last toe
                np.testing.assert_allclose(ref[k - round(params.t_dsp / PREVIEW_DT_S)], toe,
                                           atol=1e-12)
            toe = stance + (params.zmp_forward_offset + travel / 2) * np.array([1.0, 0.0])
            feet[spec.phase.swing_side] = spec.footstep.position_world_m[:2]
        k += n
    assert len(swings) >= 8 and (params.zmp_travel > 0) == (name == "brisk")


def test_preview_gains_hold_a_constant_reference():
    """With the reference still at z forever, x = (z, 0, 0) is a fixed point:
    -K x + sum_j f_j z = 0, i.e. sum f_j = K[0], at any horizon (the tail beyond it is
    folded into the last gain)."""
    for horizon in (0.3, 1.6):
        gains = preview_gains(0.47, horizon)
        assert gains.preview.sum() == pytest.approx(gains.K[0], rel=1e-9)
    # and the closed loop is stable
    closed = gains.A - np.outer(gains.B, gains.K)
    assert np.abs(np.linalg.eigvals(closed)).max() < 1.0


def test_preview_plan_is_exact_between_its_knots():
    """Constant jerk per interval: velocity and acceleration are the derivatives of the
    position at any time, and all three are continuous across knots."""
    states = np.zeros((3, 3, 2))
    jerks = np.array([[2.0, -1.0], [-3.0, 0.5]])
    dt = PREVIEW_DT_S
    for k in range(2):
        x = states[k]
        j = jerks[k]
        states[k + 1, 0] = x[0] + x[1] * dt + x[2] * dt ** 2 / 2 + j * dt ** 3 / 6
        states[k + 1, 1] = x[1] + x[2] * dt + j * dt ** 2 / 2
        states[k + 1, 2] = x[2] + j * dt
    plan = PreviewCoM(states, jerks, dt, 2 * dt, 0.47)
    ts = np.linspace(0.0005, 2 * dt - 0.0005, 13)
    h = 1e-7
    for t in ts:
        now, before, after = plan.evaluate(t), plan.evaluate(t - h), plan.evaluate(t + h)
        assert np.allclose((after.position - before.position) / (2 * h), now.velocity, atol=1e-6)
        assert np.allclose((after.velocity - before.velocity) / (2 * h), now.acceleration,
                           atol=1e-6)
    knot = plan.evaluate(dt)
    assert np.allclose(knot.position[:2], states[1, 0]) and np.allclose(knot.velocity[:2],
                                                                        states[1, 1])


def test_hermite_target_is_offset_toward_the_walking_line_across_the_foot():
    target = com_target("left", np.array([0.1, 0.06, 0.0]), 0.0, 0.05, 0.47)
    assert np.allclose(target, [0.1, 0.01, 0.47])
    target = com_target("right", np.array([0.1, -0.06, 0.0]), 0.0, 0.02, 0.47)
    assert np.allclose(target, [0.1, -0.04, 0.47])
    # a foot heading +y (turned left by 90 deg): its inner side is +x for the left foot
    target = com_target("left", np.array([0.0, 0.0, 0.0]), math.pi / 2, 0.05, 0.47)
    assert np.allclose(target, [0.05, 0.0, 0.47])


def test_hermite_plan_is_rest_to_rest_onto_the_target():
    params = preset("classroom")
    samples = nominal_plan(params)
    dsp = [s for s in samples if s.phase.value == "dsp"]
    assert np.abs(samples[0].com[1]).max() == 0.0
    assert min(np.linalg.norm(s.com[1]) for s in dsp) == pytest.approx(0.0, abs=1e-12)


def test_bad_planner_values():
    with pytest.raises(ParameterError, match="zmp-preview"):
        make_planner("dcm")
    with pytest.raises(ParameterError, match="preview_horizon"):
        preset("fast").replace(preview_horizon=-1.0)
    with pytest.raises(ParameterError, match="com_planner"):
        preset("fast").replace(com_planner="bogus")

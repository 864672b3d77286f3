import numpy as np
import pytest

from walking.feasibility import _distance_outside_box, check_feasibility, convex_hull
from walking.presets import PRESETS


@pytest.fixture(scope="module")
def seed_report():
    return check_feasibility(PRESETS["seed"])


def test_seed_is_reported_infeasible_with_reasons(seed_report):
    r = seed_report
    assert not r.feasible
    kinds = {v.requirement for v in r.violations}
    assert {"joint torque", "friction", "centre of pressure",
            "unilateral contact (swing alone)"} <= kinds
    assert r.max_torque_ratio > 5
    # The swing alone, pelvis still: the ground would have to pull (measured about
    # -490 N .. +1180 N), and the swing hip needs several times its 84 N m limit.
    swing = r.swing_pelvis_still
    assert swing.min_vertical_force_n < -300 and swing.max_vertical_force_n > 900
    assert swing.torque_by_joint_nm["r_hip_pitch"] > 3 * 84
    assert r.peak_com_horizontal_acc_m_s2 > 20
    assert "N m" in r.summary()


def test_calm_gait_needs_no_impossible_torque():
    r = check_feasibility(PRESETS["classroom"])
    assert r.max_torque_ratio < 1.0
    assert r.min_vertical_force_n > 0
    assert r.max_friction_ratio < 0.2
    assert r.swing_pelvis_still.min_vertical_force_n > 0


def test_zmp_distance_helper():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert len(convex_hull(np.vstack([square, [[0.5, 0.5]]]))) == 4
    assert _distance_outside_box(np.array([0.5, 0.5]), square) == 0.0
    assert _distance_outside_box(np.array([2.0, 0.5]), square) == pytest.approx(1.0)


def test_a_plan_out_of_the_legs_reach_says_so_and_stays_finite():
    """0.12 m steps at the classroom's CoM height are out of the legs' reach in its double
    supports: the check names it, and differentiates only where the IK converged (a pose
    that was not reached has no motion to differentiate; before, its jumps gave 1e18 N)."""
    import math

    r = check_feasibility(PRESETS["classroom"].replace(step_length=0.12, distance=0.5))
    reach = [v for v in r.violations if v.requirement == "reach"]
    assert reach and reach[0].worst_value > 0.01
    assert math.isfinite(r.max_torque_ratio) and r.max_torque_ratio < 100
    assert math.isfinite(r.min_vertical_force_n) and math.isfinite(r.max_vertical_force_n)


@pytest.mark.slow
def test_brisk_plan_passes_and_needs_its_heel_to_toe_roll():
    """brisk's plan meets every requirement; the same gait with its ZMP reference held
    still on the ankle does not (the stance ankle and knee past their torque limits)."""
    brisk = PRESETS["brisk"]
    report = check_feasibility(brisk)
    assert report.feasible, report.summary()
    still = check_feasibility(brisk.replace(zmp_travel=0.0))
    assert not still.feasible
    assert any(v.requirement == "joint torque" for v in still.violations)

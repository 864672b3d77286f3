import itertools
import math

import numpy as np
import pytest

from walking.errors import ParameterError
from walking.footsteps import WalkPath, generate_footsteps
from walking.params import WalkParams


def test_alternating_and_ending_side_by_side():
    steps = generate_footsteps(0.5, 0.08, 0.06)
    sides = [s.side for s in steps]
    assert all(a != b for a, b in itertools.pairwise(sides))
    xs = [s.x for s in steps]
    assert np.all(np.diff(xs) >= -1e-12)
    assert np.allclose(np.diff(xs)[:-2], 0.08)
    assert xs[-1] == xs[-2] == pytest.approx(0.5)
    for s in steps:
        assert s.position_world_m[1] == pytest.approx(0.06 if s.side == "left" else -0.06)
        assert s.position_world_m[2] == 0.0


def test_exact_multiple_has_no_zero_step():
    steps = generate_footsteps(0.4, 0.1, 0.06)
    assert [round(s.x, 9) for s in steps] == [0.1, 0.2, 0.3, 0.4, 0.4]


def test_zero_distance_and_bad_values():
    assert generate_footsteps(0.0, 0.08, 0.06) == []
    for args in ((0.5, 0.0, 0.06), (0.5, 0.08, -1), (-1, 0.08, 0.06)):
        with pytest.raises(ParameterError):
            generate_footsteps(*args)


@pytest.mark.parametrize("turn_deg", [90.0, -45.0])
def test_turning_footsteps_follow_the_arc(turn_deg):
    """Each footprint sits spread off a circle of radius R = distance / turn, at arc length
    k * step_length along it, heading along its tangent; the walk ends side by side."""
    distance, step, spread = 1.0, 0.05, 0.06
    turn = math.radians(turn_deg)
    steps = generate_footsteps(distance, step, spread, turn_rad=turn)
    radius = distance / turn  # signed: the centre is at (0, radius), left for a left turn
    centre = np.array([0.0, radius])
    for k, s in enumerate(steps[:-1], start=1):
        arc = min(k * step, distance)
        heading = arc / radius
        assert s.yaw_rad == pytest.approx(heading)
        # the path point at this arc length, then spread to the foot's side
        on_path = centre + radius * np.array([math.sin(heading), -math.cos(heading)])
        side = 1.0 if s.side == "left" else -1.0
        expected = on_path + side * spread * np.array([-math.sin(heading), math.cos(heading)])
        assert np.allclose(s.position_world_m[:2], expected, atol=1e-12)
        assert s.position_world_m[2] == 0.0
    last, joining = steps[-2], steps[-1]
    assert last.yaw_rad == joining.yaw_rad == pytest.approx(turn)
    gap = joining.position_world_m - last.position_world_m
    assert np.linalg.norm(gap) == pytest.approx(2 * spread)
    assert abs(gap[:2] @ [math.cos(turn), math.sin(turn)]) < 1e-12  # side by side
    assert all(a.side != b.side for a, b in itertools.pairwise(steps))


def test_a_turn_that_crosses_the_feet_is_refused():
    # radius 0.5 / (pi/2) = 0.32 m is fine; 0.1 m over 90 deg (radius 0.064 m) is not
    generate_footsteps(0.5, 0.05, 0.06, turn_rad=math.pi / 2)
    with pytest.raises(ParameterError, match="feet would cross"):
        generate_footsteps(0.1, 0.05, 0.06, turn_rad=math.pi / 2)
    with pytest.raises(ParameterError, match="turn_deg|feet would cross"):
        WalkParams(distance=0.1, turn_deg=90.0)


def test_path_coordinates_invert_points():
    for curvature in (0.0, 1.5, -1.5):
        path = WalkPath(np.array([0.3, -0.2, 0.0]), 0.4, curvature)
        for s in (-1.0, 0.0, 0.7, 1.9):
            for lateral in (-0.06, 0.0, 0.06):
                got = path.coordinates(path.offset_point(s, lateral))
                assert got == pytest.approx((s, lateral), abs=1e-12)


def test_the_footprint_check_uses_the_model_s_sole_width():
    """walking.footsteps keeps the sole's half width as a literal (it stays free of
    Pinocchio); it must be walking.model's box."""
    from walking import footsteps, model

    assert footsteps.FOOT_HALF_WIDTH_M == model.FOOT_HALF_WIDTH_M

import numpy as np
import pytest

from walking.presets import PRESETS
from walking.swing import (
    MidpointHermite,
    SwingContext,
    midpoint_hermite,
    midpoint_velocity,
)

P0 = np.array([0.0, -0.06, 0.0])
P1 = np.array([0.16, -0.06, 0.0])


def junction_accelerations(traj):
    half = traj.first.duration_s
    return traj.first.evaluate(half)[2], traj.second.evaluate(0.0)[2]


def test_continuous_acceleration_rule_has_equal_accelerations_at_the_apex():
    traj = midpoint_hermite(P0, P1, 0.1, 0.3, "continuous-acceleration")
    a_before, a_after = junction_accelerations(traj)
    assert np.allclose(a_before, a_after, atol=1e-9)


def test_finite_difference_rule_jumps_at_the_apex():
    T = 0.3
    traj = midpoint_hermite(P0, P1, 0.1, T, "finite-difference")
    a_before, a_after = junction_accelerations(traj)
    D = P1[0] - P0[0]
    # The jump in x is 8 D / T^2 (walking.swing's docstring).
    assert a_after[0] - a_before[0] == pytest.approx(8 * D / T**2)
    assert a_before[2] == pytest.approx(a_after[2])  # vertical: apex velocity 0 either way


def test_midpoint_rules():
    T = 0.4
    assert np.allclose(midpoint_velocity(P0, P1, T, "finite-difference"), (P1 - P0) / T)
    assert np.allclose(midpoint_velocity(P0, P1, T, "continuous-acceleration"),
                       6 * (P1 - P0) / (8 * T / 2))
    with pytest.raises(ValueError):
        midpoint_velocity(P0, P1, T, "nope")


@pytest.mark.parametrize("rule", ["finite-difference", "continuous-acceleration"])
def test_swing_passes_apex_and_rests_at_the_ends(rule):
    traj = midpoint_hermite(P0, P1, 0.05, 0.3, rule)
    start, apex, end = traj.evaluate(0.0), traj.evaluate(0.15), traj.evaluate(0.3)
    assert np.allclose(start.position, P0) and np.allclose(end.position, P1)
    assert np.allclose(start.velocity, 0) and np.allclose(end.velocity, 0)
    assert np.allclose(apex.position, [0.08, -0.06, 0.05])
    zs = [traj.evaluate(t).position[2] for t in np.linspace(0, 0.3, 61)]
    assert max(zs) == pytest.approx(0.05, abs=1e-9)
    assert min(zs) >= -1e-12


@pytest.mark.parametrize("rule", ["finite-difference", "continuous-acceleration"])
def test_samples_are_the_trajectory_at_every_tick(rule):
    """What the walker's loop reads (samples every 1 ms) is the trajectory itself, the
    apex tick on the first segment, the last sample at the touchdown."""
    params = PRESETS["classroom"].replace(swing_rule=rule, t_ssp=0.35)
    traj = MidpointHermite(rule).plan(SwingContext(params, P0, P1, params.t_ssp))
    samples = traj.samples(0.001)
    assert samples.shape == (351, 3, 3)
    for k in (0, 1, 174, 175, 176, 349, 350):
        np.testing.assert_allclose(samples[k], np.array(traj.evaluate(k * 0.001)), atol=1e-12)
    np.testing.assert_allclose(samples[-1, 0], P1, atol=1e-12)

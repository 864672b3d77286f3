import numpy as np
import pytest

from walking.splines import CubicHermite


def test_boundary_values_and_derivatives(rng):
    for _ in range(10):
        p0, v0, p1, v1 = (rng.normal(size=3) for _ in range(4))
        T = rng.uniform(0.05, 2.0)
        s = CubicHermite(p0, v0, p1, v1, T)
        pos0, vel0, _ = s.evaluate(0.0)
        posT, velT, _ = s.evaluate(T)
        assert np.allclose(pos0, p0) and np.allclose(posT, p1)
        assert np.allclose(vel0, v0) and np.allclose(velT, v1)
        h = 1e-6
        for t in np.linspace(0.01 * T, 0.99 * T, 7):
            p_minus, v_minus, _ = s.evaluate(t - h)
            p_plus, v_plus, _ = s.evaluate(t + h)
            _, vel, acc = s.evaluate(t)
            assert np.allclose((p_plus - p_minus) / (2 * h), vel, atol=1e-6)
            assert np.allclose((v_plus - v_minus) / (2 * h), acc, atol=1e-4 / T)


def test_hold_outside_interval():
    s = CubicHermite(np.zeros(3), np.ones(3), np.ones(3), np.zeros(3), 1.0)
    p, v, a = s.evaluate(2.0)
    assert np.allclose(p, 1) and np.allclose(v, 0) and np.allclose(a, 0)


def test_rejects_nonpositive_duration():
    with pytest.raises(ValueError):
        CubicHermite(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 0.0)


def test_vectorized_positions_match_evaluate(rng):
    from walking.swing import midpoint_hermite

    s = CubicHermite(*(rng.normal(size=3) for _ in range(4)), 0.7)
    ts = np.linspace(-0.1, 0.8, 37)
    expected = np.array([s.evaluate(min(max(t, 0.0), 0.7))[0] for t in ts])
    assert np.allclose(s.positions(ts), expected)
    swing = midpoint_hermite(np.zeros(3), np.array([0.1, 0.0, 0.0]), 0.05, 0.4,
                             "continuous-acceleration")
    ts = np.linspace(0.0, 0.4, 41)
    assert np.allclose(swing.positions(ts), [swing.evaluate(t).position for t in ts])

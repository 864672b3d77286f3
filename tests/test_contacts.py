import numpy as np
import pytest

from walking.contacts import friction_pyramid, pyramid_mu


def inside(C, lo, hi, f):
    r = C @ f
    return bool(np.all(r >= lo - 1e-12) and np.all(r <= hi + 1e-12))


def test_inner_pyramid_inside_cone_outer_contains_it(rng):
    mu = 0.7
    C_in, lo_in, hi_in = friction_pyramid(pyramid_mu(mu, "inner"), 1)
    C_out, lo_out, hi_out = friction_pyramid(pyramid_mu(mu, "outer"), 1)
    for _ in range(2000):
        f = np.array([*rng.uniform(-1, 1, 2), rng.uniform(0.01, 1)])
        in_cone = np.hypot(f[0], f[1]) <= mu * f[2]
        if inside(C_in, lo_in, hi_in, f):
            assert in_cone
        if in_cone:
            assert inside(C_out, lo_out, hi_out, f)


def test_no_pulling_force(rng):
    """The faces alone refuse every pulling force (f_z < 0), however small mu~ is."""
    for mu_tilde in (0.5, 0.1 / np.sqrt(2), 1e-3):
        C, lo, hi = friction_pyramid(mu_tilde, 4)
        assert C.shape == (16, 12)
        for _ in range(500):
            f = rng.uniform(-1, 1, 12)
            f[3 * rng.integers(4) + 2] = -rng.uniform(1e-6, 1)
            assert not inside(C, lo, hi, f)


def test_pyramid_needs_positive_mu():
    for bad in (0.0, -0.5, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            friction_pyramid(bad, 1)


def test_cone_choice():
    assert pyramid_mu(1.0, "outer") == 1.0
    assert pyramid_mu(1.0, "inner") == pytest.approx(1 / np.sqrt(2))
    with pytest.raises(ValueError):
        pyramid_mu(1.0, "x")

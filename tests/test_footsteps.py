import itertools

import numpy as np
import pytest

from walking.errors import ParameterError
from walking.footsteps import generate_footsteps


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

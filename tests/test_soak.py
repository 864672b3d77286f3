import pytest

from walking.presets import PRESETS
from walking.soak import soak

pytestmark = pytest.mark.slow


def test_short_soak_back_and_forth():
    res = soak(PRESETS["classroom"].replace(distance=0.1), wall_time_s=120.0, max_walks=3)
    assert not res.fell, res.fall_reason
    assert res.walks_completed == 3
    assert res.threads_end == res.threads_start
    # The full 30-minute soak (benchmarks/soak.py) bounds growth at 20 MB; a short one
    # must not grow by more than a few MB once warmed up.
    assert res.rss_growth_mb < 10.0

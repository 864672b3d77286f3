"""The per-tick series: every sample, or a bounded ring of the last ones."""

import numpy as np
import pytest

from walking.recorder import INITIAL_ROWS, Series, SeriesTable


@pytest.mark.parametrize("capacity", [None, 7])
def test_series_and_table_keep_the_right_samples_in_order(capacity):
    n = 2 * INITIAL_ROWS + 3 if capacity is None else 3 * capacity + 2  # grows / wraps
    series, table = Series(capacity), SeriesTable(("a", "b"), capacity)
    for i in range(n):
        series.append(float(i))
        table.append((float(i), -float(i)))
    kept = np.arange(n if capacity is None else capacity, dtype=float)
    if capacity is not None:
        kept += n - capacity
    assert len(series) == len(table) == len(kept)
    assert np.array_equal(series.values(), kept)
    assert np.array_equal(table.values("a"), kept)
    assert np.array_equal(table.series("b").values(), -kept)


def test_a_log_rebuilt_from_raw_pieces_is_the_same_log():
    """walking.background sends the log to its recorder process a piece at a time
    (Recorder.raw); extended piece by piece (past the initial size too), the copy reads
    back as the log extended at once."""
    from walking.recorder import _SLICES, PHASES, ROW_WIDTH, Recorder

    rng = np.random.default_rng(0)
    n = INITIAL_ROWS + 100
    rows = rng.normal(size=(n, ROW_WIDTH))
    rows[:, _SLICES["phase"]] = rng.integers(0, len(PHASES), size=(n, 1))
    rows[:, _SLICES["qp_status"]] = 0
    joints = rng.normal(size=(n, 7 + 3 * 3))
    whole, copy = Recorder(3), Recorder(3)
    whole.extend(rows, joints)
    for start, stop in ((0, 10), (10, INITIAL_ROWS - 1), (INITIAL_ROWS - 1, n)):
        copy.extend(*whole.raw(start, stop))
    a, b = whole.arrays(), copy.arrays()
    assert len(copy) == n and a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    assert np.array_equal(a["q_joints"], joints[:, 7:10])
    with pytest.raises(ValueError, match="do not fit a log of 4 joints"):
        Recorder(4).extend(*whole.raw(0, 5))

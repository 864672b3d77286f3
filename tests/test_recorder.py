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

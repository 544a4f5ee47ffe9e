"""Window scores -> trial decisions, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.decisions import aggregate_windows

LOGP = np.log(
    np.array([[0.9, 0.1], [0.2, 0.8], [0.3, 0.7], [0.6, 0.4], [0.45, 0.55]], dtype=np.float64)
)
COUNTS = np.array([3, 2])


def test_trial_is_the_mean_log_probability():
    out = aggregate_windows(LOGP, COUNTS, "trial")
    np.testing.assert_allclose(out, [LOGP[:3].mean(0), LOGP[3:].mean(0)])


def test_vote_counts_window_winners():
    out = aggregate_windows(LOGP, COUNTS, "vote")
    np.testing.assert_allclose(out, [[1 / 3, 2 / 3], [0.5, 0.5]])


def test_last_takes_each_trial_last_window():
    np.testing.assert_array_equal(aggregate_windows(LOGP, COUNTS, "last"), LOGP[[2, 4]])


def test_unknown_decision():
    with pytest.raises(ValueError, match="decision must be one of"):
        aggregate_windows(LOGP, COUNTS, "median")

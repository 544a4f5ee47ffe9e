"""Data for the protocols: the training/evaluation session split."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from skeegvid.evaluation.data import split_sessions


def test_split_sessions_rules():
    meta = pd.DataFrame({"subject": [1] * 5, "session": ["01T", "02T", "03T", "04E", "05E"]})
    np.testing.assert_array_equal(split_sessions(meta), [True, True, True, False, False])
    meta = pd.DataFrame({"subject": [1, 1, 2, 2], "session": ["0train", "1test"] * 2})
    np.testing.assert_array_equal(split_sessions(meta), [True, False, True, False])
    meta = pd.DataFrame({"subject": [1] * 4, "session": ["10", "2", "1", "0"]})
    # Natural order 0, 1, 2, 10: the first half trains.
    np.testing.assert_array_equal(split_sessions(meta), [False, False, True, True])
    meta = pd.DataFrame({"subject": [1] * 3, "session": ["0", "1", "2"]})
    np.testing.assert_array_equal(split_sessions(meta), [True, True, False])
    np.testing.assert_array_equal(split_sessions(meta, train_sessions=["2"]), [False, False, True])
    with pytest.raises(ValueError, match="at least two sessions"):
        split_sessions(pd.DataFrame({"subject": [1, 1], "session": ["0", "0"]}))
    with pytest.raises(ValueError, match="leaves no"):
        split_sessions(meta, train_sessions=["0", "1", "2"])

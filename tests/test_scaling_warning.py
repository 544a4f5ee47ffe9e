"""The scaling=None warning names the estimators' real default scaling (issue 37)."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

from skeegvid import EEGVIDClassifier, TLPPretrainer
from skeegvid.scaling import _warn_if_implausible


@pytest.mark.parametrize("estimator", [EEGVIDClassifier, TLPPretrainer])
def test_volts_warning_names_the_default(estimator):
    default = inspect.signature(estimator).parameters["scaling"].default
    with pytest.warns(UserWarning, match="looks like Volts") as record:
        _warn_if_implausible(np.full(4, 1e-5))
    message = str(record[0].message)
    named = re.findall(r"scaling='(\w+)' \(the default\)", message)
    assert named == [default], message

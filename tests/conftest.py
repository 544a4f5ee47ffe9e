"""Test configuration: nothing is written to the home directory.

MNE's config, MOABB's results and matplotlib's cache are redirected to a
temporary folder before any of those libraries is imported.
"""

from __future__ import annotations

import os
import tempfile

_TMP_HOME = tempfile.mkdtemp(prefix="skeegvid-tests-")
for _var, _sub in [
    ("MNE_HOME", "mne"),
    ("MNE_DATA", "mne_data"),
    ("MOABB_RESULTS", "moabb_results"),
    ("MPLCONFIGDIR", "mpl"),
    ("_MNE_FAKE_HOME_DIR", "home"),
]:
    _path = os.path.join(_TMP_HOME, _sub)
    os.makedirs(_path, exist_ok=True)
    os.environ.setdefault(_var, _path)
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(autouse=True)
def _torch_threads_unchanged():
    """Fail a test that leaves torch's thread count changed.

    Float sums depend on the thread count, so a leaked change makes later
    tests compare fits run under different settings (it broke CI once).
    """
    import torch

    before = torch.get_num_threads()
    yield
    assert torch.get_num_threads() == before, "the test changed torch's thread count"

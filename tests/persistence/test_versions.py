"""Saved formats are versioned; old ones are upgraded on load, so ``forward`` and ``_scale``
stay plain (issue 32, "Back-compat inside forward").
"""

from __future__ import annotations

import io
import json
import pickle
import warnings

import numpy as np
import pytest
import torch
from _data import planted_trials

from skeegvid import EEGVIDClassifier
from skeegvid._serialization import PICKLE_FORMAT, load_module
from skeegvid.persistence import FORMAT_VERSION, MANIFEST, load, save

from . import hostile

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, max_epochs=1, random_state=0)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    X, y = planted_trials(n_trials=12, n_windows=3, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = EEGVIDClassifier(
            "eegvid", module_kwargs=dict(emb_dim=16, n_layers=1, n_heads=2, pool=8), **FAST
        ).fit(X, y)
    return clf, X, save(clf, tmp_path_factory.mktemp("v") / "clf")


def _identity_scaled(clf):
    ref = pickle.loads(pickle.dumps(clf))
    ref.input_center_, ref.input_scale_ = np.zeros(clf.n_chans_), np.ones(clf.n_chans_)
    return ref


def test_the_manifest_records_the_format_version(fitted):
    assert json.loads((fitted[2] / MANIFEST).read_text())["format_version"] == FORMAT_VERSION == 2


def test_a_format_1_file_loads_bit_identically(fitted, tmp_path):
    clf, X, path = fitted
    old = hostile.rewrite(path, tmp_path / "v1", lambda m: m.__setitem__("format_version", 1))
    np.testing.assert_array_equal(load(old).predict_proba(X), clf.predict_proba(X))


def test_a_format_1_file_from_before_input_scaling_is_upgraded(fitted, tmp_path):
    clf, X, path = fitted

    def before_scaling(m):
        m["format_version"] = 1
        for est in (m["object"], m["object"]["state"]["pretrainer_"]):
            del est["state"]["input_center_"], est["state"]["input_scale_"]

    loaded = load(hostile.rewrite(path, tmp_path / "v1", before_scaling))
    np.testing.assert_array_equal(loaded.input_center_, np.zeros(clf.n_chans_))
    np.testing.assert_array_equal(loaded.pretrainer_.input_scale_, np.ones(clf.n_chans_))
    np.testing.assert_array_equal(loaded.predict_proba(X), _identity_scaled(clf).predict_proba(X))


def test_a_pickle_from_before_input_scaling_is_upgraded(fitted):
    clf, X, _ = fitted
    state = clf.__getstate__()
    del state["input_center_"], state["input_scale_"]
    old = EEGVIDClassifier.__new__(EEGVIDClassifier)
    old.__setstate__(pickle.loads(pickle.dumps(state)))
    np.testing.assert_array_equal(old.predict_proba(X), _identity_scaled(clf).predict_proba(X))


def test_a_module_pickled_before_target_norm_and_keep_is_upgraded(fitted):
    clf, X, _ = fitted
    module = pickle.loads(pickle.dumps(clf)).module_
    assert type(module).__name__ == "TLPDecoder"
    del module.keep, module.tlp.target_norm  # what a module pickled before them lacked
    buffer = io.BytesIO()
    torch.save({"module": module, "parametrizations": []}, buffer)  # the format-1 payload
    restored = load_module(buffer.getvalue())
    assert restored.keep is True and restored.tlp.target_norm is None
    assert PICKLE_FORMAT == 2
    # forward reads the attributes plainly, in training too (the keep-loss target branch)
    from skeegvid.nn.data import EventCollator, EventDataset

    bank, counts = clf._windows(clf._validate_predict_input(X))
    data = EventDataset(bank, counts, np.zeros(len(counts), dtype=np.int64))
    batch, _ = EventCollator(clf.n_history)([data[i] for i in range(len(data))])
    out = restored.train()(batch)
    assert "s_target" in out and bool(out["has_target"].any())

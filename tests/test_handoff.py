"""The Stage 1 -> Stage 2 handoff: one fit, one split, one scaling, also with random_state=None."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _data import planted_trials
from sklearn.base import clone

from skeegvid import EEGVIDClassifier, TLPPretrainer

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, max_epochs=2)


def _fit(est, X, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return est.fit(X, y)


@pytest.fixture
def global_rng():
    """Seed numpy's global generator (what random_state=None draws from), then restore it."""
    state = np.random.get_state()
    yield lambda seed: np.random.seed(seed)
    np.random.set_state(state)


@pytest.mark.parametrize("random_state", [None, "RandomState", 0])
def test_both_stages_validate_on_the_same_trials_and_share_the_scaling(random_state):
    X, y = planted_trials(n_trials=60, n_windows=3, seed=3)
    if random_state == "RandomState":
        random_state = np.random.RandomState(5)
    clf = _fit(EEGVIDClassifier("EEGNetv4", random_state=random_state, **FAST), X, y)
    pre = clf.pretrainer_
    assert clf.stages_ == ["stage1", "stage2"]
    np.testing.assert_array_equal(pre.val_events_, clf.val_events_)
    np.testing.assert_array_equal(pre.input_center_, clf.input_center_)
    np.testing.assert_array_equal(pre.input_scale_, clf.input_scale_)
    # Stage 1 also trains on exactly Stage 2's (all labelled) training trials.
    np.testing.assert_array_equal(pre.train_events_, clf.train_events_)


def test_stage2_validation_labels_never_reach_stage1_training(global_rng):
    """Flipping the labels of Stage 2's validation trials leaves Stage 1's training loss as is.

    Stage 1 sees labels through its weak CE on its training trials: those must
    be Stage 2's training trials, never its validation trials.
    """
    X, y = planted_trials(n_trials=40, n_windows=3, seed=4)
    # One trial of a third class: the split then cannot stratify (a class of one),
    # so it is a permutation that does not depend on the labels, and the flip
    # below cannot move it.
    y[0] = 2

    def fit(labels):
        global_rng(7)  # random_state=None draws from the global generator
        return _fit(EEGVIDClassifier("EEGNetv4", random_state=None, **FAST), X, labels)

    a = fit(y)
    flipped = y.copy()
    val = a.val_events_[y[a.val_events_] < 2]
    assert len(val) >= 5
    flipped[val] = 1 - y[val]
    b = fit(flipped)
    np.testing.assert_array_equal(a.val_events_, b.val_events_)  # the same split
    assert a.pretrainer_.history_[:, "train_loss"] == b.pretrainer_.history_[:, "train_loss"]
    # The validation loss does read the flipped labels (else this test proves nothing).
    assert a.history_[:, "valid_loss"] != b.history_[:, "valid_loss"]


def test_the_default_pretrainer_takes_the_classifiers_settings():
    clf = EEGVIDClassifier(
        "EEGNetv4", n_history=2, latent_dim=8, max_epochs=3, patience=2, val_ratio=0.3
    )
    pre = clf.get_params()["pretrain"]
    assert pre is True
    from skeegvid._stage1 import default_pretrainer

    params = default_pretrainer(clf).get_params()
    assert params["module"] == "EEGNetv4" and params["latent_dim"] == 8
    assert (params["n_history"], params["max_epochs"], params["patience"]) == (2, 3, 2)
    assert params["val_ratio"] == 0.3
    assert params["lambda_cls"] == TLPPretrainer().lambda_cls  # Stage 1's own defaults


def test_an_unfitted_pretrainer_at_its_defaults_takes_the_shared_settings():
    X, y = planted_trials(n_trials=30, n_windows=3, seed=5)
    shared = dict(n_history=2, scaling="channel", val_ratio=0.3, random_state=None)
    pre = TLPPretrainer("EEGNetv4", **FAST)
    clf = _fit(EEGVIDClassifier("EEGNetv4", pretrain=pre, **shared, **FAST), X, y)
    assert {k: clf.pretrainer_.get_params()[k] for k in shared} == shared
    np.testing.assert_array_equal(clf.pretrainer_.val_events_, clf.val_events_)
    assert pre.get_params()["n_history"] == 4  # the user's object is cloned, not changed


@pytest.mark.parametrize(
    "name, value",
    [("val_ratio", 0.4), ("n_history", 2), ("scaling", "channel"), ("random_state", 7)],
)
def test_an_unfitted_pretrainer_that_contradicts_the_classifier_raises(name, value):
    X, y = planted_trials(n_trials=20, n_windows=3, seed=6)
    pre = TLPPretrainer("EEGNetv4", **{name: value}, **FAST)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=pre, random_state=0, **FAST)
    with pytest.raises(ValueError, match=f"The pretrainer has {name}=.*takes the classifier's"):
        _fit(clf, X, y)
    # The same value on both is fine.
    _fit(clone(clf).set_params(**{name: value}), X, y)


def test_a_fitted_pretrainer_with_another_history_raises():
    X, y = planted_trials(n_trials=20, n_windows=3, seed=6)
    pre = _fit(TLPPretrainer("EEGNetv4", n_history=2, random_state=0, **FAST), X, y)
    with pytest.raises(ValueError, match="fitted with n_history=2"):
        _fit(EEGVIDClassifier("EEGNetv4", pretrain=pre, **FAST), X, y)

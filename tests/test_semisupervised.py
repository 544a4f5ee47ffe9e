"""Stage 1 on partially labelled trials (``-1`` / ``None`` = unlabelled)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch
from _data import planted_trials
from sklearn.model_selection import GridSearchCV, KFold

from skeegvid import EEGVIDClassifier, TLPPretrainer
from skeegvid.labels import UNLABELED, encode_partial_labels, unlabeled_mask
from skeegvid.nn.objectives import Stage1Criterion
from skeegvid.preprocessing import ChannelStandardizer

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, random_state=0)


def _quiet_fit(est, X, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return est.fit(X, y)


def _state(module):
    return {k: v.clone() for k, v in module.state_dict().items()}


def _assert_same_state(a, b):
    assert a.keys() == b.keys()
    for name in a:
        torch.testing.assert_close(a[name], b[name], rtol=0, atol=0, msg=name)


# -- the marker ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "y, expected",
    [
        (np.array([0, -1, 1, -1]), [False, True, False, True]),
        (np.array([0.0, -1.0, 1.0, 1.0]), [False, True, False, False]),
        (np.array(["a", None, "b", -1], dtype=object), [False, True, False, True]),
        (np.array(["a", "-1", "b", "b"]), [False, False, False, False]),  # strings: no marker
    ],
)
def test_unlabeled_mask(y, expected):
    assert unlabeled_mask(y).tolist() == expected


def test_encoding_never_keeps_the_marker_and_restores_the_dtype():
    classes, y_enc = encode_partial_labels(np.array([3, None, 5, 3], dtype=object), 4)
    assert classes.tolist() == [3, 5] and classes.dtype.kind == "i"
    assert y_enc.tolist() == [0, UNLABELED, 1, 0]
    classes, y_enc = encode_partial_labels(np.array(["r", None, "l"], dtype=object), 3)
    assert classes.tolist() == ["l", "r"] and y_enc.tolist() == [1, -1, 0]
    classes, _ = encode_partial_labels(np.array([-1, 1, None], dtype=object), 3)
    assert classes.tolist() == [1]  # -1 in an object array is the marker too ...
    classes, _ = encode_partial_labels(np.array(["-1", "1"]), 2)
    assert classes.tolist() == ["-1", "1"]  # ... but a string "-1" is a label
    with pytest.raises(ValueError, match="among its labelled trials"):
        encode_partial_labels(np.array([0, -1, 0]), 3, min_classes=2)


# -- the criterion -----------------------------------------------------------------------
def test_unlabelled_contexts_feed_only_the_latent_terms():
    torch.manual_seed(0)
    out = {
        "s_hat": torch.randn(6, 8),
        "s_target": torch.randn(6, 8),
        "aux_logits": torch.randn(6, 3, requires_grad=True),
    }
    y = torch.tensor([0, -1, 2, -1, 1, 1])
    crit = Stage1Criterion(lambda_cls=0.5)
    terms = crit(out, y)
    labeled = y >= 0
    ce = torch.nn.functional.cross_entropy(out["aux_logits"][labeled], y[labeled])
    torch.testing.assert_close(terms["cls"], ce.detach())
    terms["loss"].backward()
    grad = out["aux_logits"].grad
    assert torch.all(grad[~labeled] == 0) and torch.all(grad[labeled].abs().sum(1) > 0)
    none = crit(dict(out, aux_logits=out["aux_logits"].detach()), torch.full((6,), -1))
    assert "cls" not in none  # a batch without labels has no guidance term
    latent_only = Stage1Criterion(lambda_cls=0.0)(out, y)["loss"]
    torch.testing.assert_close(none["loss"], latent_only)


# -- TLPPretrainer -------------------------------------------------------------------------
def test_pretrainer_uses_unlabelled_trials_for_training_only():
    X, y = planted_trials(n_trials=40, n_windows=3, seed=0)
    y_part = y.copy()
    y_part[::2] = UNLABELED
    unlabeled = np.flatnonzero(y_part == UNLABELED)
    pre = _quiet_fit(TLPPretrainer("EEGNetv4", max_epochs=2, **FAST), X, y_part)
    assert pre.classes_.tolist() == [0, 1]
    assert set(unlabeled) <= set(pre.train_events_.tolist())  # every unlabelled trial trains
    assert not set(unlabeled) & set(pre.val_events_.tolist())  # none validates
    assert "train_cls" in pre.history_[-1] and "valid_cls" in pre.history_[-1]

    # the labelled events are split exactly as without the unlabelled ones
    labeled = np.flatnonzero(y_part != UNLABELED)
    alone = _quiet_fit(TLPPretrainer("EEGNetv4", max_epochs=1, **FAST), X[labeled], y[labeled])
    assert labeled[alone.val_events_].tolist() == pre.val_events_.tolist()

    # the unlabelled trials are really used: dropping them changes the weights
    assert not np.allclose(pre.transform(X[:4]), alone.transform(X[:4]))


def test_unlabelled_trials_never_set_the_input_scaling():
    X, y = planted_trials(n_trials=30, n_windows=2, seed=1)
    X = X * 20.0  # microvolt-like
    y_part = y.copy()
    y_part[20:] = UNLABELED
    X_loud = X.copy()
    X_loud[20:] = X_loud[20:] * 1000.0 + 500.0  # e.g. another session, other units
    a = _quiet_fit(TLPPretrainer("EEGNetv4", scaling="channel", max_epochs=1, **FAST), X, y_part)
    b = _quiet_fit(
        TLPPretrainer("EEGNetv4", scaling="channel", max_epochs=1, **FAST), X_loud, y_part
    )
    np.testing.assert_array_equal(a.input_center_, b.input_center_)
    np.testing.assert_array_equal(a.input_scale_, b.input_scale_)
    # ChannelStandardizer in a Pipeline reads the markers too
    std = ChannelStandardizer().fit(X_loud, y_part)
    ref = ChannelStandardizer().fit(X_loud[:20])
    np.testing.assert_array_equal(std.mean_, ref.mean_)
    assert not np.allclose(ChannelStandardizer().fit(X_loud).mean_, ref.mean_)  # the guard


def test_no_label_at_all_needs_lambda_cls_zero():
    X, y = planted_trials(n_trials=12, n_windows=2, seed=2)
    with pytest.raises(ValueError, match="no trial is labelled"):
        TLPPretrainer("EEGNetv4", max_epochs=1, **FAST).fit(X, np.full(12, -1))
    with pytest.raises(ValueError, match="no trial is labelled"):
        TLPPretrainer("EEGNetv4", max_epochs=1, **FAST).fit(X, [None] * 12)
    pre = _quiet_fit(
        TLPPretrainer("EEGNetv4", lambda_cls=0, max_epochs=1, **FAST), X, np.full(12, -1)
    )
    ref = _quiet_fit(TLPPretrainer("EEGNetv4", lambda_cls=0, max_epochs=1, **FAST), X, None)
    assert pre.classes_.size == 0
    _assert_same_state(_state(pre.module_), _state(ref.module_))  # same as y=None


# -- EEGVIDClassifier ------------------------------------------------------------------------
def test_classifier_stage2_sees_only_labelled_trials():
    X, y = planted_trials(n_trials=40, n_windows=3, seed=3)
    y_part = y.astype(object)
    y_part[1::3] = None
    unlabeled = np.flatnonzero(unlabeled_mask(y_part))
    clf = _quiet_fit(EEGVIDClassifier("EEGNetv4", max_epochs=2, **FAST), X, y_part)
    assert clf.classes_.tolist() == [0, 1] and clf.classes_.dtype.kind == "i"
    assert set(unlabeled) <= set(clf.pretrainer_.train_events_.tolist())
    assert not set(unlabeled) & set(clf.train_events_.tolist())
    assert not set(unlabeled) & set(clf.val_events_.tolist())
    assert clf.val_events_.tolist() == clf.pretrainer_.val_events_.tolist()  # one split
    assert set(clf.predict(X).tolist()) <= {0, 1}
    # score leaves the unlabelled trials out
    y_scored = y.copy()
    y_scored[::2] = UNLABELED
    keep = y_scored != UNLABELED
    expected = np.mean(clf.predict(X)[keep] == y[keep])
    assert clf.score(X, y_scored) == pytest.approx(expected)
    with pytest.raises(ValueError, match="nothing to score"):
        clf.score(X, np.full(len(y), UNLABELED))


def test_hidden_labels_never_change_the_fit():
    """The labels behind the marker cannot leak: any relabelling is bit-identical."""
    X, y = planted_trials(n_trials=32, n_windows=3, seed=4)
    hidden = np.arange(32) % 4 == 0
    y_a, y_b = y.astype(object), y.astype(object)
    y_a[hidden] = None
    y_b[hidden] = UNLABELED  # another marker, same meaning
    a = _quiet_fit(EEGVIDClassifier("EEGNetv4", max_epochs=1, **FAST), X, y_a)
    b = _quiet_fit(EEGVIDClassifier("EEGNetv4", max_epochs=1, **FAST), X, y_b)
    _assert_same_state(_state(a.module_), _state(b.module_))
    _assert_same_state(_state(a.pretrainer_.module_), _state(b.pretrainer_.module_))
    full = _quiet_fit(EEGVIDClassifier("EEGNetv4", max_epochs=1, **FAST), X, y)
    assert not np.array_equal(a.predict_proba(X), full.predict_proba(X))  # the guard can fail


def test_fully_labelled_fit_is_unchanged_by_the_label_type():
    X, y = planted_trials(n_trials=24, n_windows=2, seed=5)
    a = _quiet_fit(EEGVIDClassifier("EEGNetv4", max_epochs=1, **FAST), X, y)
    b = _quiet_fit(EEGVIDClassifier("EEGNetv4", max_epochs=1, **FAST), X, y.astype(object))
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))


def test_without_stage1_the_unlabelled_trials_are_unused_and_said_so():
    X, y = planted_trials(n_trials=24, n_windows=2, seed=6)
    y_part = y.copy()
    y_part[:6] = UNLABELED
    with pytest.warns(UserWarning, match="6 unlabelled trial"):
        a = EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=1, **FAST).fit(X, y_part)
    b = _quiet_fit(EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=1, **FAST), X[6:], y[6:])
    assert not set(range(6)) & set(a.train_events_.tolist())
    # plain = the labelled part alone: the same split (mapped) and the same scaling
    assert (b.val_events_ + 6).tolist() == a.val_events_.tolist()
    np.testing.assert_array_equal(a.input_scale_, b.input_scale_)


def test_semi_supervised_learns_a_planted_signal_in_real_units():
    X, y = planted_trials(n_trials=96, n_windows=4, strength=1.5, seed=7)
    X = (X * 20e-6).astype(np.float64)  # Volts, as MNE gives them
    X_test, y_test = planted_trials(n_trials=48, n_windows=4, strength=1.5, seed=8)
    y_part = y.copy()
    y_part[np.arange(96) % 2 == 1] = UNLABELED
    clf = _quiet_fit(
        EEGVIDClassifier(
            "EEGNetv4", max_epochs=15, patience=15, lr=3e-3, **dict(FAST, random_state=1)
        ),
        X,
        y_part,
    )
    assert clf.score(X_test * 20e-6, y_test) >= 0.8


def test_grid_search_over_lambda_cls_with_partial_labels():
    X, y = planted_trials(n_trials=24, n_windows=2, seed=9)
    y_part = y.copy()
    y_part[::3] = UNLABELED
    clf = EEGVIDClassifier(
        "EEGNetv4", pretrain=TLPPretrainer("EEGNetv4", max_epochs=1, **FAST), max_epochs=1, **FAST
    )
    search = _quiet_fit(
        GridSearchCV(clf, {"pretrain__lambda_cls": [0.0, 0.1]}, cv=KFold(2)), X, y_part
    )
    assert np.all(np.isfinite(search.cv_results_["mean_test_score"]))
    assert search.best_estimator_.classes_.tolist() == [0, 1]


def test_linear_probe_pipeline_with_partial_labels():
    """Stage 1 on every trial, then scikit-learn's own semi-supervised head."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.semi_supervised import SelfTrainingClassifier

    X, y = planted_trials(n_trials=32, n_windows=3, seed=10)
    y_part = y.copy()
    y_part[::2] = UNLABELED
    pipe = make_pipeline(
        TLPPretrainer("EEGNetv4", max_epochs=1, **FAST),
        SelfTrainingClassifier(LogisticRegression(max_iter=500)),
    )
    _quiet_fit(pipe, X, y_part)
    assert pipe[0].classes_.tolist() == [0, 1]
    assert pipe.classes_.tolist() == [0, 1]
    assert set(pipe.predict(X).tolist()) <= {0, 1}

"""Classical anchors: window-level decisions of :class:`WindowedClassifier`."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import log_softmax
from sklearn.exceptions import NotFittedError
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from skeegvid.decisions import WindowDecisionMixin
from skeegvid.evaluation.baselines import WindowedClassifier, make_csp_lda, make_ts_lr


def _trials(n_classes=3, n=36, n_times=96, seed=0):
    rng = np.random.default_rng(seed)
    y = np.arange(n) % n_classes
    X = rng.standard_normal((n, 3, n_times))
    X[np.arange(n), y] += 0.8  # the class raises one channel
    return X, y


def _windowed(window_size=32):
    flat = FunctionTransformer(lambda A: np.asarray(A).reshape(len(A), -1))
    return WindowedClassifier(make_pipeline(flat, LogisticRegression()), window_size=window_size)


def test_windowed_classifier_decides_trials_from_window_log_probabilities():
    X, y = _trials()
    clf = _windowed()
    with pytest.raises(NotFittedError):
        clf.predict(X)
    clf.fit(X, y)
    assert isinstance(clf, WindowDecisionMixin) and clf.decision == "trial"
    # The rule: a trial's score is the mean of its windows' log-probabilities.
    bank = X.reshape(len(X), 3, 3, 32).transpose(0, 2, 1, 3).reshape(-1, 3, 32)
    logp = np.log(np.clip(clf.estimator_.predict_proba(bank), 1e-12, None))
    mean = logp.reshape(len(X), 3, -1).mean(axis=1)
    np.testing.assert_allclose(clf.decision_function(X), mean, atol=1e-9)
    np.testing.assert_allclose(np.log(clf.predict_proba(X)), log_softmax(mean, axis=1))
    np.testing.assert_array_equal(clf.predict(X), clf.classes_[mean.argmax(1)])
    np.testing.assert_allclose(clf.predict_proba(X).sum(1), 1.0)
    index = clf.window_trial_index(X)
    np.testing.assert_array_equal(index, np.repeat(np.arange(len(X)), 3))
    np.testing.assert_array_equal(clf.predict_windows(X), clf.classes_[logp.argmax(1)])
    # One model run gives the same three arrays.
    trial, window, window_trial = clf.predict_with_windows(X)
    np.testing.assert_array_equal(trial, clf.predict(X))
    np.testing.assert_array_equal(window, clf.predict_windows(X))
    np.testing.assert_array_equal(window_trial, index)
    assert clf.score_windows(X, y) == pytest.approx(np.mean(window == y[index]))
    assert clf.score(X, y) == pytest.approx(np.mean(trial == y))


@pytest.mark.parametrize("make", [make_ts_lr, make_csp_lda])
def test_anchor_pipelines_per_trial_and_per_window(make):
    X, y = _trials(n_classes=2, n=32, n_times=128)
    trial_level = make(64.0)
    window_level = make(64.0, window_size=64)
    assert list(trial_level.named_steps) == ["preprocessing", "classifier"]
    assert isinstance(window_level[-1], WindowedClassifier)
    for pipe in (trial_level, window_level):
        pipe.fit(X, y)
        assert pipe.predict(X).shape == (len(X),)
        assert pipe.predict_proba(X).shape == (len(X), 2)
    # Binary: one score per trial, positive for classes_[1] (scikit-learn's convention).
    assert window_level.decision_function(X).shape == (len(X),)
    assert len(window_level[-1].predict_windows(window_level[:-1].transform(X))) == 2 * len(X)

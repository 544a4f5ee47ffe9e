"""benchmarks/eegvid_trial_context_2b.py: the history and independent contexts of one model."""

import numpy as np
import pytest
from _data import planted_trials

from skeegvid import EEGVIDClassifier

from .conftest import load_benchmark


@pytest.fixture(scope="module")
def fitted():
    X, y = planted_trials(n_trials=32, n_windows=4, window=64, seed=1)
    clf = EEGVIDClassifier(pretrain=False, max_epochs=1, patience=1, sfreq=64.0,
                           random_state=0, verbose=0).fit(X, y)  # fmt: skip
    return clf, X, y


def test_history_context_is_the_models_own_decision(fitted):
    clf, X, y = fitted
    rules = load_benchmark("eegvid_trial_context_2b").context_rules(clf, X, y)
    assert rules["history_trial"] == pytest.approx(np.mean(clf.predict(X) == y))
    _, window_pred, window_trial = clf.predict_with_windows(X)
    assert rules["history_window"] == pytest.approx(np.mean(window_pred == y[window_trial]))


def test_independent_windows_see_no_history(fitted):
    clf, X, _ = fitted
    script = load_benchmark("eegvid_trial_context_2b")
    logp, counts = script.context_log_proba(clf, X)
    first = np.cumsum(counts) - counts  # a trial's first window has no history anyway
    np.testing.assert_allclose(logp["independent"][first], logp["history"][first], atol=1e-5)
    later = np.setdiff1d(np.arange(counts.sum()), first)
    assert not np.allclose(logp["independent"][later], logp["history"][later], atol=1e-5)
    # a window decoded alone does not depend on the window before it
    X_swapped = X.copy()
    X_swapped[:, :, :64] = X[::-1, :, :64]
    swapped, _ = script.context_log_proba(clf, X_swapped)
    second = first + 1
    np.testing.assert_allclose(swapped["independent"][second], logp["independent"][second],
                               atol=1e-5)  # fmt: skip
    np.testing.assert_allclose(logp["both"], 0.5 * (logp["history"] + logp["independent"]))

"""skeegvid.make_pipeline routes the per-window methods through the transformers."""

from __future__ import annotations

import numpy as np
import pytest
from _data import planted_trials
from sklearn.base import clone
from sklearn.linear_model import LogisticRegression

from skeegvid import EEGVIDClassifier, TLPPretrainer, WindowPipeline, make_pipeline
from skeegvid.preprocessing import ChannelStandardizer

WIN = 64
FAST = dict(window_size=WIN, latent_dim=16, batch_size=32, verbose=0, max_epochs=1, random_state=0)


@pytest.fixture(scope="module")
def fitted():
    X, y = planted_trials(n_trials=24, n_windows=3, window=WIN, seed=0)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST)
    pipe = make_pipeline(ChannelStandardizer(), clf)
    return pipe.fit(X, y), X * 3.0 + 1.0, y


def test_window_methods_apply_the_transformers(fitted):
    pipe, X, y = fitted
    Xt = pipe[:-1].transform(X)
    final = pipe[-1]
    np.testing.assert_array_equal(pipe.predict_proba_windows(X), final.predict_proba_windows(Xt))
    np.testing.assert_array_equal(pipe.predict_windows(X), final.predict_windows(Xt))
    np.testing.assert_array_equal(pipe.window_trial_index(X), final.window_trial_index(Xt))
    assert pipe.score_windows(X, y) == final.score_windows(Xt, y)
    assert pipe.top_k_score(X, y, k=1, level="trial") == final.score(Xt, y)
    trial, windows, index = pipe.predict_with_windows(X)
    np.testing.assert_array_equal(trial, pipe.predict(X))
    np.testing.assert_array_equal(windows, pipe.predict_windows(X))
    np.testing.assert_array_equal(index, np.repeat(np.arange(len(X)), 3))


def test_it_is_a_scikit_learn_pipeline(fitted):
    pipe, _, _ = fitted
    assert isinstance(pipe, WindowPipeline)
    assert [name for name, _ in pipe.steps] == ["channelstandardizer", "eegvidclassifier"]
    assert isinstance(clone(pipe), WindowPipeline)
    assert "eegvidclassifier__lr" in pipe.get_params()


def test_methods_exist_only_when_the_final_step_has_them():
    pipe = make_pipeline(TLPPretrainer("EEGNetv4", **FAST), LogisticRegression())
    assert not hasattr(pipe, "predict_windows")
    probe = make_pipeline(ChannelStandardizer(), TLPPretrainer("EEGNetv4", **FAST))
    assert hasattr(probe, "transform_windows")
    assert not hasattr(probe, "score_windows")

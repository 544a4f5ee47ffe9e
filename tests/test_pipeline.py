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


def test_a_plain_pipeline_is_routed_with_the_same_fitted_steps(fitted):
    from sklearn.pipeline import Pipeline

    from skeegvid.evaluation.fitting import _predict
    from skeegvid.pipeline import as_window_pipeline

    pipe, X, _ = fitted
    plain = Pipeline(pipe.steps)
    assert not hasattr(plain, "predict_windows")
    routed = as_window_pipeline(plain)
    assert isinstance(routed, WindowPipeline) and routed[-1] is pipe[-1]
    np.testing.assert_array_equal(routed.predict_windows(X), pipe.predict_windows(X))
    nested = as_window_pipeline(Pipeline([("outer", ChannelStandardizer()), ("inner", plain)]))
    assert hasattr(nested, "predict_windows")
    assert as_window_pipeline(pipe[-1]) is pipe[-1]  # not a Pipeline: as is
    trial, windows, index = _predict(plain, X)  # the protocols' prediction, one routing
    np.testing.assert_array_equal(windows, pipe.predict_windows(X))
    np.testing.assert_array_equal(index, pipe.window_trial_index(X))


def test_the_benchmark_estimators_are_window_pipelines():
    from skeegvid.evaluation.grid import make_estimator

    est = make_estimator("eegnet", pretrain=True, seed=0, sfreq=64.0)
    assert isinstance(est, WindowPipeline) and hasattr(est, "predict_with_windows")
    anchor = make_estimator("tsrl-win", pretrain=False, seed=0, sfreq=64.0)
    assert isinstance(anchor, WindowPipeline) and hasattr(anchor, "predict_windows")

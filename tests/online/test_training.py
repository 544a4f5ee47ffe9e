"""Train as deployed (issue 35): make_preprocessing(causal=True) is the decoder's own chain."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _data import planted_trials
from sklearn.base import clone

from skeegvid._runtime import TorchThreads
from skeegvid.online import OnlineDecoder, OnlineWarning

from .conftest import SFREQ, WINDOW


@pytest.fixture(scope="module")
def causal_model():
    from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing

    X, y = planted_trials(24, 3, 2, WINDOW, seed=1)
    X = X.astype(np.float64) * 20.0
    clf = EEGVIDClassifier("EEGNetv4", sfreq=SFREQ, max_epochs=1, verbose=0, random_state=0)
    pipe = make_pipeline(make_preprocessing(SFREQ, h_freq=25.0, causal=True), clf)
    with warnings.catch_warnings(), TorchThreads(1):
        warnings.simplefilter("ignore")
        pipe.fit(X, y)
    return pipe, X, y


def test_the_causal_pipeline_is_the_decoders_chain(causal_model):
    pipe, X, y = causal_model
    assert [name for name, _ in pipe[0].steps] == [
        "repair",
        "clip",
        "bandpass",
        "smooth",
        "standardize",
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error", OnlineWarning)  # no zero-phase warning
        decoder = OnlineDecoder(pipe, sfreq=SFREQ, align="markers", trial_windows=2)
    trial = X[3]
    np.testing.assert_allclose(
        decoder.preprocessor.transform(trial), pipe[:-1].transform(trial[None])[0], atol=1e-12
    )
    # a trial streamed from its first sample is decided as the model decides it offline
    decoder.reset()
    decoder.add_marker(str(y[3]), 0.0)
    out = []
    for pos in range(0, trial.shape[1], 9):
        out += decoder.push(trial[:, pos : pos + 9])
    out += decoder.flush()
    online = np.array([d.proba for d in out if d.kind == "window"])
    logits = pipe[-1].decision_function_windows(pipe[:-1].transform(trial[None]))
    offline = np.exp(logits - logits.max(axis=1, keepdims=True))
    offline /= offline.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(online, offline, atol=1e-5)


def test_the_causal_step_follows_scikit_learn_conventions(causal_model):
    from skeegvid import make_preprocessing

    pre = make_preprocessing(SFREQ, h_freq=25.0, causal=True, clip_z=4.0)
    copy = clone(pre)
    assert copy.get_params()["bandpass__clip_z"] == 4.0
    X = causal_model[1][:4].copy()
    X[0, 1, 10:20] = np.nan  # repaired as online: held, not interpolated
    out = copy.fit_transform(X)
    assert out.shape == X.shape and np.isfinite(out).all()


def test_a_zero_phase_model_gets_a_warning(eegnet_zero_phase, eegnet):
    with pytest.warns(OnlineWarning, match="zero-phase .* causal=True"):
        OnlineDecoder(eegnet_zero_phase[0], sfreq=SFREQ)
    with warnings.catch_warnings():
        warnings.simplefilter("error", OnlineWarning)  # the shared fixtures: trained as deployed
        OnlineDecoder(eegnet[0], sfreq=SFREQ)

"""One contract over every public estimator of skeegvid.

scikit-learn's ``check_estimator`` is built for 2-D data, so this is the
3-D equivalent the field notes recommend: ``clone``, ``get_params``, fit
returns self, fitted attributes only after fit, ``NotFittedError`` before,
pickling and ``save``/``load`` with identical outputs.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from _data import planted_trials
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from skeegvid import CandidateSelector, EEGVIDClassifier, TLPPretrainer, make_preprocessing
from skeegvid.evaluation.baselines import make_ts_lr
from skeegvid.persistence import load, save
from skeegvid.preprocessing import (
    BandPassFilter,
    ChannelStandardizer,
    NonFiniteRepair,
    RobustClipper,
    Smoother,
)

WIN = 64
FAST = dict(window_size=WIN, latent_dim=16, batch_size=32, verbose=0, max_epochs=1, random_state=0)
SMALL_EEGVID = dict(emb_dim=16, n_layers=1, n_heads=2)


def _estimators():
    yield "TLPPretrainer", TLPPretrainer("EEGNetv4", **FAST), "transform"
    yield "EEGVIDClassifier-eegnet", EEGVIDClassifier("EEGNetv4", **FAST), "predict_proba"
    yield (
        "EEGVIDClassifier-eegvid",
        EEGVIDClassifier("eegvid", pretrain=False, module_kwargs=SMALL_EEGVID, **FAST),
        "predict_proba",
    )
    yield (
        "CandidateSelector",
        CandidateSelector(
            decoder=EEGVIDClassifier("EEGNetv4", pretrain=False, grid_shape=(1, 2), **FAST),
            grid_shape=(1, 2),
        ),
        "cell_scores",
    )
    yield "NonFiniteRepair", NonFiniteRepair(), "transform"
    yield "RobustClipper", RobustClipper(), "transform"
    yield "BandPassFilter", BandPassFilter(sfreq=64.0, l_freq=1.0, h_freq=20.0), "transform"
    yield "Smoother", Smoother(), "transform"
    yield "ChannelStandardizer", ChannelStandardizer(), "transform"
    yield "make_preprocessing", make_preprocessing(64.0, h_freq=20.0), "transform"
    yield "TS+LR (windows)", make_ts_lr(64.0, window_size=WIN), "predict_proba"


CASES = [pytest.param(est, method, id=name) for name, est, method in _estimators()]


@pytest.fixture(scope="module")
def data():
    return planted_trials(n_trials=24, n_windows=3, window=WIN, seed=0)


def _fitted_attributes(est) -> set[str]:
    return {
        k for k in vars(est) if k.endswith("_") and not k.startswith("_") and not k.endswith("__")
    }


def _uses_untrusted_classes(est) -> bool:
    return any(
        type(v).__module__.startswith("pyriemann") for v in est.get_params(deep=True).values()
    )


def _fit(est, X, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return est.fit(X, y)


@pytest.mark.parametrize(("est", "method"), CASES)
def test_contract(est, method, data, tmp_path):
    X, y = data
    # __init__ stores parameters only; clone and get_params(deep=True) work unfitted.
    params = est.get_params(deep=True)
    assert clone(est).get_params(deep=False).keys() == est.get_params(deep=False).keys()
    assert not _fitted_attributes(est)
    est = clone(est)
    with pytest.raises(NotFittedError):
        getattr(est, method)(X)

    fitted = _fit(est, X, y)
    assert fitted is est
    assert est.get_params(deep=True).keys() == params.keys()
    out = np.asarray(getattr(est, method)(X))
    assert np.all(np.isfinite(out))

    # A clone of a fitted estimator is unfitted.
    with pytest.raises(NotFittedError):
        getattr(clone(est), method)(X)

    # Pickle and the safe format give the same outputs.
    again = pickle.loads(pickle.dumps(est))
    np.testing.assert_array_equal(np.asarray(getattr(again, method)(X)), out)
    if _uses_untrusted_classes(est):
        # pyRiemann's classes are outside the safe format: save refuses, clearly.
        with pytest.raises(TypeError, match="cannot be saved in the safe format"):
            save(est, tmp_path / "saved")
        return
    save(est, tmp_path / "saved")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loaded = load(tmp_path / "saved")
    np.testing.assert_array_equal(np.asarray(getattr(loaded, method)(X)), out)

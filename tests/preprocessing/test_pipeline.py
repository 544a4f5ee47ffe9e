"""Tests of :func:`skeegvid.preprocessing.make_preprocessing` (SPEC §3)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from sklearn.base import clone

from skeegvid.preprocessing import BandPassFilter, NonFiniteWarning, make_preprocessing

from ._signals import SFREQ, make_epochs, sine


def test_pipeline_on_epochs_reads_sfreq(rng):
    X = 1e-5 * rng.standard_normal((4, 2, 500))
    X[0, 1, 10] = np.nan
    with pytest.warns(NonFiniteWarning):
        from_epochs = make_preprocessing().fit_transform(make_epochs(X))
    with pytest.warns(NonFiniteWarning):
        from_array = make_preprocessing(SFREQ).fit_transform(X)
    assert isinstance(from_epochs, np.ndarray)
    np.testing.assert_allclose(from_epochs, from_array)
    with pytest.raises(ValueError, match="pass sfreq"):
        make_preprocessing().fit(np.nan_to_num(X))


def test_pipeline_clone_pickle_3d_and_ragged(rng):
    pipe = make_preprocessing(SFREQ)
    assert [name for name, _ in pipe.steps] == [
        "repair",
        "clip",
        "bandpass",
        "smooth",
        "standardize",
    ]
    X = 1e-5 * rng.standard_normal((4, 3, 750)) + 1e-5 * sine(10.0, 750)
    X_test = 1e-5 * rng.standard_normal((2, 3, 750))
    pipe = clone(pipe).fit(X)
    Z = pipe.transform(X)
    assert Z.shape == X.shape and Z.dtype == np.float64
    np.testing.assert_allclose(Z.mean(axis=(0, 2)), 0.0, atol=1e-8)
    np.testing.assert_allclose(Z.std(axis=(0, 2)), 1.0, rtol=1e-8)
    restored = pickle.loads(pickle.dumps(pipe))
    np.testing.assert_array_equal(restored.transform(X_test), pipe.transform(X_test))
    assert clone(pipe).get_params()["bandpass__sfreq"] == SFREQ

    ragged = [1e-5 * rng.standard_normal((3, n)) for n in (750, 1000, 1500)]
    out = make_preprocessing(SFREQ).fit_transform(ragged)
    assert isinstance(out, list) and [o.shape[1] for o in out] == [750, 1000, 1500]
    assert all(np.all(np.isfinite(o)) for o in out)


def test_pipeline_switches_steps_off(rng):
    pipe = make_preprocessing(SFREQ, clip_z=None, smoothing=None, standardize=False)
    assert [name for name, _ in pipe.steps][1:] == ["clip", "bandpass", "smooth", "standardize"]
    X = rng.standard_normal((2, 2, 500))
    np.testing.assert_allclose(
        pipe.fit_transform(X), BandPassFilter(SFREQ).fit_transform(X), rtol=1e-12
    )

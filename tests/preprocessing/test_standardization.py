"""Tests of :mod:`skeegvid.preprocessing.standardization` (training statistics only)."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.preprocessing import ChannelStandardizer


def test_standardizer_uses_training_statistics(rng):
    scales = np.array([1e-5, 3.0, 0.2])[None, :, None]
    X_train = 7.0 + scales * rng.standard_normal((5, 3, 200))
    X_test = -2.0 + 10 * rng.standard_normal((4, 3, 150))
    std = ChannelStandardizer().fit(X_train)
    mean, scale = std.mean_.copy(), std.scale_.copy()
    assert mean.shape == scale.shape == (3,) and std.n_chans_ == 3
    Z_test = std.transform(X_test)
    std.transform(X_test * 5.0)
    np.testing.assert_array_equal(std.mean_, mean)
    np.testing.assert_array_equal(std.scale_, scale)
    np.testing.assert_allclose(Z_test, (X_test - mean[:, None]) / scale[:, None])
    Z_train = std.transform(X_train)
    np.testing.assert_allclose(Z_train.mean(axis=(0, 2)), 0.0, atol=1e-10)
    np.testing.assert_allclose(Z_train.std(axis=(0, 2)), 1.0, rtol=1e-10)


def test_standardizer_ragged_matches_concatenation(rng):
    trials = [rng.standard_normal((2, n)) * [[1.0], [4.0]] for n in (30, 70, 55)]
    std = ChannelStandardizer().fit(trials)
    cat = np.concatenate(trials, axis=1)
    np.testing.assert_allclose(std.mean_, cat.mean(axis=1))
    np.testing.assert_allclose(std.scale_, cat.std(axis=1))


def test_standardizer_refuses_a_scale_that_overflows(rng):
    """A finite 1e300 squares to inf: scale_ would be inf and zero the channel forever."""
    X = rng.standard_normal((5, 3, 40))
    X[3, 2, 10] = 1e300
    with pytest.raises(ValueError, match=r"scale of channel 2 is not finite.*1e\+300 \(trial 3\)"):
        ChannelStandardizer().fit(X)
    X[3, 2, 10] = 1e150  # its square is finite: fits, with a finite scale
    assert np.isfinite(ChannelStandardizer().fit(X).scale_).all()


def test_standardizer_leaves_bad_channels_of_epochs_out(rng):
    mne = pytest.importorskip("mne")
    X = rng.standard_normal((4, 3, 50))
    info = mne.create_info(["C3", "Cz", "C4"], 100.0, ch_types="eeg")
    info["bads"] = ["C4"]
    ep = mne.EpochsArray(X, info, verbose=False)
    std = ChannelStandardizer().fit(ep)
    np.testing.assert_allclose(std.mean_, X[:, :2].mean(axis=(0, 2)))
    assert std.n_chans_ == 2 and std.transform(ep).shape == (4, 2, 50)

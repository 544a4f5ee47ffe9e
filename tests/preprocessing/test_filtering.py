"""Tests of :mod:`skeegvid.preprocessing.filtering`: band-pass and smoothing (SPEC §3)."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.preprocessing import BandPassFilter, ShortTrialWarning, Smoother

from ._signals import SFREQ, centre, rms, sine


def test_bandpass_attenuates_60hz_by_20db():
    X = sine(60.0)[None, None, :]
    Y = BandPassFilter(SFREQ).fit_transform(X)
    att_db = 20 * np.log10(rms(centre(X)) / rms(centre(Y)))
    assert att_db >= 20.0, f"60 Hz attenuated by only {att_db:.1f} dB (need >= 20 dB)"


def test_bandpass_keeps_10hz_within_1db():
    X = sine(10.0)[None, None, :]
    Y = BandPassFilter(SFREQ).fit_transform(X)
    gain_db = 20 * np.log10(rms(centre(Y)) / rms(centre(X)))
    assert abs(gain_db) <= 1.0, f"10 Hz gain is {gain_db:.2f} dB (need within 1 dB)"


def test_bandpass_removes_dc():
    X = (5.0 + sine(10.0))[None, None, :]
    Y = BandPassFilter(SFREQ).fit_transform(X)
    mean = float(centre(Y).mean())
    assert abs(mean) < 0.02, f"filtered mean {mean:.4f} (input DC 5.0)"


def test_bandpass_is_zero_phase():
    n, c = 2001, 1000
    t = np.arange(n)
    pulse = np.exp(-0.5 * ((t - c) / 4.0) ** 2)  # symmetric, centred at sample 1000
    Y = BandPassFilter(SFREQ).fit_transform(pulse[None, None, :])[0, 0]
    assert int(np.argmax(Y)) == c
    # Symmetric around the pulse (away from the edges, whose transients differ).
    near = Y[c - 100 : c + 101]
    asym = np.abs(near - near[::-1]).max() / np.abs(Y).max()
    assert asym < 1e-4, f"filtered pulse asymmetric by {asym:.2e} of its peak"


def test_bandpass_needs_sfreq_and_checks_nyquist():
    X = np.random.default_rng(0).standard_normal((2, 3, 500))
    with pytest.raises(ValueError, match="sfreq"):
        BandPassFilter().fit(X)
    with pytest.raises(ValueError, match="Nyquist"):
        BandPassFilter(sfreq=80.0, h_freq=45.0).fit(X)
    with pytest.raises(ValueError, match="below h_freq"):
        BandPassFilter(SFREQ, l_freq=30.0, h_freq=20.0).fit(X)


def test_bandpass_short_trials():
    bp = BandPassFilter(SFREQ).fit(np.zeros((1, 1, 500)))
    short = np.random.default_rng(0).standard_normal((2, 1, bp.padlen_))
    with pytest.warns(ShortTrialWarning, match="too short"):
        Y = bp.transform(short)
    assert Y.shape == short.shape and np.all(np.isfinite(Y))
    with pytest.raises(ValueError, match="single sample"):
        bp.transform(np.zeros((2, 1, 1)))


def test_smoother_identity_and_zero_phase(rng):
    X = rng.standard_normal((2, 3, 100))
    np.testing.assert_array_equal(Smoother(1).fit_transform(X), X)
    pulse = np.zeros((1, 1, 51))
    pulse[0, 0, 25] = 1.0
    Y = Smoother(5).fit_transform(pulse)[0, 0]
    np.testing.assert_allclose(Y[23:28], 0.2)
    np.testing.assert_allclose(Y, Y[::-1])
    const = np.full((1, 1, 30), 3.0)
    np.testing.assert_allclose(Smoother(7).fit_transform(const), const)  # edges kept
    with pytest.raises(ValueError, match="odd"):
        Smoother(4).fit(X)

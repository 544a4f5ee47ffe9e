"""Tests of skeegvid.preprocessing (SPEC §3): planted signals, exact counts."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from sklearn.base import clone

from skeegvid.preprocessing import (
    BandPassFilter,
    ChannelStandardizer,
    NonFiniteRepair,
    NonFiniteWarning,
    RobustClipper,
    ShortTrialWarning,
    Smoother,
    make_preprocessing,
)

SFREQ = 250.0


def _sine(freq, n_times=1000, sfreq=SFREQ, amp=1.0):
    t = np.arange(n_times) / sfreq
    return amp * np.sin(2 * np.pi * freq * t)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def _centre(x, margin=250):
    # Steady state: leave out one second at each edge (filter transients).
    return x[..., margin:-margin]


def _epochs(X, sfreq=SFREQ):
    mne = pytest.importorskip("mne")
    info = mne.create_info([f"EEG{i}" for i in range(X.shape[1])], sfreq, ch_types="eeg")
    return mne.EpochsArray(X, info, verbose=False)


# ---------------------------------------------------------------------------- band-pass


def test_bandpass_attenuates_60hz_by_20db():
    X = _sine(60.0)[None, None, :]
    Y = BandPassFilter(SFREQ).fit_transform(X)
    att_db = 20 * np.log10(_rms(_centre(X)) / _rms(_centre(Y)))
    assert att_db >= 20.0, f"60 Hz attenuated by only {att_db:.1f} dB (need >= 20 dB)"


def test_bandpass_keeps_10hz_within_1db():
    X = _sine(10.0)[None, None, :]
    Y = BandPassFilter(SFREQ).fit_transform(X)
    gain_db = 20 * np.log10(_rms(_centre(Y)) / _rms(_centre(X)))
    assert abs(gain_db) <= 1.0, f"10 Hz gain is {gain_db:.2f} dB (need within 1 dB)"


def test_bandpass_removes_dc():
    X = (5.0 + _sine(10.0))[None, None, :]
    Y = BandPassFilter(SFREQ).fit_transform(X)
    mean = float(_centre(Y).mean())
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


# ------------------------------------------------------------------------- repair / clip


def test_nonfinite_repair_counts_and_interpolates(rng):
    X = rng.standard_normal((3, 4, 50))
    planted = [(0, 0, 10), (0, 0, 11), (1, 2, 0), (1, 2, 49), (2, 3, 25)]
    values = [np.nan, np.inf, -np.inf, np.nan, np.nan]
    Xn = X.copy()
    for (i, c, t), v in zip(planted, values, strict=True):
        Xn[i, c, t] = v
    k = len(planted)
    rep = NonFiniteRepair().fit(Xn)
    assert rep.n_repaired_ == k
    with pytest.warns(NonFiniteWarning, match=f"repaired {k} non-finite"):
        Y = rep.transform(Xn)
    assert rep.last_n_repaired_ == k
    assert np.all(np.isfinite(Y))
    assert np.isnan(Xn[0, 0, 10])  # input untouched
    # Linear interpolation between neighbours 9 and 12.
    np.testing.assert_allclose(
        Y[0, 0, 10:12], np.interp([10, 11], [9, 12], [X[0, 0, 9], X[0, 0, 12]])
    )
    np.testing.assert_allclose(Y[2, 3, 25], (X[2, 3, 24] + X[2, 3, 26]) / 2)
    # Constant extrapolation at the edges.
    assert Y[1, 2, 0] == X[1, 2, 1] and Y[1, 2, 49] == X[1, 2, 48]
    # Everything else unchanged.
    mask = np.ones(X.shape, bool)
    for i, c, t in planted:
        mask[i, c, t] = False
    np.testing.assert_array_equal(Y[mask], X[mask])


def test_nonfinite_repair_all_nan_channel_and_clean_input(rng):
    X = rng.standard_normal((2, 2, 20))
    X[1, 0] = np.nan
    with pytest.warns(NonFiniteWarning, match="repaired 20 "):
        Y = NonFiniteRepair().fit_transform(X)
    np.testing.assert_array_equal(Y[1, 0], 0.0)
    clean = rng.standard_normal((2, 2, 20))
    rep = NonFiniteRepair().fit(clean)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(rep.transform(clean), clean)
    assert rep.n_repaired_ == 0 and rep.last_n_repaired_ == 0


def test_other_steps_reject_nonfinite(rng):
    X = rng.standard_normal((2, 2, 300))
    X[0, 0, 5] = np.nan
    with pytest.raises(ValueError, match="NonFiniteRepair"):
        BandPassFilter(SFREQ).fit(X)


def test_clipper_bounds_planted_spike(rng):
    X = rng.standard_normal((2, 3, 400))
    X[1, 2, 123] = 1000.0
    Y = RobustClipper(z=5.0).fit_transform(X)
    x = X[1, 2]
    med = np.median(x)
    bound = med + 5.0 * 1.4826 * np.median(np.abs(x - med))
    assert Y[1, 2, 123] == pytest.approx(bound)
    assert Y[1, 2, 123] < 10.0
    # Gaussian samples sit inside 5 robust sigmas: nothing else moves.
    keep = np.ones(X.shape, bool)
    keep[1, 2, 123] = False
    np.testing.assert_array_equal(Y[keep], X[keep])


def test_clipper_is_per_trial():
    # The same trial is clipped the same whatever other trials come with it.
    rng = np.random.default_rng(1)
    a = rng.standard_normal((1, 2, 200))
    a[0, 0, 7] = 50.0
    b = 100.0 * rng.standard_normal((3, 2, 200))
    clip = RobustClipper().fit(a)
    np.testing.assert_array_equal(clip.transform(a)[0], clip.transform(np.concatenate([a, b]))[0])


# --------------------------------------------------------------------------------- smooth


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


# ---------------------------------------------------------------------------- standardise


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


def test_channel_count_mismatch_errors(rng):
    X = rng.standard_normal((3, 4, 300))
    for est in [
        NonFiniteRepair(),
        RobustClipper(),
        BandPassFilter(SFREQ),
        Smoother(),
        ChannelStandardizer(),
    ]:
        est.fit(X)
        with pytest.raises(ValueError, match="4 channels.*transform got 3 channels"):
            est.transform(X[:, :3])


# ------------------------------------------------------------------------ input handling


@pytest.mark.parametrize(
    "bad, exc, match",
    [
        (np.zeros((3, 100)), ValueError, "dimension"),
        (np.zeros((2, 3, 100), dtype=complex), TypeError, "complex"),
        (np.full((2, 3, 10), "a"), TypeError, "non-numeric"),
        ([np.zeros((3, 10)), np.zeros((2, 10))], ValueError, "same channels"),
        ([np.zeros(10)], ValueError, "2-D"),
    ],
)
def test_input_validation(bad, exc, match):
    with pytest.raises(exc, match=match):
        Smoother().fit(bad)


def test_int_and_float16_become_float64():
    X = np.arange(60).reshape(2, 3, 10)
    for Xin in (X, X.astype(np.float16)):
        Y = ChannelStandardizer().fit_transform(Xin)
        assert Y.dtype == np.float64 and Y.shape == X.shape


def test_ragged_list_in_ragged_list_out(rng):
    lengths = [750, 1000, 1500]
    trials = [rng.standard_normal((3, n)) for n in lengths]
    for est in [NonFiniteRepair(), RobustClipper(), BandPassFilter(SFREQ), Smoother()]:
        out = est.fit_transform(trials)
        assert isinstance(out, list)
        assert [o.shape for o in out] == [(3, n) for n in lengths]
    # Each trial of a list is filtered as it would be alone.
    bp = BandPassFilter(SFREQ).fit(trials)
    np.testing.assert_allclose(bp.transform(trials)[1], bp.transform(trials[1][None])[0])


# ----------------------------------------------------------------------------- mne.Epochs


def test_epochs_input(rng):
    X = 1e-5 * rng.standard_normal((3, 2, 500))
    epochs = _epochs(X)
    Y = BandPassFilter().fit_transform(epochs)  # sfreq from info
    assert isinstance(Y, np.ndarray)
    np.testing.assert_allclose(Y, BandPassFilter(SFREQ).fit_transform(X))
    BandPassFilter(SFREQ).fit(epochs)  # agreeing sfreq is fine
    with pytest.raises(ValueError, match="sfreq"):
        BandPassFilter(sfreq=200.0).fit(epochs)
    bp = BandPassFilter(SFREQ).fit(X)
    with pytest.raises(ValueError, match="fitted for 250 Hz"):
        bp.transform(_epochs(X, sfreq=200.0))
    # Units kept: Epochs data are Volts, like MOABB arrays.
    np.testing.assert_array_equal(Smoother(1).fit_transform(epochs), X)


def test_pipeline_on_epochs_reads_sfreq(rng):
    X = 1e-5 * rng.standard_normal((4, 2, 500))
    X[0, 1, 10] = np.nan
    with pytest.warns(NonFiniteWarning):
        from_epochs = make_preprocessing().fit_transform(_epochs(X))
    with pytest.warns(NonFiniteWarning):
        from_array = make_preprocessing(SFREQ).fit_transform(X)
    assert isinstance(from_epochs, np.ndarray)
    np.testing.assert_allclose(from_epochs, from_array)
    with pytest.raises(ValueError, match="pass sfreq"):
        make_preprocessing().fit(np.nan_to_num(X))


# ------------------------------------------------------------------------------- pipeline


def test_pipeline_clone_pickle_3d_and_ragged(rng):
    pipe = make_preprocessing(SFREQ)
    assert [name for name, _ in pipe.steps] == [
        "repair",
        "clip",
        "bandpass",
        "smooth",
        "standardize",
    ]
    X = 1e-5 * rng.standard_normal((4, 3, 750)) + 1e-5 * _sine(10.0, 750)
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

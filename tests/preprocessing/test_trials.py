"""Input handling common to every step (:mod:`skeegvid.preprocessing._trials`)."""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.preprocessing import (
    BandPassFilter,
    ChannelStandardizer,
    NonFiniteRepair,
    RobustClipper,
    Smoother,
)

from ._signals import SFREQ, make_epochs


def test_other_steps_reject_nonfinite(rng):
    X = rng.standard_normal((2, 2, 300))
    X[0, 0, 5] = np.nan
    with pytest.raises(ValueError, match="NonFiniteRepair"):
        BandPassFilter(SFREQ).fit(X)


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


def test_epochs_input(rng):
    X = 1e-5 * rng.standard_normal((3, 2, 500))
    epochs = make_epochs(X)
    Y = BandPassFilter().fit_transform(epochs)  # sfreq from info
    assert isinstance(Y, np.ndarray)
    np.testing.assert_allclose(Y, BandPassFilter(SFREQ).fit_transform(X))
    BandPassFilter(SFREQ).fit(epochs)  # agreeing sfreq is fine
    with pytest.raises(ValueError, match="sfreq"):
        BandPassFilter(sfreq=200.0).fit(epochs)
    bp = BandPassFilter(SFREQ).fit(X)
    with pytest.raises(ValueError, match="fitted for 250 Hz"):
        bp.transform(make_epochs(X, sfreq=200.0))
    # Units kept: Epochs data are Volts, like MOABB arrays.
    np.testing.assert_array_equal(Smoother(1).fit_transform(epochs), X)


def test_output_keeps_the_input_container(rng):
    trials = [rng.standard_normal((2, n)) for n in (40, 40, 60)]
    obj = np.empty(3, dtype=object)
    obj[:] = trials
    for est in [NonFiniteRepair(), RobustClipper(), Smoother(), ChannelStandardizer()]:
        # A list of equal-length trials stays a list; a tuple gives a list.
        out = est.fit_transform(trials[:2])
        assert isinstance(out, list) and [o.dtype for o in out] == [np.float64] * 2
        assert isinstance(est.fit_transform(tuple(trials)), list)
        out = est.fit_transform(obj)
        assert isinstance(out, np.ndarray) and out.dtype == object and out.shape == (3,)
        assert [o.shape for o in out] == [t.shape for t in trials]
    with pytest.raises(ValueError, match="object array of trials must be 1-D"):
        Smoother().fit(np.empty((2, 2), dtype=object))


def test_keep_epochs_gives_epochs_back(rng):
    X = 1e-5 * rng.standard_normal((3, 2, 300))
    ep = make_epochs(X)
    for est in [NonFiniteRepair(keep_epochs=True), RobustClipper(np.inf, keep_epochs=True)]:
        out = est.fit_transform(ep)
        assert type(out).__name__ == "EpochsArray"
        assert out.info["sfreq"] == SFREQ and out.ch_names == ep.ch_names
        np.testing.assert_array_equal(out.events, ep.events)
        np.testing.assert_array_equal(out.get_data(), X)
    assert isinstance(NonFiniteRepair().fit_transform(ep), np.ndarray)


def test_clean_float64_input_is_not_copied_by_the_repair(rng):
    X = rng.standard_normal((2, 3, 50))
    assert NonFiniteRepair().fit_transform(X) is X


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((2, 3, 10), dtype=bool), "non-numeric dtype bool"),
        (np.zeros((2, 3, 0)), "at least 1 sample"),
        ([np.zeros((3, 10)), np.zeros((3, 0))], "trial 1 has 0"),
        (np.zeros((0, 3, 10)), "X is empty"),
        ([], "X is empty"),
        (np.zeros((2, 0, 10)), "0 channels"),
    ],
)
def test_errors_name_the_step(bad, match):
    with pytest.raises((TypeError, ValueError), match=f"^RobustClipper: .*{match}"):
        RobustClipper().fit(bad)

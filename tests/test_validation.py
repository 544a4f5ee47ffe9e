"""Tests of :func:`skeegvid.validation.check_trials`, the one validator of EEG trials.

The estimators' error messages are covered by ``test_bad_input.py``; the
preprocessing steps' by ``preprocessing/test_trials.py``. These tests pin the
options and return values.
"""

from __future__ import annotations

import numpy as np
import pytest

from skeegvid.validation import TrialInfo, check_grid_shape, check_labels, check_trials


def _epochs(X, sfreq=128.0):
    mne = pytest.importorskip("mne")
    info = mne.create_info(["C3", "Cz", "C4"], sfreq, ch_types="eeg")
    return mne.EpochsArray(X, info, verbose=False)


def test_defaults_give_float32_and_stack_equal_lists(rng):
    X = rng.standard_normal((4, 3, 20))
    out, info = check_trials(X)
    assert out.dtype == np.float32 and out.shape == X.shape
    assert info == TrialInfo(n_chans=3, n_times=[20] * 4, container="array")
    out, info = check_trials(list(X))
    assert isinstance(out, np.ndarray) and out.shape == X.shape and info.container == "list"
    ragged, info = check_trials([X[0], X[1, :, :10]])
    assert isinstance(ragged, list) and info.n_times == [20, 10]


def test_dtype_float64_never_copies_float64(rng):
    X = rng.standard_normal((2, 3, 10))
    out, _ = check_trials(X, dtype=np.float64)
    assert out is X
    out, _ = check_trials(X.astype(np.float16), dtype=np.float64)
    assert out.dtype == np.float64
    trials = [X[0], X[1]]
    out, _ = check_trials(trials, dtype=np.float64, keep_container=True)
    assert isinstance(out, list) and all(o is t for o, t in zip(out, trials, strict=True))


def test_keep_container(rng):
    X = rng.standard_normal((3, 3, 10))
    obj = np.empty(3, dtype=object)
    obj[:] = list(X)
    with pytest.raises(TypeError, match="must be numeric"):
        check_trials(obj)
    out, info = check_trials(obj, keep_container=True)
    assert isinstance(out, list) and info.container == "object"
    out, info = check_trials(tuple(X), keep_container=True)
    assert isinstance(out, list) and info.container == "list"
    with pytest.raises(ValueError, match="must be 1-D"):
        check_trials(np.empty((2, 2), dtype=object), keep_container=True)


def test_epochs_info_and_keep_container(rng):
    X = rng.standard_normal((2, 3, 64))
    ep = _epochs(X)
    out, info = check_trials(ep)
    np.testing.assert_array_equal(out, X.astype(np.float32))
    assert info.sfreq == 128.0 and info.ch_names == ["C3", "Cz", "C4"]
    assert info.container == "epochs" and info.epochs is None
    out, info = check_trials(ep, dtype=np.float64, keep_container=True)
    np.testing.assert_array_equal(out, X)
    assert info.epochs is ep


def test_allow_bool_and_min_times():
    X = np.zeros((2, 3, 10), dtype=bool)
    assert check_trials(X)[0].dtype == np.float32
    with pytest.raises(TypeError, match="non-numeric dtype bool"):
        check_trials(X, allow_bool=False)
    empty = np.zeros((2, 3, 0))
    assert check_trials(empty)[1].n_times == [0, 0]
    with pytest.raises(ValueError, match="at least 1 sample"):
        check_trials(empty, min_times=1)


def test_allow_nan_and_estimator_prefix():
    X = np.zeros((2, 3, 10))
    X[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"^X contains 1 NaN or infinite value\(s\)"):
        check_trials(X)
    with pytest.raises(ValueError, match=r"^Step: X contains 1 NaN.*NonFiniteRepair"):
        check_trials(X, estimator="Step")
    assert np.isnan(check_trials(X, allow_nan=True)[0][0, 0, 0])


def test_expected_fit_information(rng):
    ep = _epochs(rng.standard_normal((2, 3, 64)))
    check_trials(ep, expected_chans=3, expected_sfreq=128.0, expected_ch_names=["C3", "Cz", "C4"])
    with pytest.raises(ValueError, match="fitted on 4"):
        check_trials(ep, expected_chans=4)
    with pytest.raises(ValueError, match="fitted at 250.0 Hz"):
        check_trials(ep, expected_sfreq=250.0)
    with pytest.raises(ValueError, match="fitted on"):
        check_trials(ep, expected_ch_names=["C4", "Cz", "C3"])
    with pytest.raises(ValueError, match="shorter than one window of 65 samples"):
        check_trials(ep, window_size=65)
    with pytest.raises(ValueError, match="at least 3 trials"):
        check_trials(ep, min_trials=3)


def test_labels_and_grid_shape():
    np.testing.assert_array_equal(check_labels([[0], [1]], 2), [0, 1])
    with pytest.raises(ValueError, match="1 class"):
        check_labels([0, 0], 2)
    assert check_grid_shape((2.0, 3)) == (2, 3)
    with pytest.raises(ValueError, match="at least 2 cells"):
        check_grid_shape((1, 1))


@pytest.mark.parametrize(
    "missing", [np.nan, float("inf"), "pd.NA", "pd.NaT"], ids=["nan", "inf", "NA", "NaT"]
)
def test_missing_labels_in_object_arrays_raise(missing):
    pd = pytest.importorskip("pandas")
    value = {"pd.NA": pd.NA, "pd.NaT": pd.NaT}.get(missing, missing)
    y = np.array(["a", value, "b"], dtype=object)
    with pytest.raises(ValueError, match=r"NaN or infinite labels \(1 of 3, e.g. trial 1.*None"):
        check_labels(y, 3)
    with pytest.raises(ValueError, match=r"NaN or infinite labels.*fillna\(-1\)"):
        check_labels(np.array([0.0, np.nan, 1.0]), 3)
    # None and -1 are the documented unlabelled markers, not missing values.
    y = np.array(["a", None, "b", -1], dtype=object)
    assert check_labels(y, 4, min_classes=0) is not None


@pytest.mark.parametrize("bad", [np.nan, np.inf, -1.0, 0, True, "fast", None])
def test_check_sfreq(bad):
    from skeegvid.validation import check_sfreq

    assert check_sfreq(250) == 250.0 and check_sfreq(np.float32(128.0)) == 128.0
    assert check_sfreq(None) is None
    with pytest.raises(ValueError, match="sfreq must be a finite, positive number in Hz"):
        check_sfreq(bad, allow_none=False)


def test_overflow_in_the_float32_cast_is_named(rng):
    X = rng.standard_normal((3, 2, 10))
    X[2, 1, 4] = -1e39
    with pytest.raises(
        ValueError, match=r"^X holds 1 finite .* float32 .*-1e\+39 in trial 2, channel 1, sample 4"
    ):
        check_trials(X)
    with pytest.raises(ValueError, match=r"^Step: X holds 1 finite .*trial 2, channel 1"):
        check_trials([X[0], X[1], X[2, :, :7]], estimator="Step")
    assert check_trials(X, dtype=np.float64)[0][2, 1, 4] == -1e39  # float64 holds it


def test_epochs_bad_channels_are_left_out(rng):
    X = rng.standard_normal((2, 3, 64))
    ep = _epochs(X)
    ep.info["bads"] = ["Cz"]
    out, info = check_trials(ep, dtype=np.float64, keep_container=True)
    np.testing.assert_array_equal(out, X[:, [0, 2]])
    assert info.ch_names == ["C3", "C4"] and info.bads == ["Cz"] and info.n_chans == 2
    assert info.epochs.ch_names == ["C3", "C4"] and ep.ch_names == ["C3", "Cz", "C4"]
    with pytest.raises(ValueError, match=r"info\['bads'\] \['Cz'\] left out"):
        check_trials(ep, expected_chans=3, expected_ch_names=["C3", "Cz", "C4"])

"""braindecode datasets as input: trials rebuilt from windows, targets as the default y."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from skeegvid import CandidateSelector, EEGVIDClassifier, TLPPretrainer

SFREQ = 100.0
CHANS = ["C3", "Cz", "C4"]
FAST = dict(latent_dim=16, batch_size=32, max_epochs=2, patience=None, verbose=0)


def _planted(n=24, n_times=400, seed=0):
    """Trials in Volts whose class sets the amplitude of a 10 Hz rhythm on C3."""
    rng = np.random.default_rng(seed)
    y = np.tile([0, 1], n // 2)
    t = np.arange(n_times) / SFREQ
    X = rng.normal(scale=10e-6, size=(n, len(CHANS), n_times))
    X[:, 0] += (5e-6 + 20e-6 * y)[:, None] * np.sin(2 * np.pi * 10 * t)
    return X.astype(np.float32), y


def _from_X_y(X, y, window=100, stride=100):
    from braindecode.datasets import create_from_X_y

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return create_from_X_y(
            X,
            y,
            drop_last_window=False,
            sfreq=SFREQ,
            ch_names=CHANS,
            window_size_samples=window,
            window_stride_samples=stride,
        )


def _annotated_raw(n_trials=8, seed=0):
    """One continuous mne.io.RawArray (Volts) with a 4-s "left"/"right" annotation per trial."""
    import mne

    rng = np.random.default_rng(seed)
    n_times = int(SFREQ * (6 * n_trials + 2))
    raw = mne.io.RawArray(
        rng.normal(scale=10e-6, size=(len(CHANS), n_times)),
        mne.create_info(CHANS, SFREQ, "eeg"),
        verbose=False,
    )
    onsets = 1.0 + 6.0 * np.arange(n_trials)
    labels = ["left", "right"] * (n_trials // 2)
    raw.set_annotations(mne.Annotations(onsets, [4.0] * n_trials, labels))
    return raw, onsets, labels


def _events_dataset(**window_kwargs):
    from braindecode.datasets import BaseConcatDataset, RawDataset
    from braindecode.preprocessing import create_windows_from_events

    raw, onsets, labels = _annotated_raw()
    ds = BaseConcatDataset([RawDataset(raw, {"subject": 1, "session": "0"})])
    return create_windows_from_events(ds, **window_kwargs), raw, onsets, labels


def test_create_from_X_y_gives_the_scores_of_the_equivalent_arrays():
    from skeegvid.braindecode_data import trials_from_dataset

    X, y = _planted()
    ds = _from_X_y(X, y)
    trials, targets, sfreq, ch_names = trials_from_dataset(ds)
    np.testing.assert_array_equal(trials, X)
    np.testing.assert_array_equal(targets, y)
    assert (sfreq, ch_names) == (SFREQ, CHANS)

    on_arrays = EEGVIDClassifier("EEGNetv4", sfreq=SFREQ, random_state=0, **FAST).fit(X, y)
    on_dataset = EEGVIDClassifier("EEGNetv4", random_state=0, **FAST).fit(ds)  # y from targets
    assert on_dataset.sfreq_ == SFREQ and on_dataset.ch_names_ == CHANS
    np.testing.assert_array_equal(on_dataset.predict_proba(ds), on_arrays.predict_proba(X))
    assert on_dataset.score(ds) == on_arrays.score(X, y)
    assert on_dataset.score_windows(ds) == on_arrays.score_windows(X, y)
    assert on_dataset.top_k_score(ds, k=1, level="trial") == on_arrays.score(X, y)
    np.testing.assert_array_equal(on_dataset.predict_windows(ds), on_arrays.predict_windows(X))
    np.testing.assert_array_equal(on_dataset.window_trial_index(ds), np.repeat(np.arange(24), 4))


def test_trial_length_windows_give_the_same_trials():
    from skeegvid.braindecode_data import trials_from_dataset

    X, y = _planted(n=6)
    whole = _from_X_y(X, y, window=None, stride=None)
    assert len(whole) == 6  # one window per trial
    np.testing.assert_array_equal(trials_from_dataset(whole)[0], X)


def test_units_do_not_matter_dataset_in_volts_arrays_in_microvolts():
    X, y = _planted()
    params = dict(sfreq=SFREQ, random_state=0, **FAST)
    volts = EEGVIDClassifier("EEGNetv4", pretrain=False, **params).fit(_from_X_y(X, y))
    micro = EEGVIDClassifier("EEGNetv4", pretrain=False, **params).fit(X * 1e6, y)
    np.testing.assert_allclose(
        volts.predict_proba(_from_X_y(X, y)), micro.predict_proba(X * 1e6), atol=1e-3
    )


def test_pretrainer_fits_on_a_dataset_and_transforms_one_row_per_trial():
    X, y = _planted()
    ds_train, ds_test = _from_X_y(X[:16], y[:16]), _from_X_y(X[16:], y[16:])
    pre = TLPPretrainer("EEGNetv4", **FAST)  # random_state=None: the default path
    feats = pre.fit(ds_train).transform(ds_test)
    assert feats.shape == (8, 3 * 16)
    assert pre.classes_.tolist() == [0, 1]  # the targets were the labels
    assert pre.transform_windows(ds_test).shape == (8 * 4, 3 * 16)


def test_create_windows_from_events_on_an_annotated_raw():
    ds, raw, onsets, labels = _events_dataset(window_size_samples=100, window_stride_samples=100)
    assert len(ds) == 8 * 4
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST).fit(ds)
    assert clf.sfreq_ == SFREQ and clf.ch_names_ == CHANS and clf.window_size_ == 100
    assert clf.predict(ds).shape == (8,)
    assert clf.classes_.tolist() == [0, 1]  # create_windows_from_events' codes
    from skeegvid.braindecode_data import trials_from_dataset

    trials, targets, _, _ = trials_from_dataset(ds)
    start = int(round(onsets[1] * SFREQ))
    np.testing.assert_allclose(trials[1], raw.get_data()[:, start : start + 400], rtol=1e-6)
    assert targets.tolist() == [0, 1] * 4


def test_create_windows_from_events_on_moabb_fake_dataset_offline():
    """braindecode's MOABBDataset on MOABB's FakeDataset: generated, never downloaded."""
    from braindecode.datasets import MOABBDataset
    from braindecode.preprocessing import create_windows_from_events

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        raw_ds = MOABBDataset(
            "FakeDataset",
            subject_ids=[1],
            dataset_kwargs=dict(
                event_list=("left_hand", "right_hand"),
                n_sessions=1,
                n_runs=1,
                n_subjects=1,
                n_events=10,
                sfreq=128,
                channels=("C3", "Cz", "C4"),
                seed=0,
            ),
        )
        ds = create_windows_from_events(
            raw_ds, window_size_samples=128, window_stride_samples=128, preload=False
        )
    split = ds.split(by=[[0]])  # braindecode's own split API keeps datasets
    clf = EEGVIDClassifier("EEGNetv4", **FAST).fit(split["0"])
    assert clf.sfreq_ == 128.0 and clf.ch_names_[:3] == ["C3", "Cz", "C4"]
    n = len(np.unique(ds.get_metadata()["i_trial_in_dataset"]))
    assert clf.predict(ds).shape == (n,)


def test_candidate_selector_counts_trials_not_windows():
    X, y4 = _planted(n=24)
    y4 = np.arange(24) % 4
    X[:, 1] += (y4 * 5e-6)[:, None]  # a planted offset per cell
    ds = _from_X_y(X, y4)
    decoder = EEGVIDClassifier("EEGNetv4", pretrain=False, grid_shape=(2, 2), **FAST)
    sel = CandidateSelector(decoder, grid_shape=(2, 2)).fit(ds)
    assert sel.predict(ds, [0, 3]).shape == (24,)
    assert sel.predict_windows(ds, [0, 3]).shape == (24 * 4,)


def test_online_decoder_takes_a_model_fitted_on_a_dataset():
    from skeegvid.online import OnlineDecoder

    X, y = _planted(n=8)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST).fit(_from_X_y(X, y))
    decoder = OnlineDecoder(clf)
    assert decoder.sfreq == SFREQ and decoder.window_size == 100
    out = decoder.push(X[0].astype(np.float64))
    assert len(out) == 4


@pytest.mark.parametrize(
    "window, stride, message",
    [
        (150, 150, "windows overlap"),  # 400 samples: the last window is moved back
        (100, 150, "not contiguous"),
    ],
)
def test_overlapping_or_gapped_windows_name_the_fix(window, stride, message):
    X, y = _planted(n=4)
    ds = _from_X_y(X, y, window=window, stride=stride)
    with pytest.raises(ValueError, match=message) as err:
        EEGVIDClassifier("EEGNetv4", **FAST).fit(ds)
    assert "window_stride_samples equal to window_size_samples" in str(err.value)
    assert "one window per trial" in str(err.value)


def test_overlapping_event_windows_raise():
    ds, *_ = _events_dataset(window_size_samples=100, window_stride_samples=50)
    with pytest.raises(ValueError, match="windows overlap"):
        TLPPretrainer("EEGNetv4", **FAST).fit(ds)


def test_a_dataset_without_targets_needs_y_when_fit_needs_labels():
    from braindecode.datasets import BaseConcatDataset, RawDataset
    from braindecode.preprocessing import create_fixed_length_windows

    raw, *_ = _annotated_raw()
    ds = create_fixed_length_windows(
        BaseConcatDataset(
            [
                RawDataset(raw.copy().crop(0, 3.99), {"s": 1}),
                RawDataset(raw.copy().crop(4, 7.99), {"s": 2}),
            ]
        ),
        window_size_samples=100,
        window_stride_samples=100,
        drop_last_window=True,
    )
    with pytest.raises(ValueError, match="carries no targets.*create_from_X_y"):
        EEGVIDClassifier("EEGNetv4", **FAST).fit(ds)
    with pytest.raises(ValueError, match="carries no targets"):
        TLPPretrainer("EEGNetv4", **FAST).fit(ds)  # lambda_cls > 0 needs labels
    pre = TLPPretrainer("EEGNetv4", lambda_cls=0.0, **FAST).fit(ds)  # latent-only: fine
    assert pre.transform(ds).shape == (2, 48)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST).fit(ds, y=[0, 1])  # y wins
    assert clf.predict(ds).shape == (2,)


def test_an_sfreq_that_disagrees_with_the_dataset_raises():
    X, y = _planted(n=4)
    with pytest.raises(ValueError, match="braindecode dataset has sfreq=100.0 Hz but"):
        EEGVIDClassifier("EEGNetv4", sfreq=250.0, **FAST).fit(_from_X_y(X, y))


def test_predict_checks_the_dataset_channels():
    from braindecode.datasets import create_from_X_y

    X, y = _planted(n=8)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST).fit(_from_X_y(X, y))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        other = create_from_X_y(X, y, False, SFREQ, ["C4", "Cz", "C3"], 100, 100)
    with pytest.raises(ValueError, match="braindecode dataset has channels"):
        clf.predict(other)


def test_continuous_recordings_must_be_cut_into_windows():
    from braindecode.datasets import BaseConcatDataset, RawDataset

    raw, *_ = _annotated_raw()
    with pytest.raises(TypeError, match="create_windows_from_events"):
        EEGVIDClassifier("EEGNetv4", **FAST).fit(BaseConcatDataset([RawDataset(raw)]))


def test_arrays_still_need_y():
    X, y = _planted(n=4)
    with pytest.raises(ValueError, match="y is required"):
        EEGVIDClassifier("EEGNetv4", sfreq=SFREQ, **FAST).fit(X)


def test_scores_on_arrays_still_need_y():
    X, y = _planted(n=8)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, sfreq=SFREQ, **FAST).fit(X, y)
    with pytest.raises(ValueError, match="y is required"):
        clf.score(X)
    with pytest.raises(ValueError, match="y is required"):
        clf.score_windows(X)


def test_a_pipeline_takes_a_dataset_with_its_targets_passed():
    from skeegvid import make_pipeline, make_preprocessing
    from skeegvid.braindecode_data import dataset_targets

    X, y = _planted(n=8)
    ds = _from_X_y(X, y)
    # The preprocessing hands arrays on: the estimator needs sfreq= (as after Epochs).
    pipe = make_pipeline(
        make_preprocessing(SFREQ), EEGVIDClassifier("EEGNetv4", sfreq=SFREQ, **FAST)
    )
    pipe.fit(ds, dataset_targets(ds))
    assert pipe.predict(ds).shape == (8,)
    assert pipe.predict_windows(ds).shape == (8 * 4,)

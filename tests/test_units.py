"""Units cannot matter: Volts, microvolts and mne.Epochs give the same accuracy.

The data carry a real signal (class-dependent 11 Hz power on one of three
channels at 250 Hz) at EEG amplitudes: about 10 µV, i.e. 1e-5 in Volts, the
unit of ``mne.Epochs.get_data()``. Without input scaling inside the
estimators, every entry point below scored chance on Volts.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline

from skeegvid import CandidateSelector, EEGVIDClassifier, TLPPretrainer
from skeegvid.scaling import fit_input_scaling

SFREQ = 250
MICRO = 1e-6
FAST = dict(sfreq=SFREQ, latent_dim=16, batch_size=32, verbose=0, random_state=0, patience=None)
SMALL_EEGVID = dict(emb_dim=16, n_layers=1, n_heads=2, pool=8)


def planted_microvolts(n_trials: int = 80, n_windows: int = 2, seed: int = 0):
    """Trials in µV: class 1 carries 11 Hz power on channel 1, noise ~10 µV everywhere."""
    rng = np.random.default_rng(seed)
    y = np.arange(n_trials) % 2
    rng.shuffle(y)
    n_times = n_windows * SFREQ
    t = np.arange(n_times) / SFREQ
    X = 10.0 * rng.standard_normal((n_trials, 3, n_times))
    phase = rng.uniform(0, 2 * np.pi, n_trials)
    X[:, 1] += 25.0 * y[:, None] * np.sin(2 * np.pi * 11.0 * t[None] + phase[:, None])
    X += np.array([30.0, -20.0, 50.0])[:, None]  # electrode offsets, as in unfiltered EEG
    return X, y


def _epochs(X_volts):
    import mne

    info = mne.create_info(["C3", "Cz", "C4"], SFREQ, ch_types="eeg")
    return mne.EpochsArray(X_volts, info, verbose="error")


@pytest.fixture(scope="module")
def data():
    X, y = planted_microvolts(seed=0)
    X_test, y_test = planted_microvolts(n_trials=60, seed=1)
    return X, y, X_test, y_test


def _score_both_units(make, data, fit_y=True):
    """Scores of a fresh estimator fitted on µV, on Volts, and on Volts as mne.Epochs."""
    X, y, X_test, y_test = data
    scores = {}
    for unit, convert in [("uV", lambda a: a), ("V", lambda a: a * MICRO), ("epochs", None)]:
        est = make()
        if convert is None:
            train, test = _epochs(X * MICRO), _epochs(X_test * MICRO)
        else:
            train, test = convert(X), convert(X_test)
        est.fit(train, y)
        scores[unit] = est.score(test, y_test)
    return scores


def _assert_unit_free(scores, floor=0.8):
    assert scores["uV"] >= floor, scores
    assert abs(scores["V"] - scores["uV"]) <= 0.05, scores
    assert abs(scores["epochs"] - scores["uV"]) <= 0.05, scores


@pytest.mark.parametrize(
    "make",
    [
        pytest.param(
            lambda: EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=25, lr=1e-2, **FAST),
            id="eegnet-plain",
        ),
        pytest.param(
            lambda: EEGVIDClassifier(
                "EEGNetv4",
                pretrain=TLPPretrainer("EEGNetv4", max_epochs=3, **FAST),
                max_epochs=25,
                lr=1e-2,
                **FAST,
            ),
            id="eegnet-tlp",
        ),
        pytest.param(
            lambda: EEGVIDClassifier(
                "eegvid",
                pretrain=TLPPretrainer("eegvid", max_epochs=2, module_kwargs=SMALL_EEGVID, **FAST),
                max_epochs=15,
                lr=1e-3,
                module_kwargs=SMALL_EEGVID,
                **FAST,
            ),
            id="eegvid-tlp",
        ),
    ],
)
def test_classifier_accuracy_does_not_depend_on_units(make, data):
    _assert_unit_free(_score_both_units(make, data))


def test_linear_probe_accuracy_does_not_depend_on_units(data):
    def make():
        return make_pipeline(
            TLPPretrainer("EEGNetv4", max_epochs=5, lr=1e-2, **FAST),
            LogisticRegression(max_iter=1000),
        )

    _assert_unit_free(_score_both_units(make, data), floor=0.7)


def test_volts_and_microvolts_give_nearly_the_same_model(data):
    X, y, X_test, _ = data
    kw = dict(pretrain=False, max_epochs=3, **FAST)
    p_uv = EEGVIDClassifier("EEGNetv4", **kw).fit(X, y).predict_proba(X_test)
    p_v = EEGVIDClassifier("EEGNetv4", **kw).fit(X * MICRO, y).predict_proba(X_test * MICRO)
    np.testing.assert_allclose(p_v, p_uv, atol=1e-3)


def test_scaling_is_fitted_on_training_windows_only(data):
    X, y, _, _ = data
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=1, **FAST).fit(X, y)
    train = X[clf.train_events_]
    expected = train.transpose(1, 0, 2).reshape(3, -1)
    np.testing.assert_allclose(clf.input_center_, expected.mean(1), rtol=1e-6)
    pooled = np.sqrt(np.mean(expected.var(1)))
    np.testing.assert_allclose(clf.input_scale_, np.full(3, pooled), rtol=1e-6)
    # The validation events are excluded: changing them leaves the statistics alone.
    X2 = X.copy()
    X2[clf.val_events_] *= 100.0
    clf2 = EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=1, **FAST).fit(X2, y)
    np.testing.assert_array_equal(clf2.input_scale_, clf.input_scale_)


def test_scaling_none_warns_on_volts(data):
    X, y, _, _ = data
    with pytest.warns(UserWarning, match="looks like Volts"):
        EEGVIDClassifier("EEGNetv4", pretrain=False, scaling=None, max_epochs=1, **FAST).fit(
            X * MICRO, y
        )


@pytest.mark.parametrize("scaling", ["global", "channel"])
def test_constant_input_is_refused(scaling):
    with pytest.raises(ValueError, match="constant"):
        fit_input_scaling(np.zeros((4, 3, 10)), scaling)


def test_channel_scaling_gives_unit_variance_per_channel():
    rng = np.random.default_rng(0)
    windows = rng.standard_normal((20, 3, 50)) * np.array([1e-6, 5e-6, 2e-5])[:, None] + 3e-5
    scaled = fit_input_scaling(windows, "channel").apply(windows)
    np.testing.assert_allclose(scaled.transpose(1, 0, 2).reshape(3, -1).std(1), 1.0, rtol=1e-4)
    glob = fit_input_scaling(windows, "global").apply(windows)
    ratios = glob.transpose(1, 0, 2).reshape(3, -1).std(1)
    np.testing.assert_allclose(ratios / ratios[0], [1.0, 5.0, 20.0], rtol=0.1)


def test_bad_scaling_value(data):
    X, y, _, _ = data
    with pytest.raises(ValueError, match="scaling must be one of"):
        EEGVIDClassifier("EEGNetv4", pretrain=False, scaling="minmax", **FAST).fit(X, y)


def test_missing_sfreq_warns_about_the_window_length(data):
    X, y, _, _ = data
    kw = {k: v for k, v in FAST.items() if k != "sfreq"}
    with pytest.warns(UserWarning, match="sampling rate is unknown"):
        TLPPretrainer("EEGNetv4", max_epochs=1, **kw).fit(X, y)


def test_transposed_trials_get_a_hint(data):
    X, y, _, _ = data
    with pytest.raises(ValueError, match="axes swapped"):
        EEGVIDClassifier("EEGNetv4", pretrain=False, **FAST).fit(X.transpose(0, 2, 1), y)


# ---------------------------------------------------------------- selection and protocols
def test_candidate_selector_default_decoder_on_volts():
    """The selector's default decoder picks the right object on Volts as on µV."""
    rng = np.random.default_rng(3)
    n_trials, n_cells = 96, 4
    y = np.arange(n_trials) % n_cells
    t = np.arange(2 * SFREQ) / SFREQ
    X = 10.0 * rng.standard_normal((n_trials, 3, len(t)))
    for cell, freq in enumerate([7.0, 11.0, 17.0, 23.0]):
        X[y == cell, cell % 3] += 30.0 * np.sin(2 * np.pi * freq * t)
    train, test = np.arange(64), np.arange(64, n_trials)
    # Each test trial offers its true cell and one other as candidates.
    candidates = [np.array(sorted({int(y[i]), int((y[i] + 1) % n_cells)})) for i in test]
    truth = np.array([int(np.flatnonzero(c == y[i])[0]) for c, i in zip(candidates, test)])
    accuracy = {}
    for unit, factor in [("uV", 1.0), ("V", MICRO)]:
        selector = CandidateSelector(grid_shape=(2, 2))
        selector.set_params(
            decoder=EEGVIDClassifier(
                "EEGNetv4", pretrain=False, grid_shape=(2, 2), max_epochs=25, lr=1e-2, **FAST
            )
        )
        selector.fit(X[train] * factor, y[train])
        accuracy[unit] = selector.score(X[test] * factor, truth, candidates)
    assert accuracy["uV"] >= 0.8, accuracy
    assert abs(accuracy["V"] - accuracy["uV"]) <= 0.07, accuracy


def test_candidate_selector_builds_a_scaling_decoder():
    decoder = CandidateSelector._default_decoder((2, 2))
    assert decoder.get_params()["scaling"] == "global"


def test_pooled_protocol_on_volts(data):
    from skeegvid.evaluation.protocols import pooled_cross_session

    X, y, X_test, y_test = data
    X_all = np.concatenate([X, X_test]) * MICRO
    y_all = np.concatenate([y, y_test])
    metadata = pd.DataFrame(
        {
            "subject": np.arange(len(y_all)) % 2 + 1,
            "session": np.where(np.arange(len(y_all)) < len(y), "0train", "1test"),
            "run": "0",
        }
    )
    est = EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=25, lr=1e-2, **FAST)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = pooled_cross_session((X_all, y_all, metadata), est, seeds=[0], verbose=False)
    pooled = rows[rows["subject"].astype(str) == "all"].iloc[0]
    assert pooled["trial_accuracy"] >= 0.8, rows
    assert pooled["window_accuracy"] >= 0.8, rows


class ToVolts(TransformerMixin, BaseEstimator):
    """MOABB hands out µV; this step turns them into Volts, as mne.Epochs would give."""

    def fit(self, X, y=None):
        return self

    def transform(self, X):
        return np.asarray(X) * MICRO


def test_moabb_evaluation_on_volts(tmp_path):
    """A MOABB evaluation of a dataset with a planted signal, in µV and in Volts."""
    import moabb.evaluations as evaluations

    from skeegvid.datasets import SimulatedVIG48Dataset, make_moabb_paradigm

    dataset = SimulatedVIG48Dataset(
        n_subjects=1,
        n_days=1,
        n_trials_per_day=48,
        grid_shape=(1, 2),
        signal_strength=3.0,
        trial_duration=2.0,
        random_state=0,
    )
    kw = dict(sfreq=256, max_epochs=20, lr=1e-2, **{k: v for k, v in FAST.items() if k != "sfreq"})
    pipelines = {
        "uV": make_pipeline(EEGVIDClassifier("EEGNetv4", pretrain=False, **kw)),
        "V": make_pipeline(ToVolts(), EEGVIDClassifier("EEGNetv4", pretrain=False, **kw)),
    }
    evaluation = evaluations.WithinSessionEvaluation(
        paradigm=make_moabb_paradigm(dataset),
        datasets=[dataset],
        overwrite=True,
        hdf5_path=str(tmp_path),
        n_splits=2,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = evaluation.process(pipelines)
    scores = results.groupby("pipeline")["score"].mean()
    assert scores["uV"] >= 0.8, scores
    assert abs(scores["V"] - scores["uV"]) <= 0.07, scores

"""Protocols: the folds of SPEC §9, and that the held-out side never reaches fit."""

from __future__ import annotations

import hashlib
import warnings

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import FunctionTransformer

from skeegvid.evaluation.data import load_dataset
from skeegvid.evaluation.protocols import (
    RESULT_COLUMNS,
    leave_one_subject_out,
    pooled_cross_session,
    within_subject,
)

#: What the recording estimators saw, per tag: a list of (event, trial ids) tuples.
RECORDS: dict[str, list[tuple[str, list]]] = {}


def _fingerprints(X) -> list:
    """Planted trial id (last channel) when present, else a hash of the trial's bytes."""
    X = np.asarray(X)
    return [hashlib.sha1(np.ascontiguousarray(x).tobytes()).hexdigest()[:16] for x in X]


def _ids(X) -> list[int]:
    return [int(round(v)) for v in np.asarray(X)[:, -1, 0]]


class RecordingClassifier(ClassifierMixin, BaseEstimator):
    """Records the trials it is fitted on and predicts from a planted feature."""

    def __init__(self, tag: str = "default", use_hash: bool = False, random_state=None):
        self.tag = tag
        self.use_hash = use_hash
        self.random_state = random_state

    def _keys(self, X):
        return _fingerprints(X) if self.use_hash else _ids(X)

    def fit(self, X, y):
        RECORDS.setdefault(self.tag, []).append(("fit", self._keys(X), self.random_state))
        self.classes_ = np.unique(y)
        return self

    def predict(self, X):
        RECORDS.setdefault(self.tag, []).append(("predict", self._keys(X), self.random_state))
        # Channel 0's mean carries the class in the synthetic data.
        score = np.asarray(X)[:, 0].mean(axis=1)
        return self.classes_[(score > 0).astype(int) % len(self.classes_)]


class RecordingScaler(TransformerMixin, BaseEstimator):
    """Per-channel standardisation that records which trials set its statistics."""

    def __init__(self, tag: str = "scaler"):
        self.tag = tag

    def fit(self, X, y=None):
        X = np.asarray(X)
        RECORDS.setdefault(self.tag, []).append(("fit", _ids(X), None))
        self.mean_ = X[:, :-1].mean(axis=(0, 2))
        return self

    def transform(self, X):
        X = np.array(X, dtype=np.float64)
        X[:, :-1] -= self.mean_[None, :, None]  # the id channel passes unchanged
        return X


def _synthetic(n_subjects=3, sessions=("01T", "02T", "03E"), n_per=12, n_times=96, seed=0):
    """Trials with a class-coded mean on channel 0 and the trial id on the last channel."""
    rng = np.random.default_rng(seed)
    rows, Xs, ys = [], [], []
    tid = 0
    for subject in range(1, n_subjects + 1):
        for session in sessions:
            for _ in range(n_per):
                label = tid % 2
                x = rng.standard_normal((3, n_times)) * 0.3
                x[0] += 1.0 if label else -1.0
                x[-1] = tid
                Xs.append(x)
                ys.append(["left", "right"][label])
                rows.append({"subject": subject, "session": session, "run": "0", "id": tid})
                tid += 1
    return np.stack(Xs), np.array(ys), pd.DataFrame(rows)


@pytest.fixture(autouse=True)
def _clear():
    RECORDS.clear()
    yield
    RECORDS.clear()


def _fit_calls(tag):
    return [ids for event, ids, _ in RECORDS[tag] if event == "fit"]


def test_pooled_trains_on_training_sessions_only_and_reports_subjects():
    X, y, meta = _synthetic()
    est = Pipeline([("norm", RecordingScaler()), ("clf", RecordingClassifier("pooled"))])
    df = pooled_cross_session((X, y, meta), est, seeds=(0, 1), verbose=False)
    assert list(df.columns) == RESULT_COLUMNS
    train_ids = set(meta.loc[meta.session != "03E", "id"])
    test_ids = set(meta.loc[meta.session == "03E", "id"])
    fits = _fit_calls("pooled")
    assert len(fits) == 2  # one model per seed
    for ids in fits + _fit_calls("scaler"):
        assert set(ids) == train_ids  # every subject's T sessions, nothing of E
    predicted = [ids for e, ids, _ in RECORDS["pooled"] if e == "predict"]
    assert all(set(ids) == test_ids for ids in predicted)
    # seeds reach random_state of the clone
    assert sorted({rs for _, _, rs in RECORDS["pooled"]}) == [0, 1]
    for _seed, g in df.groupby("seed"):
        assert list(g.subject) == ["all", "1", "2", "3"]
        overall, per = g.iloc[0], g.iloc[1:]
        assert overall.n_test_trials == per.n_test_trials.sum() == len(test_ids)
        assert overall.n_train_trials == len(train_ids)
        weighted = np.average(per.trial_accuracy, weights=per.n_test_trials)
        assert overall.trial_accuracy == pytest.approx(weighted)
    assert df.trial_accuracy.min() > 0.9  # the planted mean decides
    assert df.window_accuracy.isna().all()  # no window-level predictions


def test_within_subject_one_model_per_subject():
    X, y, meta = _synthetic()
    df = within_subject((X, y, meta), RecordingClassifier("within"), seeds=(0,), verbose=False)
    assert list(df.subject) == ["1", "2", "3"]
    calls = RECORDS["within"]
    for subject, (fit, pred) in zip(
        [1, 2, 3], zip(calls[::2], calls[1::2], strict=True), strict=True
    ):
        assert fit[0] == "fit" and pred[0] == "predict"
        rows = meta.subject == subject
        assert set(fit[1]) == set(meta.loc[rows & (meta.session != "03E"), "id"])
        assert set(pred[1]) == set(meta.loc[rows & (meta.session == "03E"), "id"])
    assert (df.n_train_trials == 24).all() and (df.n_test_trials == 12).all()


def test_loso_held_out_subject_never_reaches_fit():
    X, y, meta = _synthetic(n_subjects=4)
    est = Pipeline([("norm", RecordingScaler()), ("clf", RecordingClassifier("loso"))])
    df = leave_one_subject_out((X, y, meta), est, seeds=(0,), verbose=False)
    assert list(df.subject) == ["1", "2", "3", "4"]
    fits, norms = _fit_calls("loso"), _fit_calls("scaler")
    assert len(fits) == len(norms) == 4
    for subject, fit_ids, norm_ids in zip([1, 2, 3, 4], fits, norms, strict=True):
        held = set(meta.loc[meta.subject == subject, "id"])
        others = set(meta.loc[meta.subject != subject, "id"])
        assert set(fit_ids) == set(norm_ids) == others
        assert not held & set(fit_ids)
    assert (df.n_test_trials == 36).all()  # every session of the held-out subject
    # held_out restricts the folds, the pool stays every other subject
    RECORDS.clear()
    df = leave_one_subject_out(
        (X, y, meta), RecordingClassifier("loso"), seeds=(0,), held_out=[2], verbose=False
    )
    assert list(df.subject) == ["2"]
    assert set(_fit_calls("loso")[0]) == set(meta.loc[meta.subject != 2, "id"])


def test_factory_and_real_fit_with_logistic_regression():
    X, y, meta = _synthetic()
    seen = []

    def factory(seed):
        seen.append(seed)
        flat = FunctionTransformer(lambda A: np.asarray(A)[:, :-1].reshape(len(A), -1))
        return make_pipeline(flat, LogisticRegression(random_state=seed))

    df = pooled_cross_session(
        (X, y, meta),
        factory,
        seeds=(3, 4),
        model_name="lr",
        pretrain_label="n/a",
        verbose=False,
    )
    assert seen == [3, 4]
    assert set(df.model) == {"lr"} and set(df.pretrain) == {"n/a"}
    assert (df[df.subject == "all"].trial_accuracy > 0.9).all()


def test_windowed_anchor_reports_window_accuracy():
    from skeegvid.evaluation.baselines import WindowedClassifier

    X, y, meta = _synthetic(n_times=96)
    flat = FunctionTransformer(lambda A: np.asarray(A).reshape(len(A), -1))
    est = WindowedClassifier(make_pipeline(flat, LogisticRegression()), window_size=32)
    df = pooled_cross_session((X[:, :-1], y, meta), est, seeds=(0,), verbose=False)
    overall = df.iloc[0]
    assert overall.n_train_windows == 3 * overall.n_train_trials
    assert overall.n_test_windows == 3 * overall.n_test_trials
    assert overall.window_accuracy > 0.9 and overall.trial_accuracy > 0.9


def test_bad_dataset_inputs():
    X, y, meta = _synthetic()
    with pytest.raises(ValueError, match="one entry per trial"):
        pooled_cross_session((X, y[:-1], meta), RecordingClassifier(), verbose=False)
    with pytest.raises(ValueError, match="lacks the column"):
        pooled_cross_session((X, y, meta.drop(columns="session")), RecordingClassifier())
    with pytest.raises(TypeError, match="MOABB dataset"):
        pooled_cross_session(X, RecordingClassifier())
    with pytest.raises(ValueError, match="None of the subjects"):
        load_dataset((X, y, meta), subjects=[42])
    with pytest.raises(ValueError, match="two subjects"):
        leave_one_subject_out((X, y, meta), RecordingClassifier(), subjects=[1], verbose=False)


def test_moabb_simulated_dataset_splits_without_leakage():
    from skeegvid.datasets import SimulatedVIG48Dataset

    ds = SimulatedVIG48Dataset(
        n_subjects=3, n_days=2, n_trials_per_day=8, grid_shape=(1, 2), trial_duration=2.0
    )
    X, y, meta, name = load_dataset(ds)
    keys = np.array(_fingerprints(X))
    assert len(set(keys)) == len(X)
    est = RecordingClassifier("moabb", use_hash=True)
    df = pooled_cross_session(ds, est, seeds=(0,), verbose=False)
    assert df.dataset.iloc[0] == name
    fit_keys = set(_fit_calls("moabb")[0])
    assert fit_keys == set(keys[meta.session.to_numpy() == "0"])  # day 0 trains, day 1 tests
    RECORDS.clear()
    leave_one_subject_out(ds, est, seeds=(0,), verbose=False)
    for subject, fit_keys in zip([1, 2, 3], _fit_calls("moabb"), strict=True):
        assert not set(fit_keys) & set(keys[meta.subject.to_numpy() == subject])
        assert len(fit_keys) == 2 * 16


def test_real_eegvid_classifier_through_pooled():
    from skeegvid import EEGVIDClassifier

    X, y, meta = _synthetic(n_subjects=2, n_per=16, n_times=128)
    clf = EEGVIDClassifier(
        "EEGNetv4",
        pretrain=True,
        window_size=64,
        max_epochs=1,
        latent_dim=8,
        batch_size=32,
        verbose=0,
    )
    est = Pipeline([("norm", RecordingScaler()), ("clf", clf)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        df = pooled_cross_session((X, y, meta), est, seeds=(0,), verbose=False)
    assert set(_fit_calls("scaler")[0]) == set(meta.loc[meta.session != "03E", "id"])
    overall = df.iloc[0]
    assert df.pretrain.iloc[0] == "yes" and df.model.iloc[0] == "EEGNetv4"
    assert overall.n_train_windows == 2 * overall.n_train_trials == 2 * 64
    assert overall.n_test_windows == 2 * overall.n_test_trials == 2 * 32
    assert 0.0 <= overall.window_accuracy <= 1.0 and 0.0 <= overall.trial_accuracy <= 1.0
    assert overall.fit_time > 0

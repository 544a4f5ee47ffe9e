"""Leakage guards: each test fails if a guard breaks.

Trials carry their own id (a constant channel) and each window its position
(a ramp channel), so an instrumented callback can tell, for every batch the
skorch loop sees, which events and which windows it holds.
"""

import warnings

import numpy as np
import pytest
import torch
from _data import planted_trials
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV, KFold, cross_validate
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer
from skorch.callbacks import Callback

from skeegvid import EEGVIDClassifier, TLPPretrainer, make_preprocessing
from skeegvid.preprocessing import ChannelStandardizer

WIN = 64
# scaling=None: the batches are read back by the event ids planted in the data.
FAST = dict(window_size=WIN, latent_dim=16, batch_size=16, verbose=0, random_state=0, scaling=None)
ID, POS = 2, 1  # channels carrying the event id and the window position

#: Batches seen by each BatchRecorder key: a list of runs (fits), each a list of batches.
_RECORDS: dict[str, list] = {}


def _planted(n_trials=12, n_windows=3, seed=0, first_id=0):
    X, y = planted_trials(n_trials=n_trials, n_windows=n_windows, window=WIN, seed=seed)
    X[:, ID] = (first_id + np.arange(n_trials))[:, None]
    X[:, POS] = np.repeat(np.arange(n_windows), WIN)[None]
    return X, y


class BatchRecorder(Callback):
    """Record the event ids and window positions of every batch (train and valid)."""

    def __init__(self, key="default"):
        self.key = key

    def on_train_begin(self, net, **kwargs):
        _RECORDS.setdefault(self.key, []).append([])

    def on_batch_begin(self, net, batch=None, training=None, **kwargs):
        ctx, _ = batch
        windows = ctx.windows.numpy()
        _RECORDS[self.key][-1].append(
            dict(
                training=training,
                epoch=len(net.history),
                ids=np.rint(windows[:, ID, 0]).astype(int),
                pos=np.rint(windows[:, POS, 0]).astype(int),
                history=ctx.history.numpy(),
                current=ctx.current.numpy(),
                target=ctx.target.numpy(),
            )
        )


def _runs(key):
    return _RECORDS.pop(key)


def _fit(est, X, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return est.fit(X, y)


def _window_counts(batches, training, n_events, epoch=1):
    ids = [b["ids"] for b in batches if b["training"] == training and b["epoch"] == epoch]
    return np.bincount(np.concatenate(ids), minlength=n_events) if ids else np.zeros(n_events)


@pytest.mark.parametrize("stage", ["stage1", "stage2"])
def test_validation_split_is_by_whole_events(stage):
    X, y = _planted(n_trials=12, n_windows=3)
    key = f"split-{stage}"
    if stage == "stage1":
        est = TLPPretrainer(
            "EEGNetv4", max_epochs=2, val_ratio=0.25, callbacks=[BatchRecorder(key)], **FAST
        )
    else:
        est = EEGVIDClassifier(
            "EEGNetv4",
            pretrain=False,
            max_epochs=2,
            val_ratio=0.25,
            callbacks=[BatchRecorder(key)],
            **FAST,
        )
    _fit(est, X, y)
    (batches,) = _runs(key)
    train, val = set(est.train_events_.tolist()), set(est.val_events_.tolist())
    assert train and val and not train & val and train | val == set(range(12))
    for epoch in (1, 2):
        n_train = _window_counts(batches, True, 12, epoch)
        n_val = _window_counts(batches, False, 12, epoch)
        # every window of a training event is on the training side, none on the other
        np.testing.assert_array_equal(n_train, [3 * (e in train) for e in range(12)])
        np.testing.assert_array_equal(n_val, [3 * (e in val) for e in range(12)])
    # the history's validation rows are computed from exactly the validation contexts
    per_event = 3 if stage == "stage2" else 2  # Stage 1: windows with a next window
    valid_sizes = est.history_[-1, "batches", :, "valid_batch_size"]
    assert sum(valid_sizes) == per_event * len(val)
    assert np.isfinite(est.history_[-1, "valid_loss"])


def test_stage1_contexts_never_cross_an_event_or_the_split():
    rng = np.random.default_rng(0)
    lengths = rng.integers(2, 6, size=10)
    y = np.arange(10) % 2
    X = []
    for e, n in enumerate(lengths):
        trial = rng.standard_normal((3, n * WIN)).astype(np.float32)
        trial[ID] = e
        trial[POS] = np.repeat(np.arange(n), WIN)
        X.append(trial)
    key = "contexts"
    pre = _fit(
        TLPPretrainer(
            "EEGNetv4",
            max_epochs=1,
            n_history=3,
            val_ratio=0.3,
            callbacks=[BatchRecorder(key)],
            **FAST,
        ),
        X,
        y,
    )
    (batches,) = _runs(key)
    lags = np.arange(-2, 1)
    n_contexts = 0
    for b in batches:
        ids, pos = b["ids"], b["pos"]
        tgt, cur, hist = b["target"], b["current"], b["history"]
        assert np.all(tgt >= 0)  # Stage 1: every context has a next window
        np.testing.assert_array_equal(ids[hist], np.repeat(ids[tgt][:, None], 3, axis=1))
        np.testing.assert_array_equal(ids[cur], ids[tgt])
        np.testing.assert_array_equal(pos[tgt], pos[cur] + 1)
        np.testing.assert_array_equal(pos[hist], np.maximum(pos[cur][:, None] + lags, 0))
        side = pre.train_events_ if b["training"] else pre.val_events_
        assert set(ids[tgt].tolist()) <= set(side.tolist())
        n_contexts += len(tgt)
    assert n_contexts == int(np.sum(lengths - 1))


@pytest.mark.parametrize("stage", ["stage1", "stage2"])
def test_validation_data_never_touch_training(stage):
    """Scaling the validation events changes the validation loss, never the weights.

    Covers BatchNorm running statistics and Stage 1's EMA target too; early
    stopping is off (``patience=None``) since choosing the best epoch is the
    validation set's one legitimate influence.
    """
    X, y = _planted(n_trials=12, n_windows=3)

    def make():
        kw = dict(max_epochs=2, val_ratio=0.25, patience=None, **FAST)
        if stage == "stage1":
            return TLPPretrainer("EEGNetv4", **kw)
        return EEGVIDClassifier("EEGNetv4", pretrain=False, **kw)

    a = _fit(make(), X, y)
    X2 = X.copy()
    X2[a.val_events_] *= 1000.0
    b = _fit(make(), X2, y)
    np.testing.assert_array_equal(a.val_events_, b.val_events_)
    for (name, va), vb in zip(a.module_.state_dict().items(), b.module_.state_dict().values()):
        torch.testing.assert_close(va, vb, rtol=0, atol=0, msg=name)
    assert a.history_[:, "train_loss"] == b.history_[:, "train_loss"]
    assert a.history_[-1, "valid_loss"] != b.history_[-1, "valid_loss"]  # the guard can fail


def test_test_data_never_reach_fit_early_stopping_or_model_selection():
    X_train, y_train = _planted(n_trials=16, n_windows=2, seed=1)
    X_test, _ = _planted(n_trials=8, n_windows=2, seed=2, first_id=100)
    key = "search"
    clf = EEGVIDClassifier(
        "EEGNetv4",
        pretrain=TLPPretrainer("EEGNetv4", max_epochs=1, callbacks=[BatchRecorder(key)], **FAST),
        max_epochs=1,
        callbacks=[BatchRecorder(key)],
        **FAST,
    )
    cv = KFold(2)
    search = _fit(GridSearchCV(clf, {"lambda_ce": [1.0, 0.5]}, cv=cv), X_train, y_train)
    search.predict(X_test)
    runs = _runs(key)
    assert len(runs) == 2 * (2 * 2 + 1)  # (Stage 1 + Stage 2) x (4 CV fits + refit)
    folds = [train for train, _ in cv.split(X_train)] * 2 + [np.arange(16)]
    for k, fold_train in enumerate(folds):
        for run in runs[2 * k : 2 * k + 2]:
            seen = set(np.concatenate([b["ids"] for b in run]).tolist())
            # training AND validation (early stopping) batches stay inside the fit's data
            assert seen <= set(fold_train.tolist()), (k, seen - set(fold_train.tolist()))
            assert not seen & set(range(100, 108))


def test_normalisation_statistics_come_from_the_training_split():
    X, y = planted_trials(n_trials=24, n_windows=2, seed=3)
    pipe = make_pipeline(
        make_preprocessing(64.0, h_freq=20.0),
        EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=1, **FAST),
    )
    _fit(pipe, X[:16], y[:16])
    prep = pipe[0]
    std = prep["standardize"]
    ref = ChannelStandardizer().fit(prep[:-1].transform(X[:16]))
    np.testing.assert_allclose(std.mean_, ref.mean_)
    np.testing.assert_allclose(std.scale_, ref.scale_)
    mean, scale = std.mean_.copy(), std.scale_.copy()
    X_other = X[16:] * 50.0 + 3.0
    alone = pipe.predict_proba(X[16:20])
    together = pipe.predict_proba(np.concatenate([X[16:20], X_other]))[:4]
    np.testing.assert_array_equal(alone, together)  # no statistic of the test batch is used
    np.testing.assert_array_equal(std.mean_, mean)
    np.testing.assert_array_equal(std.scale_, scale)
    full = ChannelStandardizer().fit(prep[:-1].transform(np.concatenate([X[:16], X_other])))
    assert not np.allclose(full.scale_, std.scale_)  # the guard can fail

    # inside cross-validation each fold's statistics come from its own training trials
    flat = FunctionTransformer(lambda a: a.reshape(len(a), -1))
    cv_pipe = make_pipeline(make_preprocessing(64.0, h_freq=20.0), flat, LogisticRegression())
    X_cv = X.copy()
    X_cv[12:] *= 10.0  # make the folds' statistics differ
    out = cross_validate(cv_pipe, X_cv, y, cv=KFold(2), return_estimator=True)
    for est, (train, _) in zip(out["estimator"], KFold(2).split(X_cv)):
        prep = est[0]
        ref = ChannelStandardizer().fit(prep[:-1].transform(X_cv[train]))
        np.testing.assert_allclose(prep["standardize"].scale_, ref.scale_)

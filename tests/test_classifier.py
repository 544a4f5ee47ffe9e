import pickle

import numpy as np
import pytest
import torch
from _data import planted_trials
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.pipeline import make_pipeline

from skeegvid import EEGVIDClassifier, TLPPretrainer, calibrate, make_preprocessing
from skeegvid.nn.data import EventCollator, EventDataset
from skeegvid.nn.losses import coordinate_loss
from skeegvid.nn.tlp import TLPDecoder, WindowClassifier

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0)
SMALL_EEGVID = dict(emb_dim=16, n_layers=1, n_heads=2)


def _eegvid(**kw):
    params = dict(FAST, module_kwargs=SMALL_EEGVID, random_state=0)
    params.update(kw)
    return EEGVIDClassifier("eegvid", **params)


def test_coordinate_loss_hand_computation():
    logits = torch.tensor([[0.0, 1.0, 2.0, 0.5, 0.0, -1.0]])
    p = torch.softmax(logits, 1)[0].numpy()
    cells = np.arange(6)
    row_hat, col_hat = (p * (cells // 3)).sum(), (p * (cells % 3)).sum()
    y = 4  # row 1, col 1

    def smooth_l1(a, b):
        d = abs(a - b)
        return 0.5 * d**2 if d < 1 else d - 0.5

    expected = smooth_l1(row_hat, 1) + smooth_l1(col_hat, 1)
    got = coordinate_loss(logits, torch.tensor([y]), (2, 3))
    assert float(got) == pytest.approx(expected, rel=1e-5)
    onehot = torch.full((1, 6), -50.0)
    onehot[0, y] = 50.0
    assert float(coordinate_loss(onehot, torch.tensor([y]), (2, 3))) < 1e-6


def test_eegvid_beats_chance_and_runs_both_stages():
    X, y = planted_trials(n_trials=96, seed=0, strength=1.5)
    clf = _eegvid(max_epochs=12, lr=3e-3).fit(X[:64], y[:64])
    assert clf.stages_ == ["stage1", "stage2"]
    assert len(clf.pretrainer_.history_) >= 1 and len(clf.history_) >= 1
    assert "train_keep" in clf.history_[-1]
    assert clf.score(X[64:], y[64:]) > 0.7
    assert clf.score_windows(X[64:], y[64:]) > 0.6
    proba = clf.predict_proba(X[64:])
    np.testing.assert_allclose(proba.sum(1), 1.0)
    np.testing.assert_array_equal(clf.predict(X[64:]), clf.classes_[proba.argmax(1)])


def test_pretrain_false_runs_one_stage():
    X, y = planted_trials(n_trials=24, seed=1)
    clf = _eegvid(pretrain=False, max_epochs=2).fit(X, y)
    assert clf.stages_ == ["stage2"] and clf.pretrainer_ is None
    assert isinstance(clf.module_, TLPDecoder)


def test_tlp_eegnet_and_plain_eegnet_share_code_path():
    X, y = planted_trials(n_trials=32, seed=2)
    tlp = EEGVIDClassifier("EEGNetv4", max_epochs=2, random_state=0, **FAST).fit(X, y)
    plain = EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=2, random_state=0, **FAST)
    plain.fit(X, y)
    assert isinstance(tlp.module_, WindowClassifier) and isinstance(plain.module_, WindowClassifier)
    assert type(tlp.module_.backbone) is type(plain.module_.backbone)
    assert tlp.stages_ == ["stage1", "stage2"] and plain.stages_ == ["stage2"]
    # the Stage 1 body was transferred; only the original head was re-initialised
    assert all(name.startswith("final_layer") for name in tlp.not_transferred_)


def test_future_window_changes_training_loss_not_predictions():
    X, y = planted_trials(n_trials=16, seed=3)
    clf = _eegvid(max_epochs=1).fit(X, y)
    X2 = X.copy()
    X2[:, :, -64:] += 3.0  # perturb the last window of every trial
    windows = clf.predict_proba_windows(X).reshape(16, 4, -1)
    windows2 = clf.predict_proba_windows(X2).reshape(16, 4, -1)
    # windows before the last never see the future one
    np.testing.assert_allclose(windows[:, :3], windows2[:, :3], rtol=1e-5, atol=1e-6)
    # ... but the keep loss (training only) does
    from skeegvid.nn.objectives import Stage2Criterion

    criterion = Stage2Criterion()
    losses = []
    for data in (X, X2):
        bank = data.reshape(16, 3, 4, 64).transpose(0, 2, 1, 3).reshape(64, 3, 64)
        ds = EventDataset(bank.copy(), np.full(16, 4), y)
        batch, yy = EventCollator(4, include_last=True)([ds[i] for i in range(16)])
        clf.module_.train()
        torch.manual_seed(0)
        losses.append(float(criterion(clf.module_(batch), yy)["keep"]))
    clf.module_.eval()
    assert losses[0] != pytest.approx(losses[1])


def test_grid_classes_and_topk():
    X, y = planted_trials(n_trials=48, n_classes=4, seed=4, strength=2.0)
    clf = _eegvid(grid_shape=(2, 2), max_epochs=2).fit(X, y)
    assert "train_coord" in clf.history_[-1]
    assert clf.top_k_score(X, y, k=4) == 1.0
    assert 0 <= clf.top_k_score(X, y, k=1, level="trial") <= 1
    with pytest.raises(ValueError, match="grid_shape"):
        _eegvid(grid_shape=(2, 3), max_epochs=1).fit(X, y)


@pytest.mark.parametrize("decision", ["trial", "vote", "last"])
def test_trial_decisions(decision):
    X, y = planted_trials(n_trials=16, seed=5)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, decision=decision, max_epochs=1, **FAST).fit(
        X, y
    )
    scores = clf.decision_function(X)
    assert scores.shape == (16,)  # binary: one score per trial, as in scikit-learn
    np.testing.assert_array_equal(clf.predict(X), clf.classes_[(scores > 0).astype(int)])
    np.testing.assert_allclose(clf.predict_proba(X).sum(1), 1.0)


def test_string_labels_clone_pickle():
    X, y = planted_trials(n_trials=16, seed=6)
    labels = np.array(["left_hand", "right_hand"])[y]
    clf = EEGVIDClassifier("EEGNetv4", max_epochs=1, random_state=0, **FAST)
    assert clone(clf).get_params() == clf.get_params()
    clf.fit(X, labels)
    assert set(clf.predict(X)) <= {"left_hand", "right_hand"}
    restored = pickle.loads(pickle.dumps(clf))
    np.testing.assert_array_equal(restored.predict_proba(X), clf.predict_proba(X))
    with pytest.raises(ValueError, match="not seen in fit"):
        clf.score(X, np.array(["up"] * 16))


def test_grid_search_over_pretrain_lambda_cls():
    X, y = planted_trials(n_trials=32, seed=7)
    clf = EEGVIDClassifier(
        "EEGNetv4",
        pretrain=TLPPretrainer("EEGNetv4", max_epochs=1, random_state=0, **FAST),
        max_epochs=1,
        random_state=0,
        **FAST,
    )
    assert "pretrain__lambda_cls" in clf.get_params(deep=True)
    search = GridSearchCV(clf, {"pretrain__lambda_cls": [0.0, 0.1]}, cv=KFold(2))
    search.fit(X, y)
    assert search.best_estimator_.pretrainer_.lambda_cls in (0.0, 0.1)


def test_fitted_pretrainer_is_used_as_is_and_calibrate():
    X, y = planted_trials(n_trials=24, seed=8)
    pre = TLPPretrainer("EEGNetv4", max_epochs=1, random_state=0, **FAST).fit(X, y)
    n_epochs = len(pre.history_)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=pre, max_epochs=1, **FAST).fit(X, y)
    assert clf.stages_ == ["stage2"] and clf.pretrainer_ is pre
    assert len(pre.history_) == n_epochs
    new = calibrate(clf, X[:12], y[:12], max_epochs=1)
    assert new.stages_ == ["stage2"] and new.pretrainer_ is pre
    assert new is not clf


def test_inside_preprocessing_pipeline():
    X, y = planted_trials(n_trials=16, seed=9)
    pipe = make_pipeline(
        make_preprocessing(sfreq=64.0, h_freq=30.0),
        EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=1, **FAST),
    )
    pipe.fit(X.astype(np.float64), y)
    assert pipe.predict(X).shape == (16,)


def test_bad_input_at_predict_time():
    X, y = planted_trials(n_trials=16, seed=10)
    clf = EEGVIDClassifier("EEGNetv4", pretrain=False, max_epochs=1, **FAST).fit(X, y)
    with pytest.raises(ValueError, match="channels"):
        clf.predict(X[:, :2])
    with pytest.raises(ValueError, match="shorter than one window"):
        clf.predict(X[:, :, :32])
    bad = X.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        clf.predict(bad)
    with pytest.raises(ValueError, match="at least 2"):
        EEGVIDClassifier("EEGNetv4", max_epochs=1, **FAST).fit(X, np.zeros(16))


def test_a_fit_validates_windows_splits_and_scales_the_data_once(monkeypatch):
    """The handoff: Stage 1 trains on what the classifier prepared, nothing re-derived."""
    import skeegvid._base as base

    names = ["check_trials", "to_windows", "event_train_val_split", "fit_input_scaling"]
    calls = dict.fromkeys(names, 0)

    def counting(name, func):
        def wrapper(*args, **kwargs):
            calls[name] += 1
            return func(*args, **kwargs)

        return wrapper

    for name in names:
        monkeypatch.setattr(base, name, counting(name, getattr(base, name)))
    X, y = planted_trials(n_trials=16, seed=0)
    clf = EEGVIDClassifier("EEGNetv4", max_epochs=1, random_state=0, **FAST).fit(X, y)
    assert clf.stages_ == ["stage1", "stage2"]
    assert calls == dict.fromkeys(names, 1)

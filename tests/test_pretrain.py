import pickle

import numpy as np
import pytest
import torch
from _data import planted_trials
from sklearn.base import clone
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.pipeline import Pipeline
from skorch.callbacks import Callback
from torch import nn

from skeegvid import EEGNetv4, TLPPretrainer
from skeegvid.nn.data import EventCollator, EventDataset
from skeegvid.nn.intent import IntentTransformer
from skeegvid.nn.objectives import Stage1Criterion
from skeegvid.nn.predictors import make_predictor
from skeegvid.nn.tlp import TLPModule

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0)


class MeanEncoder(nn.Module):
    """Encodes a window as its mean value repeated d times (plus a learnable scale)."""

    def __init__(self, d=8):
        super().__init__()
        self.d = d
        self.scale = nn.Parameter(torch.ones(1))

    def forward(self, x):
        return self.scale * x.mean(dim=(1, 2))[:, None].repeat(1, self.d)


def _stack(d=8, n_outputs=2):
    return TLPModule(
        MeanEncoder(d), IntentTransformer(d, n_outputs, 4, n_heads=2), make_predictor("rope", d)
    )


def _batch(counts, fill=None, seed=0):
    rng = np.random.default_rng(seed)
    bank = rng.standard_normal((sum(counts), 2, 5)).astype(np.float32)
    if fill is not None:
        bank[:] = fill[:, None, None]
    ds = EventDataset(bank, counts, labels=np.arange(len(counts)) % 2)
    return bank, ds


def test_contexts_only_see_their_event():
    counts = [3, 5, 2]
    # every window of event e holds the constant 100 * e + its position
    fill = np.concatenate([100.0 * e + np.arange(n) for e, n in enumerate(counts)])
    _, ds = _batch(counts, fill=fill)
    batch, y = EventCollator(4)([ds[i] for i in range(len(ds))])
    module = _stack().eval()
    out = module(batch)
    hist_events = np.floor(out["history"][..., 0].detach().numpy() / 100)
    target_events = np.floor(out["s_target"][:, 0].numpy() / 100)
    events = batch.event.numpy()
    assert np.all(hist_events == events[:, None])
    assert np.all(target_events == events)
    # the target is the next window of the same event
    np.testing.assert_allclose(
        out["s_target"][:, 0].numpy() - out["s_current"][:, 0].detach().numpy(), 1.0
    )
    assert y.tolist() == [0, 0, 1, 1, 1, 1, 0]


@pytest.mark.parametrize("training", [False, True])
def test_target_window_is_invisible_to_intent_and_predictor(training):
    counts = [4, 4]
    bank, ds = _batch(counts)
    batch, y = EventCollator(4)([ds[0], ds[1]])
    module = _stack()
    module.train(training)
    criterion = Stage1Criterion()
    torch.manual_seed(0)
    out1 = module(batch)
    loss1 = criterion(out1, y)["loss"]
    # window 3 of event 0 is only ever a target (the last window of its event)
    batch.windows[3] += 5.0
    torch.manual_seed(0)
    out2 = module(batch)
    loss2 = criterion(out2, y)["loss"]
    for key in ["c", "aux_logits", "s_hat", "w"]:
        torch.testing.assert_close(out1[key], out2[key])
    assert not torch.allclose(out1["s_target"], out2["s_target"])
    assert abs(float(loss1.detach()) - float(loss2.detach())) > 1e-6


class RecordEMA(Callback):
    def __init__(self):
        self.records = []

    def on_batch_begin(self, net, batch=None, training=None, **kwargs):
        if training:
            self.before = [p.detach().clone() for p in net.module_.target_encoder.parameters()]

    def on_batch_end(self, net, batch=None, training=None, **kwargs):
        if training:
            online = [p.detach().clone() for p in net.module_.encoder.parameters()]
            after = [p.detach().clone() for p in net.module_.target_encoder.parameters()]
            self.records.append((self.before, online, after))


def test_ema_step_after_every_optimizer_step():
    X, y = planted_trials(n_trials=20, seed=1)
    recorder = RecordEMA()
    TLPPretrainer("EEGNetv4", max_epochs=1, callbacks=[recorder], random_state=0, **FAST).fit(X, y)
    assert len(recorder.records) >= 1
    for before, online, after in recorder.records:
        for b, o, a in zip(before, online, after):
            torch.testing.assert_close(a, 0.995 * b + 0.005 * o)


def test_loss_decreases_and_aux_head_beats_chance():
    X, y = planted_trials(n_trials=80, seed=2, strength=1.5)
    pre = TLPPretrainer("EEGNetv4", max_epochs=15, random_state=0, lr=3e-3, **FAST).fit(X, y)
    losses = pre.history_[:, "train_loss"]
    assert losses[-1] < 0.7 * losses[0]
    for term in ["train_latent_mse", "train_latent_cos", "train_cls", "valid_loss"]:
        assert len(pre.history_[:, term]) == len(losses)
    assert max(pre.history_[:, "valid_aux_acc"]) > 0.7


def test_linear_probe_pipeline_beats_chance():
    X, y = planted_trials(n_trials=96, seed=3, strength=1.5)
    pipe = Pipeline(
        [
            (
                "tlppretrainer",
                TLPPretrainer(EEGNetv4, max_epochs=10, random_state=0, lr=3e-3, **FAST),
            ),
            ("clf", LogisticRegression(max_iter=500)),
        ]
    )
    pipe.fit(X[:64], y[:64])
    assert pipe.score(X[64:], y[64:]) > 0.75
    feats = pipe[0].transform(X[64:])
    assert feats.shape == (32, 3 * 16)
    assert pipe[0].transform_windows(X[64:]).shape == (32 * 4, 3 * 16)


def test_transform_is_mean_of_window_features():
    X, y = planted_trials(n_trials=12, seed=4)
    pre = TLPPretrainer("EEGNetv4", max_epochs=1, random_state=0, **FAST).fit(X, y)
    per_window = pre.transform_windows(X).reshape(12, 4, -1)
    np.testing.assert_allclose(pre.transform(X), per_window.mean(1), rtol=1e-5, atol=1e-6)


def test_y_none_requires_lambda_cls_zero():
    X, _ = planted_trials(n_trials=12)
    with pytest.raises(ValueError, match="lambda_cls=0"):
        TLPPretrainer("EEGNetv4", max_epochs=1, **FAST).fit(X)
    pre = TLPPretrainer("EEGNetv4", max_epochs=1, lambda_cls=0, **FAST).fit(X)
    assert pre.classes_.size == 0
    assert "train_cls" not in pre.history_[-1]


def test_string_labels_and_any_module_form():
    X, y = planted_trials(n_trials=12)
    labels = np.array(["left", "right"])[y]
    from braindecode.models import EEGNet

    for module in ["EEGNetv4", EEGNet, EEGNet(n_chans=3, n_outputs=2, n_times=64)]:
        pre = TLPPretrainer(module, max_epochs=1, **FAST).fit(X, labels)
        assert list(pre.classes_) == ["left", "right"]
        assert pre.transform(X).shape == (12, 48)
        assert pre.encoder_ is pre.module_.encoder
        assert pre.target_encoder_ is not pre.encoder_


def test_seeded_fit_is_reproducible_and_pickles():
    X, y = planted_trials(n_trials=16, seed=5)
    a = TLPPretrainer("EEGNetv4", max_epochs=2, random_state=7, **FAST).fit(X, y)
    b = TLPPretrainer("EEGNetv4", max_epochs=2, random_state=7, **FAST).fit(X, y)
    np.testing.assert_array_equal(a.transform(X), b.transform(X))
    restored = pickle.loads(pickle.dumps(a))
    np.testing.assert_array_equal(a.transform(X), restored.transform(X))


def test_clone_and_params():
    pre = TLPPretrainer("EEGNetv4", lambda_cls=0.2)
    params = pre.get_params(deep=True)
    assert params["lambda_cls"] == 0.2 and params["n_history"] == 4
    assert params["ema_decay"] == 0.995 and params["lr"] == 3e-4 and params["predictor"] == "rope"
    assert clone(pre).get_params() == pre.get_params()


def test_defaults_hold():
    pre = TLPPretrainer()
    expected = dict(
        module="eegvid",
        n_history=4,
        predictor="rope",
        lambda_latent=1.0,
        lambda_cos=0.1,
        lambda_cls=0.1,
        ema_decay=0.995,
        lr=3e-4,
        weight_decay=1e-4,
        batch_size=64,
        patience=100,
        val_ratio=0.2,
        device="cpu",
    )
    for key, value in expected.items():
        assert getattr(pre, key) == value, key


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_grid_search_over_lambda_cls(n_jobs):
    X, y = planted_trials(n_trials=32, seed=6)
    pipe = Pipeline(
        [
            ("tlppretrainer", TLPPretrainer(EEGNetv4, max_epochs=1, random_state=0, **FAST)),
            ("clf", LogisticRegression(max_iter=200)),
        ]
    )
    search = GridSearchCV(
        pipe, {"tlppretrainer__lambda_cls": [0, 0.1, 0.2, 0.3]}, cv=KFold(2), n_jobs=n_jobs
    )
    search.fit(X, y)
    assert len(search.cv_results_["mean_test_score"]) == 4
    assert search.best_estimator_.predict(X).shape == (32,)


@pytest.mark.parametrize("predictor", ["rope", "lstm", "gru", "transformer"])
def test_every_predictor_trains(predictor):
    X, y = planted_trials(n_trials=12, seed=7)
    pre = TLPPretrainer("EEGNetv4", predictor=predictor, max_epochs=1, **FAST).fit(X, y)
    assert np.isfinite(pre.history_[-1, "train_loss"])


def test_single_window_trials_raise():
    X, y = planted_trials(n_trials=12, n_windows=1)
    with pytest.raises(ValueError, match="at least 2 windows"):
        TLPPretrainer("EEGNetv4", max_epochs=1, **FAST).fit(X, y)


def test_history_records_latent_diagnostics_and_the_selected_epoch():
    X, y = planted_trials(n_trials=40, seed=4, strength=1.5)
    pre = TLPPretrainer("EEGNetv4", max_epochs=4, patience=2, random_state=0, **FAST).fit(X, y)
    for prefix in ("train", "valid"):
        for term in ("latent_nmse", "online_var", "target_var", "online_pr", "target_pr"):
            values = np.asarray(pre.history_[:, f"{prefix}_{term}"], dtype=float)
            assert len(values) == pre.n_epochs_ and np.all(np.isfinite(values)), term
    # A participation ratio lies between 1 and the latent width (16 here).
    assert np.all(1.0 <= np.asarray(pre.history_[:, "valid_online_pr"]))
    assert np.all(np.asarray(pre.history_[:, "valid_online_pr"]) <= 16.0)
    score = np.asarray(pre.history_[:, "valid_selection"])
    # EarlyStopping(load_best) restored the best selection score (up to its 1e-4 threshold).
    assert 1 <= pre.selected_epoch_ <= pre.n_epochs_
    assert score[pre.selected_epoch_ - 1] <= score.min() * (1 + 1e-3)


def test_participation_ratio_detects_collapse():
    from skeegvid.nn.diagnostics import participation_ratio

    torch.manual_seed(0)
    spread = torch.randn(64, 8)
    collapsed = torch.randn(64, 1) * torch.ones(1, 8) + 1e-4 * torch.randn(64, 8)
    assert participation_ratio(spread) > 6.0
    assert participation_ratio(collapsed) < 1.1

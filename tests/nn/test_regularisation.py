"""Regularisation options of the EEG-VID stack (issue 34): each off by default.

Label smoothing of both stages' CE, dropout before the intent branch's
auxiliary head, the Stage 1 selection rule that sees the validation CE rise,
braindecode augmentation of training windows, and the callback that reaches
the criteria's options from an estimator.
"""

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from _data import planted_trials
from skorch.callbacks import Callback
from skorch.history import History

from skeegvid import TLPPretrainer
from skeegvid.callbacks import CriterionOptions, SelectionScore
from skeegvid.nn.augment import AugmentBatches, AugmentedCollator, augment_batch
from skeegvid.nn.data import EventCollator, EventDataset
from skeegvid.nn.intent import IntentTransformer
from skeegvid.nn.objectives import Stage1Criterion, Stage2Criterion

augmentation = pytest.importorskip("braindecode.augmentation")


def _logits(seed=0, n=12, k=3):
    gen = torch.Generator().manual_seed(seed)
    return torch.randn(n, k, generator=gen) * 3, torch.arange(n) % k


# -- label smoothing -----------------------------------------------------------------
def test_stage2_label_smoothing_trains_smoothed_and_validates_plain():
    logits, y = _logits()
    plain, smooth = Stage2Criterion(), Stage2Criterion(label_smoothing=0.2)
    out = {"logits": logits}
    ce = F.cross_entropy(logits, y)
    expected = F.cross_entropy(logits, y, label_smoothing=0.2)
    assert torch.equal(plain(out, y)["loss"], ce)  # the default is the plain CE
    terms = smooth.train()(out, y)
    torch.testing.assert_close(terms["loss"], expected)
    assert not torch.allclose(terms["loss"], ce)
    torch.testing.assert_close(terms["ce"], ce)  # the logged term stays the plain CE
    torch.testing.assert_close(smooth.eval()(out, y)["loss"], ce)  # validation loss: plain


def test_stage1_label_smoothing_applies_to_the_weak_guidance_only():
    logits, y = _logits(n=8, k=2)
    gen = torch.Generator().manual_seed(1)
    s_hat, s_target = torch.randn(8, 4, generator=gen), torch.randn(8, 4, generator=gen)
    out = {"s_hat": s_hat, "s_target": s_target, "aux_logits": logits}
    plain = Stage1Criterion(lambda_cls=0.5)(out, y)
    smooth = Stage1Criterion(lambda_cls=0.5, label_smoothing=0.3).train()(out, y)
    shift = 0.5 * (F.cross_entropy(logits, y, label_smoothing=0.3) - F.cross_entropy(logits, y))
    torch.testing.assert_close(smooth["loss"] - plain["loss"], shift)
    torch.testing.assert_close(smooth["cls"], plain["cls"])


@pytest.mark.parametrize("bad", [-0.1, 1.0])
def test_label_smoothing_out_of_range_is_refused(bad):
    with pytest.raises(ValueError, match="label_smoothing"):
        Stage2Criterion(label_smoothing=bad)
    with pytest.raises(ValueError, match="label_smoothing"):
        Stage1Criterion(label_smoothing=bad)


# -- the Stage 1 selection rule --------------------------------------------------------
def test_selection_rule_defaults_to_the_objective_and_can_see_the_cls_rise():
    terms = {"latent_nmse": 0.5, "latent_cos": 0.2, "cls": 0.75, "start_cls": 0.70}
    default = Stage1Criterion(lambda_cls=0.1).selection_score(terms)
    assert default == pytest.approx(0.5 + 0.1 * 0.2 + 0.1 * 0.75)
    weighted = Stage1Criterion(lambda_cls=0.1, selection_cls_weight=1.0)
    assert weighted.selection_score(terms) == pytest.approx(0.5 + 0.02 + 0.75)
    rise = Stage1Criterion(lambda_cls=0.1, selection_cls_rise=10.0)
    assert rise.selection_score(terms) == pytest.approx(default + 10.0 * 0.05)
    fall = dict(terms, cls=0.6)  # a falling CE is never penalised
    assert rise.selection_score(fall) == pytest.approx(
        Stage1Criterion(lambda_cls=0.1).selection_score(fall)
    )


class _Net:
    def __init__(self):
        self.history = History()


def test_selection_score_callback_passes_the_first_epochs_terms():
    net, seen = _Net(), []
    cb = SelectionScore(lambda t: seen.append(dict(t)) or 0.0, ["cls"], prefix="valid")
    for value in (0.7, 0.9):
        net.history.new_epoch()
        net.history.record("valid_cls", value)
        cb.on_epoch_end(net)
    assert seen == [{"cls": 0.7, "start_cls": 0.7}, {"cls": 0.9, "start_cls": 0.7}]
    # the rule on this history: the second epoch pays for its rise
    rule = Stage1Criterion(lambda_cls=0.0, selection_cls_rise=1.0).selection_score
    assert [rule(t) for t in seen] == pytest.approx([0.0, 0.2])


# -- intent dropout ----------------------------------------------------------------------
def test_aux_dropout_regularises_the_head_only():
    torch.manual_seed(0)
    base = IntentTransformer(16, 3, 4, dropout=0.0)
    torch.manual_seed(0)
    drop = IntentTransformer(16, 3, 4, dropout=0.0, aux_dropout=0.5)
    assert "aux_dropout" not in dict(base.named_modules())  # the paper's module tree
    assert base.state_dict().keys() == drop.state_dict().keys()
    history = torch.randn(5, 4, 16)
    c0, a0 = base.train()(history)
    c1, a1 = drop.train()(history)
    torch.testing.assert_close(c0, c1)  # c, which the predictor and decoder use, is untouched
    assert not torch.allclose(a0, a1)
    torch.testing.assert_close(drop.eval()(history)[1], base.eval()(history)[1])
    with pytest.raises(ValueError, match="aux_dropout"):
        IntentTransformer(16, 3, 4, aux_dropout=1.0)


# -- augmentation ------------------------------------------------------------------------
def _batch(n_events=3, n_windows=3, window=128):
    t = np.arange(n_windows * window) / 128.0
    sig = np.sin(2 * np.pi * 10.0 * t)  # a planted 10 Hz on channel 0
    X = np.stack([np.stack([sig, 0.1 * sig]) for _ in range(n_events)]).astype(np.float32)
    bank = X.reshape(n_events, 2, n_windows, window).transpose(0, 2, 1, 3).reshape(-1, 2, window)
    ds = EventDataset(bank, np.full(n_events, n_windows), np.arange(n_events) % 2)
    collate = EventCollator(n_history=2)
    return collate([ds[i] for i in range(n_events)]), collate, ds


def test_ft_surrogate_keeps_the_planted_spectrum_and_changes_the_waveform():
    (batch, labels), _, _ = _batch()
    tf = augmentation.FTSurrogate(probability=1.0, random_state=0)
    from skeegvid.nn.augment import compose_transforms

    out = augment_batch(batch, compose_transforms([tf]))
    assert out.windows.shape == batch.windows.shape
    assert not torch.allclose(out.windows, batch.windows, atol=1e-3)
    power = lambda w: torch.fft.rfft(w, dim=-1).abs()  # noqa: E731
    torch.testing.assert_close(power(out.windows), power(batch.windows), atol=1e-3, rtol=1e-3)
    for name in ("history", "current", "target", "event"):  # contexts are untouched
        assert torch.equal(getattr(out, name), getattr(batch, name))
    assert batch.windows.abs().max() > 0.9  # the input batch is not modified


def test_probability_zero_is_the_identity():
    (batch, _), _, _ = _batch()
    from skeegvid.nn.augment import compose_transforms

    apply = compose_transforms(augmentation.ChannelsDropout(probability=0.0, p_drop=1.0))
    assert torch.equal(augment_batch(batch, apply).windows, batch.windows)


def test_augmented_collator_wraps_the_collate_step():
    (batch, labels), collate, ds = _batch()
    wrapped = AugmentedCollator(
        collate, [augmentation.ChannelsDropout(probability=1.0, p_drop=1.0, random_state=0)]
    )
    out, out_labels = wrapped([ds[i] for i in range(len(ds))])
    assert torch.equal(out_labels, labels)
    # every channel dropped (braindecode's mask is a steep sigmoid: near 0, not exactly 0)
    assert out.windows.abs().max() < 1e-2 * batch.windows.abs().max()


def test_augment_batches_callback_touches_training_batches_only():
    drop_all = augmentation.ChannelsDropout(probability=1.0, p_drop=1.0, random_state=0)
    cb = AugmentBatches(drop_all).initialize()
    (batch, labels), _, _ = _batch()
    before = batch.windows.clone()
    cb.on_batch_begin(None, batch=(batch, labels), training=False)
    assert torch.equal(batch.windows, before)
    cb.on_batch_begin(None, batch=(batch, labels), training=True)
    assert batch.windows.abs().max() < 1e-2 * before.abs().max()


def test_bad_transforms_are_refused():
    with pytest.raises(TypeError, match="Transform"):
        AugmentBatches([lambda x: x]).initialize()
    with pytest.raises(ValueError, match="Mixup"):
        AugmentBatches([augmentation.Mixup(alpha=0.5)]).initialize()
    with pytest.raises(ValueError, match="empty"):
        AugmentBatches([]).initialize()


# -- reaching the criterion from an estimator ------------------------------------------
FAST = dict(window_size=64, latent_dim=16, batch_size=32, max_epochs=3, patience=5, verbose=0)


def test_criterion_options_reach_a_fit_and_its_selection_score():
    X, y = planted_trials(n_trials=24, n_windows=3, window=64, seed=0)
    # random_state=None: the default path; the options must still be applied
    opts = CriterionOptions(label_smoothing=0.1, selection_cls_weight=5.0)
    pre = TLPPretrainer("EEGNetv4", callbacks=[opts], **FAST).fit(X, y)
    row = pre.history_[-1]
    expected = Stage1Criterion(lambda_cls=0.1, selection_cls_weight=5.0).selection_score(
        {k[len("valid_") :]: v for k, v in row.items() if k.startswith("valid_")}
    )
    assert row["valid_selection"] == pytest.approx(expected)
    with pytest.raises(ValueError, match="no option"):
        TLPPretrainer("EEGNetv4", callbacks=[CriterionOptions(smoothing=0.1)], **FAST).fit(X, y)


class _Spy(Callback):
    """Record each window's and channel's largest amplitude in the batches a network gets."""

    def on_train_begin(self, net, **kwargs):
        self.seen = {True: [], False: []}

    def on_batch_begin(self, net, batch=None, training=None, **kwargs):
        self.seen[training].append(batch[0].windows.abs().amax(dim=-1).flatten())


def test_augment_batches_reaches_the_training_batches_of_a_fit():
    X, y = planted_trials(n_trials=24, n_windows=3, window=64, seed=0)
    spy = _Spy()
    drop_all = augmentation.ChannelsDropout(probability=1.0, p_drop=1.0, random_state=0)
    params = dict(FAST, max_epochs=1)
    TLPPretrainer("EEGNetv4", callbacks=[AugmentBatches(drop_all), spy], **params).fit(X, y)
    train, valid = torch.cat(spy.seen[True]), torch.cat(spy.seen[False])
    # validation: intact; training: channels dropped. braindecode's mask is a steep sigmoid
    # of a uniform draw, so a channel whose draw is within ~0.01 of 1 keeps some amplitude
    assert valid.min() > 0.1
    assert (train < 1e-2 * valid.min()).float().mean() > 0.9


def test_augmented_fit_is_reproducible_with_the_estimators_seed():
    # transforms without their own random_state draw from numpy's global generator,
    # which the estimator seeds from its random_state
    X, y = planted_trials(n_trials=24, n_windows=3, window=64, seed=0)

    def fit():
        tf = augmentation.FTSurrogate(probability=0.5)
        params = dict(FAST, max_epochs=1, random_state=0)
        return TLPPretrainer("EEGNetv4", callbacks=[AugmentBatches(tf)], **params).fit(X, y)

    a, b = fit(), fit()
    assert a.history_[-1]["train_loss"] == b.history_[-1]["train_loss"]
    plain = TLPPretrainer("EEGNetv4", **dict(FAST, max_epochs=1, random_state=0)).fit(X, y)
    assert plain.history_[-1]["train_loss"] != a.history_[-1]["train_loss"]


def test_transforms_by_name_build_the_same_augmentation_and_save_safely(tmp_path):
    from skeegvid import EEGVIDClassifier
    from skeegvid.nn.augment import compose_transforms
    from skeegvid.persistence import load, save

    (batch, _), _, _ = _batch()
    spec = [("FTSurrogate", {"probability": 1.0, "random_state": 3})]
    by_name = augment_batch(batch, compose_transforms(spec)).windows
    instance = augmentation.FTSurrogate(probability=1.0, random_state=3)
    torch.testing.assert_close(by_name, augment_batch(batch, compose_transforms(instance)).windows)
    est = EEGVIDClassifier("EEGNetv4", callbacks=[AugmentBatches(spec)])
    restored = load(save(est, tmp_path / "aug"))
    assert restored.get_params()["callbacks"][0].transforms == spec
    with pytest.raises(ValueError, match="no transform"):
        compose_transforms([("NoSuchTransform", {})])

"""Discriminative fine-tuning: the Stage 1 parts learn at ``pretrained_lr_scale * lr``."""

import numpy as np
import pytest
from _data import planted_trials
from _recorders import TrainBegin

from skeegvid import EEGVIDClassifier

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, random_state=0)
SMALL_EEGVID = dict(emb_dim=16, n_layers=1, n_heads=2)


def _weights(module, prefix: str) -> dict:
    # parameters only: normalisation statistics move in training whatever the rate
    return {k: v.detach().clone() for k, v in module.named_parameters() if k.startswith(prefix)}


def _moved(before: dict, after: dict) -> float:
    return max(float((after[k].float() - v.float()).abs().max()) for k, v in before.items())


@pytest.mark.parametrize("module", ["eegvid", "EEGNet"])
def test_the_pretrained_parts_get_their_own_rate(module):
    X, y = planted_trials(n_trials=32, seed=0)
    rates = TrainBegin()
    kw = {"module_kwargs": SMALL_EEGVID} if module == "eegvid" else {}
    clf = EEGVIDClassifier(
        module, max_epochs=1, lr=1e-3, pretrained_lr_scale=0.1, callbacks=[rates], **FAST, **kw
    ).fit(X, y)
    if module == "eegvid":
        fresh = {n for n in rates.rates_ if not n.startswith("tlp.")}
    else:
        fresh = {f"backbone.{n}" for n in clf.not_transferred_}
    assert fresh and len(fresh) < len(rates.rates_)
    for name, lr in rates.rates_.items():
        assert lr == pytest.approx(1e-3 if name in fresh else 1e-4), name
    assert rates.n_groups_ <= 8  # a few groups, not one per tensor


def test_one_rate_by_default_and_without_stage_1():
    X, y = planted_trials(n_trials=32, seed=0)
    for params in ({}, {"pretrain": False, "pretrained_lr_scale": 0.1}):
        rates = TrainBegin()
        EEGVIDClassifier("EEGNet", max_epochs=1, lr=1e-3, callbacks=[rates], **FAST, **params).fit(
            X, y
        )
        assert list(set(rates.rates_.values())) == [pytest.approx(1e-3)]


def test_a_tiny_scale_keeps_the_stage_1_encoder():
    X, y = planted_trials(n_trials=48, seed=1, strength=1.5)
    moved = {}
    for scale in (1e-6, 1.0):
        clf = EEGVIDClassifier(
            "eegvid", max_epochs=3, patience=10, lr=3e-3, pretrained_lr_scale=scale,
            module_kwargs=SMALL_EEGVID, **FAST,
        ).fit(X, y)  # fmt: skip
        before = _weights(clf.pretrainer_.module_, "encoder.")
        after = {k[len("tlp.") :]: v for k, v in _weights(clf.module_, "tlp.encoder.").items()}
        moved[scale] = _moved(before, after)
    assert moved[1e-6] < 1e-4 < moved[1.0]
    assert np.isfinite(list(moved.values())).all()


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan")])
def test_a_non_positive_scale_is_refused(scale):
    X, y = planted_trials(n_trials=16, seed=0)
    clf = EEGVIDClassifier("EEGNet", max_epochs=1, pretrained_lr_scale=scale, **FAST)
    with pytest.raises(ValueError, match="pretrained_lr_scale must be positive"):
        clf.fit(X, y)

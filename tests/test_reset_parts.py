"""``reset_parts``: Stage 2 starts chosen parts of the Stage 1 stack afresh."""

import numpy as np
import pytest
import torch
from _data import planted_trials
from _recorders import TrainBegin

from skeegvid import EEGVIDClassifier
from skeegvid.persistence import load, save

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0, random_state=0)
SMALL_EEGVID = dict(emb_dim=16, n_layers=1, n_heads=2)


def _fit(reset_parts, **params):
    X, y = planted_trials(n_trials=32, seed=0)
    start = TrainBegin()
    clf = EEGVIDClassifier(
        "eegvid", max_epochs=1, lr=1e-3, reset_parts=reset_parts, callbacks=[start],
        module_kwargs=SMALL_EEGVID, **FAST, **params,
    ).fit(X, y)  # fmt: skip
    return clf, start


def _same_as_stage1(clf, start, part: str) -> bool:
    stage1 = dict(clf.pretrainer_.module_.named_parameters())
    names = [k for k in start.weights_ if k.startswith(f"tlp.{part}.")]
    assert names, part
    return all(torch.equal(start.weights_[k], stage1[k[len("tlp.") :]]) for k in names)


@pytest.mark.parametrize(
    "reset_parts", [(), ("intent",), ["predictor"], ("intent", "predictor"), "intent"]
)
def test_stage_2_starts_the_reset_parts_afresh_and_transfers_the_rest(reset_parts):
    clf, start = _fit(reset_parts)
    reset = {reset_parts} if isinstance(reset_parts, str) else set(reset_parts)
    assert _same_as_stage1(clf, start, "encoder")  # the encoder always transfers
    for part in ("intent", "predictor"):
        assert _same_as_stage1(clf, start, part) == (part not in reset), part


def test_reset_parts_keep_the_full_rate_under_discriminative_fine_tuning():
    clf, start = _fit(("intent",), pretrained_lr_scale=0.1)
    for name, lr in start.rates_.items():
        pretrained = name.startswith("tlp.") and not name.startswith("tlp.intent.")
        assert lr == pytest.approx(1e-4 if pretrained else 1e-3), name


def test_an_unknown_part_is_refused_before_any_training():
    X, y = planted_trials(n_trials=16, seed=0)
    clf = EEGVIDClassifier("eegvid", reset_parts=("encoder",), **FAST)
    with pytest.raises(ValueError, match="reset_parts may hold"):
        clf.fit(X, y)
    assert not hasattr(clf, "pretrainer_")  # no Stage 1 ran


def test_a_reset_model_learns_and_round_trips(tmp_path):
    X, y = planted_trials(n_trials=48, seed=1, strength=1.5)
    clf = EEGVIDClassifier(
        "eegvid", max_epochs=6, patience=10, lr=3e-3, reset_parts=("intent",),
        module_kwargs=SMALL_EEGVID, **FAST,
    ).fit(X, y)  # fmt: skip
    assert clf.score(X, y) > 0.75  # two classes: chance is 0.5
    save(clf, tmp_path / "model")
    again = load(tmp_path / "model")
    assert tuple(again.reset_parts) == ("intent",)
    np.testing.assert_allclose(again.predict_proba(X), clf.predict_proba(X), atol=1e-6)

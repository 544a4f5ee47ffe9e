"""Stage 1 checkpoint selection and collapse prevention.

Measured on pooled BCI IV-2b with the study's objective (raw EMA targets, no
anti-collapse term, early stopping on the raw validation loss): the EMA
target's variance grows from ~0.02 to ~2 over training, so the raw error
rises while the predictions improve, and early stopping restored epoch 1 for
every backbone. These tests rebuild that trap on planted data and check that
the library's rule does not fall into it, and that the new terms do what
they claim.
"""

import numpy as np
import pytest
import torch
from _data import planted_trials
from skorch.callbacks import Callback

from skeegvid import EEGVIDClassifier, TLPPretrainer
from skeegvid.nn.losses import decorrelation_loss, normalize_targets, variance_loss
from skeegvid.nn.objectives import Stage1Criterion

FAST = dict(window_size=64, latent_dim=16, batch_size=32, verbose=0)
#: The study's objective and rule.
STUDY = dict(target_norm=None, lambda_var=0.0, lambda_cov=0.0)


class GrowingTargetScale(Callback):
    """Multiply the EMA target latents by ``factor ** (epoch - 1)``: the measured drift, sped up."""

    def __init__(self, factor: float = 10.0):
        self.factor = factor

    def on_train_begin(self, net, **kwargs):
        self.scale = [1.0]
        net.module_.target_encoder.register_forward_hook(lambda m, i, out: out * self.scale[0])

    def on_epoch_begin(self, net, **kwargs):
        self.scale[0] = self.factor ** len(net.history[:-1])


def _fit(selection, **params):
    X, y = planted_trials(n_trials=64, seed=11, strength=1.5)
    return TLPPretrainer(
        "EEGNetv4",
        max_epochs=6,
        patience=None,
        lr=3e-3,
        selection=selection,
        random_state=0,
        callbacks=[GrowingTargetScale()],
        **FAST,
        **params,
    ).fit(X, y)


def _best(pre, key):
    return int(np.nanargmin(np.asarray(pre.history_[:, key], dtype=float))) + 1


def test_raw_loss_falls_into_the_growing_scale_trap():
    # The study's rule: the raw loss tracks the target's scale, so epoch 1 looks best.
    pre = _fit("loss", **STUDY)
    assert _best(pre, "valid_loss") == 1
    target_var = np.asarray(pre.history_[:, "valid_target_var"])
    assert target_var[-1] > 100 * target_var[0]


@pytest.mark.parametrize("target_norm", [None, "layer"])
def test_selection_score_is_not_fooled_by_the_target_scale(target_norm):
    pre = _fit("score", **{**STUDY, "target_norm": target_norm})
    # The score is what early stopping watched, and it prefers a later epoch.
    assert _best(pre, "valid_selection") > 1
    # The aux head is better at the chosen epoch than at epoch 1 (later epochs ARE better).
    acc = np.asarray(pre.history_[:, "valid_aux_acc"])
    assert acc[_best(pre, "valid_selection") - 1] >= acc[0]


def test_layer_normalised_targets_remove_the_drift_from_the_raw_loss():
    pre = _fit("loss", target_norm="layer", lambda_var=0.0, lambda_cov=0.0)
    # LayerNorm undoes any target scale: the raw loss no longer peaks at epoch 1.
    assert _best(pre, "valid_loss") > 1
    target_var = np.asarray(pre.history_[:, "valid_target_var"])
    assert target_var.max() <= 1.0 + 1e-4


def test_defaults_are_the_study_objective_with_the_scale_free_rule():
    pre = TLPPretrainer()
    assert (pre.target_norm, pre.lambda_var, pre.lambda_cov) == (None, 0.0, 0.0)
    assert pre.selection == "score" and pre.heads == "auto"


def test_restored_epoch_is_the_best_selection_score():
    X, y = planted_trials(n_trials=48, seed=4, strength=1.5)
    pre = TLPPretrainer("EEGNetv4", max_epochs=6, patience=2, random_state=0, **FAST).fit(X, y)
    score = np.asarray(pre.history_[:, "valid_selection"])
    # EarlyStopping(load_best) restored its best epoch (up to its 1e-4 threshold).
    assert score[pre.selected_epoch_ - 1] <= score.min() * (1 + 1e-3)
    for term in ("latent_var", "latent_cov", "cls", "latent_nmse", "online_pr", "target_pr"):
        assert np.isfinite(np.asarray(pre.history_[:, f"valid_{term}"], dtype=float)).all(), term


def test_selection_score_formula():
    crit = Stage1Criterion(lambda_latent=1.0, lambda_cos=0.1, lambda_cls=0.2, lambda_var=0.5)
    terms = {"latent_nmse": 0.4, "latent_cos": 0.3, "cls": 0.6, "latent_var": 0.2, "latent_mse": 9}
    # The raw MSE (9) is not part of it; the scale-free error is.
    assert crit.selection_score(terms) == pytest.approx(0.4 + 0.03 + 0.12 + 0.1)


# -- the anti-collapse terms ------------------------------------------------------------
def test_variance_loss_is_zero_when_spread_and_grows_with_collapse():
    torch.manual_seed(0)
    spread = 3 * torch.randn(256, 8)
    assert variance_loss(spread) == 0
    assert variance_loss(0.01 * spread) > 0.9


def test_decorrelation_loss_sees_rank_one_collapse_at_any_scale():
    torch.manual_seed(0)
    independent = torch.randn(2048, 8)
    rank_one = torch.randn(2048, 1) * torch.ones(1, 8)
    assert decorrelation_loss(independent) < 0.01
    assert decorrelation_loss(rank_one) > 0.99
    assert decorrelation_loss(1e3 * rank_one) == pytest.approx(1.0, abs=1e-3)


def test_normalize_targets_fixes_their_scale():
    t = torch.randn(16, 8)
    assert torch.allclose(
        normalize_targets(t, "layer"), normalize_targets(50 * t, "layer"), atol=1e-3
    )
    assert normalize_targets(t, None) is t
    with pytest.raises(ValueError, match="target_norm"):
        normalize_targets(t, "batch")


def test_anti_collapse_terms_keep_latents_spread():
    # The study's objective lets the latents collapse on this data; the variance and
    # decorrelation terms (opt-in) keep the online latents spread on the same data.
    X, y = planted_trials(n_trials=48, seed=5, strength=1.5)
    prs = {}
    spread = dict(target_norm="layer", lambda_var=1.0, lambda_cov=1.0)
    for name, params in {"study": STUDY, "default": spread}.items():
        pre = TLPPretrainer(
            "EEGNetv4", max_epochs=8, patience=None, lr=3e-3, random_state=0, **FAST, **params
        ).fit(X, y)
        prs[name] = np.asarray(pre.history_[:, "valid_online_pr"])
        hinge = np.asarray(pre.history_[:, "valid_latent_var"])
    # Measured: the study's objective falls from PR 3.3 to 1.4; the default stays near 3.
    assert prs["study"][-1] < 0.6 * prs["study"].max()
    assert prs["default"][-1] > 0.8 * prs["default"].max()
    assert prs["default"][-1] > 1.5 * prs["study"][-1]
    assert hinge[-1] < hinge[0]  # the variance hinge is being satisfied


def test_bad_objective_parameters_raise():
    X, y = planted_trials(n_trials=12)
    for params, match in [
        ({"target_norm": "batch"}, "target_norm"),
        ({"selection": "best"}, "selection"),
        ({"heads": "huge"}, "heads"),
        ({"lambda_var": -1}, "lambda_var"),
    ]:
        with pytest.raises(ValueError, match=match):
            TLPPretrainer("EEGNetv4", max_epochs=1, **FAST, **params).fit(X, y)


# -- heads and the plain arm ------------------------------------------------------------
def test_heads_are_light_for_braindecode_backbones_and_full_for_eegvid():
    X, y = planted_trials(n_trials=12)
    light = TLPPretrainer("EEGNetv4", max_epochs=1, **FAST).fit(X, y)
    assert len(light.intent_.transformer.layers) == 1
    assert len(light.predictor_.blocks) == 1
    full = TLPPretrainer("EEGNetv4", heads="full", max_epochs=1, **FAST).fit(X, y)
    assert len(full.intent_.transformer.layers) == 2
    from skeegvid.nn.encoder import EEGVIDEncoder
    from skeegvid.nn.heads import head_kwargs

    intent, predictor = head_kwargs(
        "auto", backbone_class=EEGVIDEncoder, latent_dim=16, predictor="rope"
    )
    assert intent == predictor == {}  # the EEG-VID stack keeps the full heads


def test_plain_eegvid_arm_is_supervised_only():
    X, y = planted_trials(n_trials=24, seed=3)
    clf = EEGVIDClassifier("eegvid", pretrain=False, max_epochs=2, random_state=0, **FAST)
    clf.fit(X, y)
    assert clf.stages_ == ["stage2"]
    assert "train_keep" not in clf.history_[-1]
    target = clf.module_.tlp.target_encoder.state_dict()
    online = clf.module_.tlp.encoder.state_dict()
    # The EMA target was never updated: it still equals the initial weights, not the
    # trained online encoder.
    assert any(not torch.equal(target[k], online[k]) for k in target)
    assert clf.module_.keep is False
    # With Stage 1 the keep term and the EMA come back.
    tlp = EEGVIDClassifier("eegvid", max_epochs=1, random_state=0, **FAST).fit(X, y)
    assert "train_keep" in tlp.history_[-1] and tlp.module_.keep is True


# -- real data (run on purpose: pytest -m realdata) ----------------------------------------
def _bciciv2b_available() -> bool:
    from skeegvid.config import data_dir

    try:
        data_dir(subfolder="bciciv2b")
    except FileNotFoundError:
        return False
    return True


@pytest.mark.realdata
def test_real_2b_selection_skips_the_early_raw_loss_epoch_and_latents_stay_spread():
    # Pooled 2b, subjects 1-4, EEGNet: the raw loss is lowest within the first epochs while the
    # EMA target's variance grows; the scale-free score restores a later epoch, where the aux
    # head beats chance and the latents have not collapsed (measured on all nine subjects:
    # raw-loss epoch 3, score epoch 28, PR 3.7-4.5 from epoch 4 on).
    if not _bciciv2b_available():
        pytest.skip("BCI IV-2b export (SKEEGVID_DATA or ../shared/data) absent")
    from skeegvid import make_preprocessing
    from skeegvid.datasets import load_bciciv2b

    X, y, _ = load_bciciv2b(subjects=[1, 2, 3, 4], sessions=["01T", "02T", "03T"])
    X = make_preprocessing(250.0).fit_transform(X)
    pre = TLPPretrainer(
        "EEGNetv4", sfreq=250, lr=1e-3, max_epochs=12, patience=None, random_state=0, verbose=0
    ).fit(X, y)
    raw = int(np.argmin(pre.history_[:, "valid_loss"])) + 1
    score = _best(pre, "valid_selection")
    target_var = np.asarray(pre.history_[:, "valid_target_var"])
    assert target_var[-1] > 10 * target_var[0]  # the drift that fools the raw loss
    assert score > raw
    pr = np.asarray(pre.history_[:, "valid_online_pr"])
    assert pr[3:].min() > 2.0  # no collapse after the first epochs
    aux = np.asarray(pre.history_[:, "valid_aux_acc"])
    assert aux[score - 1] > 0.55

"""Tests for the EEG-VID encoder (SPEC §4)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from skeegvid.nn.encoder import (
    DESCRIPTOR_NAMES,
    EEGVIDEncoder,
    n_statistical_features,
    statistical_descriptors,
    statistical_features,
)

SMALL = dict(latent_dim=16, emb_dim=16, n_heads=2, n_layers=1)


@pytest.mark.parametrize(
    ("n_chans", "n_times", "sfreq"), [(3, 250, 250.0), (4, 256, 256.0), (22, 250, None)]
)
def test_shapes(n_chans, n_times, sfreq):
    torch.manual_seed(0)
    model = EEGVIDEncoder(n_outputs=3, n_chans=n_chans, n_times=n_times, sfreq=sfreq)
    x = torch.randn(3, n_chans, n_times)
    logits = model(x)
    assert logits.shape == (3, 3)
    s = model.features(x)
    assert s.shape == (3, model.latent_dim) == (3, 128)
    assert torch.isfinite(s).all()
    # forward is exactly final_layer on the latent state
    model.eval()
    torch.testing.assert_close(model(x), model.final_layer(model.features(x)))
    assert model.temporal_tokens(x).shape == (3, n_times // model.pool, model.emb_dim)
    assert EEGVIDEncoder.provides_latent is True


def test_gradients_reach_both_branches():
    torch.manual_seed(0)
    model = EEGVIDEncoder(n_outputs=2, n_chans=3, n_times=64, **SMALL)
    model(torch.randn(4, 3, 64)).sum().backward()
    assert model.temporal_convs[0].weight.grad.abs().sum() > 0
    assert model.stat_mlp[1].weight.grad.abs().sum() > 0


def _np_reference(x: np.ndarray) -> dict[str, np.ndarray]:
    d = np.diff(x, axis=-1)
    return {
        "mean": x.mean(-1),
        "std": x.std(-1),
        "rms": np.sqrt((x**2).mean(-1)),
        "mean_abs": np.abs(x).mean(-1),
        "diff_std": d.std(-1),
        "line_length": np.abs(d).mean(-1),
    }


def test_descriptors_match_numpy(rng):
    x = rng.normal(size=(3, 4, 100)) * np.array([1.0, 2.0, 0.5, 3.0])[:, None] + 0.7
    x[:, 1] = 2.0 * x[:, 0] + 0.25 * x[:, 1]  # planted correlation
    desc = statistical_descriptors(torch.as_tensor(x), sfreq=100.0, n_bins=5)
    ref = _np_reference(x)
    for name in DESCRIPTOR_NAMES:
        np.testing.assert_allclose(desc[name].numpy(), ref[name], rtol=1e-6, err_msg=name)
    iu = np.triu_indices(4, k=1)
    corr_ref = np.stack([np.corrcoef(w)[iu] for w in x])
    np.testing.assert_allclose(desc["corr"].numpy(), corr_ref, rtol=1e-5, atol=1e-7)
    assert desc["corr"][:, 0].min() > 0.9  # the planted pair (0, 1)


def test_log_power_bins_match_numpy(rng):
    sfreq, n_times, n_bins = 100.0, 200, 4
    x = rng.normal(size=(2, 3, n_times))
    t = np.arange(n_times) / sfreq
    x[:, 2] += 5 * np.sin(2 * np.pi * 10.0 * t)  # 10 Hz lies in the first bin [0.5, 11.6)
    desc = statistical_descriptors(torch.as_tensor(x), sfreq=sfreq, n_bins=n_bins)
    power = np.abs(np.fft.rfft(x, axis=-1)) ** 2 / n_times
    freqs = np.fft.rfftfreq(n_times, 1 / sfreq)
    edges = np.linspace(0.5, 45.0, n_bins + 1)
    ref = np.empty((2, 3, n_bins))
    for b in range(n_bins):
        upper = freqs <= edges[b + 1] if b == n_bins - 1 else freqs < edges[b + 1]
        ref[..., b] = power[..., (freqs >= edges[b]) & upper].mean(-1)
    np.testing.assert_allclose(desc["log_power"].numpy(), np.log(ref + 1e-10), rtol=1e-6)
    lp = desc["log_power"].numpy()
    assert (lp[:, 2, 0] > lp[:, :2, 0].max() + 2).all()


def test_log_power_without_sfreq_uses_equal_rfft_bins(rng):
    x = rng.normal(size=(2, 2, 64))
    desc = statistical_descriptors(torch.as_tensor(x), sfreq=None, n_bins=4)
    power = np.abs(np.fft.rfft(x, axis=-1)) ** 2 / 64  # 33 frequencies, DC excluded
    idx = np.arange(33)
    edges = np.linspace(1, 33, 5)
    ref = np.stack(
        [
            power[
                ..., (idx >= edges[b]) & ((idx <= edges[b + 1]) if b == 3 else (idx < edges[b + 1]))
            ].mean(-1)
            for b in range(4)
        ],
        axis=-1,
    )
    np.testing.assert_allclose(desc["log_power"].numpy(), np.log(ref + 1e-10), rtol=1e-6)


def test_short_window_bins_are_defined():
    # 16 samples at 100 Hz: 6.25 Hz resolution, narrower bands than that still get a value.
    desc = statistical_descriptors(torch.randn(2, 3, 16), sfreq=100.0, n_bins=8)
    assert torch.isfinite(desc["log_power"]).all()


def test_flat_channel_and_feature_layout():
    x = torch.randn(2, 3, 50)
    x[:, 1] = 0.25  # flat channel: correlation 0, not NaN
    feats = statistical_features(x, sfreq=None, n_bins=8)
    assert feats.shape == (2, n_statistical_features(3, 8)) == (2, 6 * 3 + 3 + 3 * 8)
    assert torch.isfinite(feats).all()
    desc = statistical_descriptors(x, n_bins=8)
    torch.testing.assert_close(feats[:, :3], desc["mean"])
    torch.testing.assert_close(feats[:, 18:21], desc["corr"])
    assert desc["corr"][:, [0, 2]].abs().max() < 1e-3  # pairs (0,1) and (1,2)


def test_attention_pooling_weights_sum_to_one():
    torch.manual_seed(0)
    model = EEGVIDEncoder(n_outputs=2, n_chans=4, n_times=128, **SMALL).eval()
    x = torch.randn(6, 4, 128)
    w = model.attention_weights(x)
    assert w.shape == (6, 128 // 4)
    assert (w >= 0).all()
    torch.testing.assert_close(w.sum(dim=1), torch.ones(6))
    # z_temp is the weighted sum of the tokens
    tokens = model.temporal_tokens(x)
    torch.testing.assert_close(
        model.temporal_embedding(x), (w.unsqueeze(-1) * tokens).sum(1), rtol=1e-5, atol=1e-6
    )


def test_other_window_length_interpolates_positions():
    model = EEGVIDEncoder(n_outputs=2, n_chans=3, n_times=64, **SMALL).eval()
    assert model(torch.randn(2, 3, 96)).shape == (2, 2)


def test_parameter_errors():
    with pytest.raises(ValueError, match="divisible"):
        EEGVIDEncoder(n_outputs=2, n_chans=3, n_times=64, emb_dim=10, n_heads=4)
    with pytest.raises(ValueError, match="at least 2"):
        EEGVIDEncoder(n_outputs=2, n_chans=3, n_times=6, pool=4)


def test_runs_in_braindecode_eegclassifier():
    from braindecode import EEGClassifier

    rng = np.random.default_rng(0)
    X = rng.normal(size=(16, 3, 64)).astype("float32")
    y = np.arange(16) % 2
    clf = EEGClassifier(
        EEGVIDEncoder,
        module__latent_dim=16,
        module__emb_dim=16,
        module__n_heads=2,
        module__n_layers=1,
        max_epochs=2,
        batch_size=8,
        train_split=None,
        optimizer=torch.optim.AdamW,
        verbose=0,
    )
    clf.fit(X, y)
    assert len(clf.history) == 2
    proba = clf.predict_proba(X)
    assert proba.shape == (16, 2)
    np.testing.assert_allclose(proba.sum(1), 1.0, rtol=1e-5)
    assert clf.module_.n_chans == 3 and clf.module_.n_times == 64

"""The fast online path gives the probabilities of the slow ones (issue 35's latency work).

Online, each window is encoded once and its latent reused by the K histories
that contain it; the network runs as a fused, traced inference copy. None of
that may change a decision beyond float32 rounding.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest
import torch

from skeegvid.online import IncrementalModel, OnlineDecoder, offline_reference, split_estimator
from skeegvid.online.accel import AccelerationWarning, inference_copy
from skeegvid.online.fused import fuse_eegvid
from skeegvid.online.model import _TLPStep

from .conftest import SFREQ, continuous

#: float32 rounding of a few reordered sums.
TOLERANCE = 1e-6


def _decode(pipe, x, **kw):
    decoder = OnlineDecoder(pipe, sfreq=SFREQ, record=True, **kw)
    for pos in range(0, x.shape[1], 10):
        decoder.push(x[:, pos : pos + 10])
    return decoder, np.array([d.proba for d in decoder.history])


def test_cached_stream_equals_uncached_and_offline(eegvid):
    pipe = eegvid[0]
    x = continuous(7.5)  # 7 windows: histories that share K - 1 = 3 windows
    cached, p_cached = _decode(pipe, x)
    _, p_uncached = _decode(pipe, x, cache=False, accelerate=False)
    _, p_eager = _decode(pipe, x, accelerate=False)
    assert cached.model.kind == "tlp" and cached.model.accelerated
    assert cached.model.cache.n_encoded_ == len(p_cached) == 7  # one encoder run per window
    np.testing.assert_allclose(p_cached, p_uncached, atol=TOLERANCE, rtol=0)
    np.testing.assert_allclose(p_cached, p_eager, atol=TOLERANCE, rtol=0)
    reference = offline_reference(cached, cached.history)
    np.testing.assert_allclose(p_cached, reference, atol=TOLERANCE, rtol=0)


def _randomize_batchnorm(module, seed=0):
    gen = torch.Generator().manual_seed(seed)
    for bn in module.modules():
        if isinstance(bn, torch.nn.BatchNorm1d):
            n = bn.num_features
            bn.running_mean.copy_(torch.randn(n, generator=gen))
            bn.running_var.copy_(torch.rand(n, generator=gen) + 0.5)
            bn.weight.data.copy_(torch.randn(n, generator=gen))
            bn.bias.data.copy_(torch.randn(n, generator=gen))


def test_fused_step_equals_the_unfused_one_on_the_2b_geometry(eegvid):
    # The fitted fixture's decoder, rebuilt at the real geometry (3 channels, 250 Hz,
    # 1-s windows, the default widths) with non-trivial BatchNorm statistics.
    from skeegvid.nn.encoder import EEGVIDEncoder

    module = copy.deepcopy(split_estimator(eegvid[0])[1].module_)
    torch.manual_seed(0)
    enc = EEGVIDEncoder(n_outputs=2, n_chans=3, n_times=250, sfreq=250.0, latent_dim=16)
    enc.final_layer = torch.nn.Identity()
    module.tlp.encoder = enc
    _randomize_batchnorm(module)
    plain = _TLPStep(inference_copy(module, fuse=False))
    fused = _TLPStep(inference_copy(module, fuse=True))
    assert len(fused.encoder.temporal_convs) == 1 and len(plain.encoder.temporal_convs) == 4
    assert type(fused.encoder.front[0]) is torch.nn.Identity
    gen = torch.Generator().manual_seed(1)
    with torch.inference_mode():
        for first in (0.0, 1.0):
            x = torch.randn(1, 3, 250, generator=gen) * 3
            prev = torch.randn(1, 3, 16, generator=gen)
            flag = torch.full((1, 1, 1), first)
            for a, b in zip(plain(x, prev, flag), fused(x, prev, flag)):
                torch.testing.assert_close(a, b, atol=TOLERANCE, rtol=0)


def test_the_estimators_network_is_not_rewritten(eegvid):
    _, clf = split_estimator(eegvid[0])
    before = {k: v.clone() for k, v in clf.module_.state_dict().items()}
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccelerationWarning)  # the fused copy traces
        model = IncrementalModel(clf)
    assert model.accelerated
    assert len(clf.module_.tlp.encoder.temporal_convs) == 4
    after = clf.module_.state_dict()
    assert before.keys() == after.keys()
    assert all(torch.equal(before[k], after[k]) for k in before)


def test_fusion_leaves_unknown_modules_alone():
    net = torch.nn.Sequential(torch.nn.Conv1d(3, 4, 3, padding="same"), torch.nn.BatchNorm1d(4))
    state = copy.deepcopy(net.state_dict())
    fuse_eegvid(net)
    assert all(torch.equal(state[k], v) for k, v in net.state_dict().items())


@pytest.mark.parametrize("n_history", [1, 2])
def test_short_histories_still_match_offline(eegvid, n_history):
    # The rotary tables and intent masks are keyed by length: a K other than 4 works.
    pipe = copy.deepcopy(eegvid[0])
    clf = pipe[-1]
    clf.n_history = n_history
    x = continuous(4.5)
    decoder, p = _decode(pipe, x)
    np.testing.assert_allclose(
        p, offline_reference(decoder, decoder.history), atol=TOLERANCE, rtol=0
    )


def test_tabled_rotary_attention_is_bitwise_the_original(eegvid):
    # Same products and sums as nn.predictors.apply_rope, in fewer operations.
    module = split_estimator(eegvid[0])[1].module_
    plain = inference_copy(module, fuse=False).tlp.predictor
    fused = inference_copy(module).tlp.predictor
    assert type(fused.blocks[0].attn).__name__ == "_TabledRoPEAttention"
    gen = torch.Generator().manual_seed(2)
    history, c = torch.randn(3, 4, 16, generator=gen), torch.randn(3, 16, generator=gen)
    with torch.inference_mode():
        for a, b in zip(plain(history, c), fused(history, c)):
            assert torch.equal(a, b)

"""Stage 1 torch pieces: intent branch, predictors, EMA target, losses (SPEC §5, §6)."""

from __future__ import annotations

import pytest
import torch
from torch import nn
from torch.nn.utils import parametrize

from skeegvid.nn.ema import ema_update, make_ema_copy
from skeegvid.nn.intent import IntentTransformer, intent_attention_mask
from skeegvid.nn.losses import coordinate_loss, keep_loss, latent_prediction_loss
from skeegvid.nn.predictors import (
    PREDICTORS,
    RecurrentPredictor,
    RoPEPredictor,
    TransformerPredictor,
    apply_rope,
    make_predictor,
)

B, K, D = 5, 4, 32


@pytest.fixture
def one_thread():
    # tiny models on a shared 2-core machine: intra-op threads only add contention (8x slower)
    n_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n_threads)


@pytest.fixture
def inputs():
    gen = torch.Generator().manual_seed(0)
    return torch.randn(B, K, D, generator=gen), torch.randn(B, D, generator=gen)


# --------------------------------------------------------------------- intent
def test_intent_shapes_and_no_head():
    history = torch.randn(B, K, D)
    c, logits = IntentTransformer(D, 7, n_history=K).eval()(history)
    assert c.shape == (B, D) and logits.shape == (B, 7)
    for n_out in (None, 0):
        c, logits = IntentTransformer(D, n_out, n_history=K)(history)
        assert c.shape == (B, D) and logits is None


def test_intent_mask():
    mask = intent_attention_mask(3)
    # summary row sees all; history rows are causal and blind to the summary
    expected = torch.tensor(
        [
            [False, False, False, False],
            [True, False, True, True],
            [True, False, False, True],
            [True, False, False, False],
        ]
    )
    assert torch.equal(mask, expected)


def test_intent_c_depends_on_history_only_per_sample():
    torch.manual_seed(0)
    model = IntentTransformer(D, 3, n_history=K).eval()
    history = torch.randn(B, K, D)
    c, _ = model(history)
    changed = history.clone()
    # random, not constant: a constant shift of a token is invisible after LayerNorm
    changed[0, 0] += torch.randn(D)  # the oldest token of sample 0: the summary must see it
    c2, _ = model(changed)
    assert not torch.allclose(c[0], c2[0], atol=1e-5)
    torch.testing.assert_close(c[1:], c2[1:])  # other samples untouched
    with pytest.raises(ValueError, match="tokens"):
        model(torch.randn(B, K + 1, D))


# ----------------------------------------------------------------- predictors
@pytest.mark.parametrize("name", PREDICTORS)
def test_predictor_shapes(name, inputs):
    history, c = inputs
    model = make_predictor(name.upper(), D, n_history=K).eval()
    s_hat, w = model(history, c)
    assert s_hat.shape == (B, D) and w.shape == (B, D)
    # c is an input that matters
    s_hat2, _ = model(history, c + torch.randn(B, D))
    assert not torch.allclose(s_hat, s_hat2, atol=1e-5)


def test_make_predictor_names():
    assert isinstance(make_predictor("rope", D), RoPEPredictor)
    assert isinstance(make_predictor("Transformer", D), TransformerPredictor)
    gru = make_predictor("gru", D)
    assert isinstance(gru, RecurrentPredictor) and isinstance(gru.rnn, nn.GRU)
    assert isinstance(make_predictor("lstm", D).rnn, nn.LSTM)
    with pytest.raises(ValueError, match="Unknown predictor"):
        make_predictor("mamba", D)
    with pytest.raises(ValueError, match="cell"):
        make_predictor("lstm", D, cell="gru")
    with pytest.raises(ValueError, match="even"):
        RoPEPredictor(D, n_heads=32)  # head size 1 cannot be rotated


@pytest.mark.parametrize("cls", [RoPEPredictor, TransformerPredictor])
def test_attention_predictor_causality(cls, inputs):
    torch.manual_seed(0)
    history, c = inputs
    model = cls(D, n_history=K).eval()
    tokens = model.forward_tokens(history, c)
    assert tokens.shape == (B, K + 1, D)
    changed = history.clone()
    changed[:, -1] += torch.randn(B, D)
    tokens2 = model.forward_tokens(changed, c)
    # earlier positions never see the last token, the last one does
    torch.testing.assert_close(tokens[:, :-1], tokens2[:, :-1])
    assert not torch.allclose(model(history, c)[0], model(changed, c)[0], atol=1e-5)


def test_rope_predictor_is_position_aware(inputs):
    torch.manual_seed(0)
    history, c = inputs
    # one layer: without RoPE the last token would see an unordered set of tokens
    model = RoPEPredictor(D, n_history=K, n_layers=1).eval()
    permuted = history[:, [1, 0, 2, 3]]  # same set of tokens, other order
    assert not torch.allclose(model(history, c)[0], model(permuted, c)[0], atol=1e-5)


def test_apply_rope_norm_and_relative_position():
    gen = torch.Generator().manual_seed(1)
    x = torch.randn(2, 3, 6, 16, generator=gen)
    rotated = apply_rope(x)
    torch.testing.assert_close(rotated.norm(dim=-1), x.norm(dim=-1))
    assert not torch.allclose(rotated[..., 1:, :], x[..., 1:, :])
    torch.testing.assert_close(rotated[..., 0, :], x[..., 0, :])  # position 0: identity

    q, k = torch.randn(16, generator=gen), torch.randn(16, generator=gen)

    def score(m, n):
        rq = apply_rope(q[None], torch.tensor([float(m)]))[0]
        rk = apply_rope(k[None], torch.tensor([float(n)]))[0]
        return rq @ rk

    for shift in (1.0, 3.0, 10.0):
        torch.testing.assert_close(score(2, 5), score(2 + shift, 5 + shift))
    assert not torch.isclose(score(2, 5), score(2, 6))
    with pytest.raises(ValueError, match="even"):
        apply_rope(torch.randn(3, 5))


def test_rope_predictor_learns_linear_dynamics(one_thread):
    torch.manual_seed(0)
    d = 16
    a = torch.linalg.qr(torch.randn(d, d))[0] * 0.95  # planted s_{t+1} = A s_t

    def batch(n):
        states = [torch.randn(n, d)]
        for _ in range(K):
            states.append(states[-1] @ a.T)
        seq = torch.stack(states, dim=1)
        return seq[:, :K], seq[:, K]

    model = RoPEPredictor(d, n_history=K, dropout=0.0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    hist_eval, target_eval = batch(256)
    c_eval = torch.zeros(256, d)

    def eval_loss():
        with torch.no_grad():
            return latent_prediction_loss(model(hist_eval, c_eval)[0], target_eval)[0].item()

    before = eval_loss()
    for _ in range(200):
        hist, target = batch(64)
        loss, _ = latent_prediction_loss(model(hist, torch.zeros(64, d))[0], target)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert eval_loss() < 0.5 * before


# ------------------------------------------------------------------------ EMA
def test_ema_update_exact_and_frozen():
    torch.manual_seed(0)
    online = nn.Sequential(nn.Linear(4, 3), nn.BatchNorm1d(3))
    target = make_ema_copy(online)
    assert all(not p.requires_grad for p in target.parameters())
    assert all(p.requires_grad for p in online.parameters())
    old = {n: p.clone() for n, p in target.named_parameters()}
    with torch.no_grad():
        for p in online.parameters():
            p.add_(torch.randn_like(p))
    online(torch.randn(8, 4))  # moves the BatchNorm running statistics
    ema_update(target, online, decay=0.995)
    for name, param in online.named_parameters():
        expected = 0.995 * old[name] + 0.005 * param.detach()
        assert torch.allclose(dict(target.named_parameters())[name], expected)
        assert not torch.allclose(dict(target.named_parameters())[name], param)
    torch.testing.assert_close(target[1].running_mean, online[1].running_mean)
    assert int(target[1].num_batches_tracked) == 1
    # the copy is independent: updating online in place leaves target untouched
    snapshot = target[0].weight.clone()
    with torch.no_grad():
        online[0].weight.mul_(2.0)
    torch.testing.assert_close(target[0].weight, snapshot)
    with pytest.raises(ValueError, match="decay"):
        ema_update(target, online, decay=1.5)


class _MaxNorm(nn.Module):
    def forward(self, weight):
        return weight * (1.0 / weight.norm(dim=1, keepdim=True).clamp_min(1.0))


def test_ema_update_parametrized_weight():
    torch.manual_seed(0)
    online = nn.Linear(4, 3)
    parametrize.register_parametrization(online, "weight", _MaxNorm())
    target = make_ema_copy(online)
    names = dict(target.named_parameters())
    assert "parametrizations.weight.original" in names
    assert not names["parametrizations.weight.original"].requires_grad
    old = names["parametrizations.weight.original"].clone()
    with torch.no_grad():
        online.parametrizations.weight.original.add_(3.0)
    ema_update(target, online)
    expected = 0.995 * old + 0.005 * online.parametrizations.weight.original
    assert torch.allclose(target.parametrizations.weight.original, expected)
    # the parametrization is applied on top of the averaged raw weight
    torch.testing.assert_close(target.weight, _MaxNorm()(expected))


# --------------------------------------------------------------------- losses
def test_latent_prediction_loss_formula_and_stop_gradient():
    gen = torch.Generator().manual_seed(2)
    s_hat = torch.randn(B, D, generator=gen, requires_grad=True)
    s_target = torch.randn(B, D, generator=gen, requires_grad=True)
    total, parts = latent_prediction_loss(s_hat, s_target, lambda_latent=2.0, lambda_cos=0.5)
    diff = s_hat.detach() - s_target.detach()
    mse = (diff**2).sum() / (B * D)
    cos = (s_hat * s_target).sum(1) / (s_hat.norm(dim=1) * s_target.norm(dim=1))
    cos_term = (1 - cos).mean().detach()
    torch.testing.assert_close(total.detach(), 2.0 * mse + 0.5 * cos_term)
    torch.testing.assert_close(parts["latent_mse"], mse)
    torch.testing.assert_close(parts["latent_cos"], cos_term)
    assert not parts["latent_mse"].requires_grad
    total.backward()
    assert s_hat.grad is not None and s_hat.grad.abs().sum() > 0
    assert s_target.grad is None
    # default weights 1.0 and 0.1; zero when the prediction is exact
    zero, _ = latent_prediction_loss(s_target.detach(), s_target)
    assert zero.item() < 1e-6


def test_coordinate_loss_hand_computation():
    # 2 x 3 grid: cell i is row i // 3, column i % 3
    logits = torch.tensor([[0.0, 1.0, 0.0, 0.0, 0.0, 2.0], [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]])
    y = torch.tensor([4, 0])  # (1, 1) and (0, 0)
    p = torch.softmax(logits, dim=1)
    rows, cols = torch.tensor([0.0, 0, 0, 1, 1, 1]), torch.tensor([0.0, 1, 2, 0, 1, 2])
    row_hat, col_hat = p @ rows, p @ cols

    def smooth_l1(a, b):
        e = (a - b).abs()
        return torch.where(e < 1, 0.5 * e**2, e - 0.5).mean()

    expected = smooth_l1(row_hat, torch.tensor([1.0, 0.0])) + smooth_l1(
        col_hat, torch.tensor([1.0, 0.0])
    )
    torch.testing.assert_close(coordinate_loss(logits, y, (2, 3)), expected)
    # near one-hot on the right cell: (almost) no coordinate error
    sharp = torch.full((2, 6), -50.0)
    sharp[0, 4] = sharp[1, 0] = 50.0
    assert coordinate_loss(sharp, y, (2, 3)).item() < 1e-6
    # wrong cell in the same row: only the column term counts
    wrong = torch.full((1, 6), -50.0)
    wrong[0, 5] = 50.0
    torch.testing.assert_close(coordinate_loss(wrong, torch.tensor([3]), (2, 3)), torch.tensor(1.5))
    with pytest.raises(ValueError, match="2 x 3"):
        coordinate_loss(torch.zeros(2, 5), y, (2, 3))
    with pytest.raises(ValueError, match="cells"):
        coordinate_loss(logits, torch.tensor([6, 0]), (2, 3))


def test_keep_loss_respects_mask():
    gen = torch.Generator().manual_seed(3)
    s_hat = torch.randn(B, D, generator=gen, requires_grad=True)
    s_target = torch.randn(B, D, generator=gen)
    mask = torch.tensor([True, False, True, False, False])
    poisoned = s_target.clone()
    poisoned[~mask] = float("nan")  # rows without a future window must not matter
    loss = keep_loss(s_hat, poisoned, mask=mask)
    ref, _ = latent_prediction_loss(s_hat[mask], s_target[mask])
    torch.testing.assert_close(loss, ref)
    loss.backward()
    assert torch.isfinite(s_hat.grad).all()
    assert s_hat.grad[~mask].abs().sum() == 0 and s_hat.grad[mask].abs().sum() > 0
    # no mask: every row; empty mask: a zero that still backpropagates
    torch.testing.assert_close(
        keep_loss(s_hat, s_target), latent_prediction_loss(s_hat, s_target)[0]
    )
    empty = keep_loss(s_hat, s_target, mask=torch.zeros(B, dtype=torch.bool))
    assert empty.item() == 0.0 and empty.requires_grad
    empty.backward()


def test_losses_check_shapes():
    with pytest.raises(ValueError, match="shape"):
        latent_prediction_loss(torch.zeros(3, 4), torch.zeros(3, 5))
    with pytest.raises(ValueError, match="mask"):
        keep_loss(torch.zeros(3, 4), torch.zeros(3, 4), mask=torch.ones(2, dtype=torch.bool))

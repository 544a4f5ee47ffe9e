"""EEG-VID-specific exact rewrites of an inference copy (see :mod:`.accel`).

Profiled on one 1-s, 3-channel, 250 Hz window at one thread, a traced EEG-VID
decision spends most of its time in per-operation overhead, and part of it
recomputes constants on every call. These rewrites remove both; each gives
the same numbers as the original up to float32 rounding (the order of a few
sums changes):

- the four parallel temporal convolutions (kernels 3, 7, 11, 15, "same"
  padding) become ONE convolution with the kernels zero-padded to the
  largest, and the BatchNorm that follows their concatenation is folded
  into it (five operations -> one);
- the rotary-position tables of the predictor's attention (``arange``,
  ``pow``, ``cos``, ``sin`` on every call, twice per block) are computed once,
  and queries and keys are rotated together in fewer operations;
- the intent branch's attention mask (built on every call) is computed once.

Only modules of the exact expected types are rewritten; anything else is
left alone, so a network these rules do not know still runs unchanged.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..nn.encoder import EEGVIDEncoder
from ..nn.intent import IntentTransformer, intent_attention_mask
from ..nn.predictors import RoPEPredictor, _RoPEAttention

__all__ = ["fuse_eegvid"]


def fuse_eegvid(module: nn.Module) -> nn.Module:
    """Apply the exact EEG-VID rewrites in place to an eval-mode inference copy.

    Parameters
    ----------
    module : nn.Module
        A deep copy in eval mode (never the estimator's own network).

    Returns
    -------
    nn.Module
        ``module``, rewritten.
    """
    for sub in list(module.modules()):
        if type(sub) is EEGVIDEncoder:
            _fuse_temporal_convs(sub)
        elif type(sub) is RoPEPredictor:
            for block in sub.blocks:
                block.attn.__class__ = _TabledRoPEAttention
                block.attn.tables = {}
        elif type(sub) is IntentTransformer:
            sub.__class__ = _MaskedIntent
            sub.masks = {}
    return module


def _fuse_temporal_convs(enc: nn.Module) -> None:
    convs = list(enc.temporal_convs)
    bn = enc.front[0]
    if not (
        all(type(c) is nn.Conv1d and c.padding == "same" and c.kernel_size[0] % 2 for c in convs)
        and all(c.stride == (1,) and c.dilation == (1,) and c.groups == 1 for c in convs)
        and type(bn) is nn.BatchNorm1d
        and bn.running_mean is not None
    ):
        return
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    k = max(c.kernel_size[0] for c in convs)
    out_ch = sum(c.out_channels for c in convs)
    ref = convs[0].weight
    fused = nn.Conv1d(convs[0].in_channels, out_ch, k, padding=(k - 1) // 2)
    fused = fused.to(ref.device, ref.dtype)
    with torch.no_grad():
        fused.weight.zero_()
        row = 0
        for c in convs:
            off = (k - c.kernel_size[0]) // 2  # centred: "same" padding of an odd kernel
            fused.weight[row : row + c.out_channels, :, off : off + c.kernel_size[0]] = c.weight
            fused.bias[row : row + c.out_channels] = (
                c.bias if c.bias is not None else torch.zeros(c.out_channels)
            )
            row += c.out_channels
    enc.temporal_convs = nn.ModuleList([fuse_conv_bn_eval(fused.eval(), bn)])
    enc.front[0] = nn.Identity()
    enc.requires_grad_(False)


class _TabledRoPEAttention(_RoPEAttention):
    """``_RoPEAttention`` with its rotary tables computed once, q and k rotated together.

    ``apply_rope`` computes ``(e cos - o sin, e sin + o cos)`` for each feature pair
    ``(e, o)``; here ``x * C + swap(x) * S`` with ``C = (cos, cos)``, ``S = (-sin, sin)``
    and ``swap(e, o) = (o, e)`` gives the same products and sums (negation and the
    order of two addends are exact), in a third of the operations.
    """

    def _table(self, n_tok: int, dim: int, x: torch.Tensor):
        key = (n_tok, dim, x.dtype)
        if key not in self.tables:
            inv_freq = self.base ** (-torch.arange(0, dim, 2, dtype=torch.float32) / dim)
            angles = torch.arange(n_tok).to(torch.float32)[:, None] * inv_freq[None, :]
            cos, sin = angles.cos().to(x.dtype), angles.sin().to(x.dtype)
            c = torch.stack([cos, cos], dim=-1).flatten(-2)  # (T, D): pairs interleaved
            s = torch.stack([-sin, sin], dim=-1).flatten(-2)
            # broadcast over (B, T, 2 [q, k], H, D)
            self.tables[key] = (c[None, :, None, None], s[None, :, None, None])
        return self.tables[key]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch, n_tok, dim = x.shape
        qkv = self.qkv(x).view(batch, n_tok, 3, self.n_heads, dim // self.n_heads)
        qk = qkv[:, :, :2]
        c, s = self._table(int(n_tok), int(qk.shape[-1]), qk)
        swapped = qk.unflatten(-1, (-1, 2)).flip(-1).flatten(-2)
        q, k = (qk * c + swapped * s).permute(2, 0, 3, 1, 4)  # each (B, H, T, D/H)
        v = qkv[:, :, 2].transpose(1, 2)
        y = F.scaled_dot_product_attention(q, k, v, is_causal=True)
        return self.out(y.transpose(1, 2).reshape(batch, n_tok, dim))


class _MaskedIntent(IntentTransformer):
    """``IntentTransformer`` with its attention mask built once per history length."""

    def forward(self, history: torch.Tensor):
        n_tokens = int(history.shape[1])
        if n_tokens not in self.masks:
            self.masks[n_tokens] = intent_attention_mask(n_tokens)
        tokens = history + self.pos_embedding[:, :n_tokens]
        summary = self.summary_token.expand(history.shape[0], -1, -1)
        x = torch.cat([summary, tokens], dim=1)
        x = self.transformer(x, mask=self.masks[n_tokens].to(x.device))
        c = self.norm(x[:, 0])
        return c, (self.aux_head(c) if self.aux_head is not None else None)

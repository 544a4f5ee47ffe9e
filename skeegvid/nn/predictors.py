"""Latent predictors ``W_phi`` of Stage 1 (method §5).

Every predictor maps the K history latents and the intention vector to the
predicted next latent and a dynamics vector, with the same signature::

    forward(history (B, K, d), c (B, d)) -> (s_hat (B, d), w (B, d))

``RoPEPredictor`` is the study's predictor; ``RecurrentPredictor`` (LSTM,
GRU) and ``TransformerPredictor`` are the ablation alternatives, with the
same input and output sizes and no tuning of their own.

Shared choices *(ours)*:

- The attention predictors take ``c`` as an extra LEADING token (position 0,
  its own linear projection), followed by the K projected history tokens
  (positions 1..K). Under the causal mask every history token sees ``c``.
  The recurrent predictor concatenates ``c`` to every history token instead.
- The output at the last (current) token ``h`` gives ``w = Linear(h)`` and
  ``s_hat = Linear(LayerNorm(h))``: both read the same final state, ``w``
  is the unnormalised dynamics vector passed to Stage 2.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

__all__ = [
    "PREDICTORS",
    "RecurrentPredictor",
    "RoPEPredictor",
    "TransformerPredictor",
    "apply_rope",
    "make_predictor",
]

#: Names accepted by :func:`make_predictor`.
PREDICTORS = ("rope", "lstm", "gru", "transformer")


def apply_rope(
    x: torch.Tensor, positions: torch.Tensor | None = None, *, base: float = 10000.0
) -> torch.Tensor:
    """Rotate feature pairs of ``x`` by position-dependent angles (RoPE).

    Pair ``(x[..., 2i], x[..., 2i + 1])`` at position ``p`` is rotated by the
    angle ``p * base ** (-2i / D)``. Rotations keep norms, and the dot product
    of a rotated query at position ``m`` and a rotated key at position ``n``
    depends on the positions only through ``m - n``.

    Parameters
    ----------
    x : tensor of shape (..., T, D)
        Queries or keys; ``D`` must be even.
    positions : tensor of shape (T,), optional
        Position of each of the T rows; ``0 .. T-1`` by default.
    base : float, default=10000.0
        Base of the geometric frequency ladder.

    Returns
    -------
    tensor of the same shape as ``x``
    """
    n_pos, dim = x.shape[-2], x.shape[-1]
    if dim % 2:
        raise ValueError(f"RoPE needs an even feature size, got {dim}.")
    if positions is None:
        positions = torch.arange(n_pos, device=x.device)
    if positions.shape != (n_pos,):
        raise ValueError(f"positions must have shape ({n_pos},), got {tuple(positions.shape)}.")
    inv_freq = base ** (-torch.arange(0, dim, 2, device=x.device, dtype=torch.float32) / dim)
    angles = positions.to(torch.float32)[:, None] * inv_freq[None, :]  # (T, D/2)
    cos, sin = angles.cos().to(x.dtype), angles.sin().to(x.dtype)
    x_even, x_odd = x[..., 0::2], x[..., 1::2]
    rotated = torch.stack([x_even * cos - x_odd * sin, x_even * sin + x_odd * cos], dim=-1)
    return rotated.flatten(-2)


def _check_inputs(history: torch.Tensor, c: torch.Tensor, latent_dim: int) -> None:
    if history.ndim != 3 or history.shape[-1] != latent_dim:
        raise ValueError(
            f"history must have shape (B, K, {latent_dim}), got {tuple(history.shape)}."
        )
    if c.shape != (history.shape[0], latent_dim):
        raise ValueError(
            f"c must have shape ({history.shape[0]}, {latent_dim}), got {tuple(c.shape)}."
        )


class _LatentHead(nn.Module):
    """Final state ``h`` -> (s_hat, w): ``w = Linear(h)``, ``s_hat = Linear(LayerNorm(h))``."""

    def __init__(self, hidden_dim: int, latent_dim: int) -> None:
        super().__init__()
        self.w_proj = nn.Linear(hidden_dim, latent_dim)
        self.s_head = nn.Sequential(nn.LayerNorm(hidden_dim), nn.Linear(hidden_dim, latent_dim))

    def forward(self, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.s_head(h), self.w_proj(h)


class _RoPEAttention(nn.Module):
    """Causal multi-head self-attention with rotary positions on q and k."""

    def __init__(self, dim: int, n_heads: int, dropout: float, base: float) -> None:
        super().__init__()
        self.n_heads = n_heads
        self.dropout = dropout
        self.base = base
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch, n_tok, dim = x.shape
        qkv = self.qkv(x).view(batch, n_tok, 3, self.n_heads, dim // self.n_heads)
        q, k, v = qkv.permute(2, 0, 3, 1, 4)  # each (B, H, T, D/H)
        q, k = apply_rope(q, base=self.base), apply_rope(k, base=self.base)
        y = F.scaled_dot_product_attention(
            q, k, v, is_causal=True, dropout_p=self.dropout if self.training else 0.0
        )
        return self.out(y.transpose(1, 2).reshape(batch, n_tok, dim))


class _RoPEBlock(nn.Module):
    """Pre-LayerNorm residual block: RoPE attention, then a GELU MLP."""

    def __init__(
        self, dim: int, n_heads: int, dim_feedforward: int, dropout: float, base: float
    ) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = _RoPEAttention(dim, n_heads, dropout, base)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(
            nn.Linear(dim, dim_feedforward),
            nn.GELU(),
            nn.Dropout(dropout),
            nn.Linear(dim_feedforward, dim),
        )
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.drop(self.attn(self.norm1(x)))
        return x + self.drop(self.mlp(self.norm2(x)))


class RoPEPredictor(nn.Module):
    """The study's latent predictor: rotary-position attention blocks (method §5).

    Tokens are ``[proj_c(c), proj(s_1), ..., proj(s_K)]`` at positions
    ``0 .. K``; a stack of causal RoPE attention + MLP blocks (pre-LayerNorm
    residuals) runs over them, and the last token's state gives ``w`` and
    ``s_hat`` (see the module docstring).

    Parameters
    ----------
    latent_dim : int
        Width ``d`` of the latents, of ``c`` and of both outputs.
    n_history : int, default=4
        Number of history tokens ``K`` the predictor is built for.
    hidden_dim : int, optional
        Width of the token stream; ``latent_dim`` by default. ``hidden_dim /
        n_heads`` must be even (RoPE rotates feature pairs).
    n_heads : int, default=4
        Attention heads.
    n_layers : int, default=2
        Number of blocks.
    dim_feedforward : int, optional
        MLP width; ``2 * hidden_dim`` by default.
    dropout : float, default=0.1
        Dropout on attention weights and residual branches.
    rope_base : float, default=10000.0
        Base of the rotary frequencies.
    """

    def __init__(
        self,
        latent_dim: int,
        n_history: int = 4,
        *,
        hidden_dim: int | None = None,
        n_heads: int = 4,
        n_layers: int = 2,
        dim_feedforward: int | None = None,
        dropout: float = 0.1,
        rope_base: float = 10000.0,
    ) -> None:
        super().__init__()
        hidden_dim = hidden_dim or latent_dim
        if hidden_dim % n_heads or (hidden_dim // n_heads) % 2:
            raise ValueError(
                f"hidden_dim={hidden_dim} must split into n_heads={n_heads} heads of even "
                "size (RoPE rotates feature pairs)."
            )
        if n_layers < 1:
            raise ValueError(f"n_layers must be >= 1, got {n_layers}.")
        self.latent_dim = latent_dim
        self.n_history = n_history
        self.hidden_dim = hidden_dim
        self.token_proj = nn.Linear(latent_dim, hidden_dim)
        self.intent_proj = nn.Linear(latent_dim, hidden_dim)
        self.blocks = nn.ModuleList(
            _RoPEBlock(hidden_dim, n_heads, dim_feedforward or 2 * hidden_dim, dropout, rope_base)
            for _ in range(n_layers)
        )
        self.head = _LatentHead(hidden_dim, latent_dim)

    def forward_tokens(self, history: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """Token states after the blocks, shape (B, K + 1, hidden_dim); token 0 is ``c``."""
        _check_inputs(history, c, self.latent_dim)
        x = torch.cat([self.intent_proj(c)[:, None], self.token_proj(history)], dim=1)
        for block in self.blocks:
            x = block(x)
        return x

    def forward(self, history: torch.Tensor, c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Predict the next latent.

        Parameters
        ----------
        history : tensor of shape (B, K, d)
            History latents, oldest first.
        c : tensor of shape (B, d)
            Intention vector.

        Returns
        -------
        s_hat : tensor of shape (B, d)
            Predicted next latent ``S_hat_{t+1}``.
        w : tensor of shape (B, d)
            Dynamics vector ``w_t``.
        """
        return self.head(self.forward_tokens(history, c)[:, -1])


class TransformerPredictor(nn.Module):
    """Ablation predictor: a standard causal ``nn.TransformerEncoder``.

    Same tokens as :class:`RoPEPredictor` (``c`` first, then the K history
    tokens), with learned absolute positional embeddings instead of RoPE.

    Parameters
    ----------
    latent_dim : int
        Width ``d`` of the latents, of ``c`` and of both outputs.
    n_history : int, default=4
        Maximum number of history tokens ``K`` (size of the positional table).
    hidden_dim : int, optional
        Width of the token stream; ``latent_dim`` by default.
    n_heads : int, default=4
        Attention heads; must divide ``hidden_dim``.
    n_layers : int, default=2
        Number of encoder layers.
    dim_feedforward : int, optional
        Feed-forward width; ``2 * hidden_dim`` by default.
    dropout : float, default=0.1
        Dropout in the encoder layers.
    """

    def __init__(
        self,
        latent_dim: int,
        n_history: int = 4,
        *,
        hidden_dim: int | None = None,
        n_heads: int = 4,
        n_layers: int = 2,
        dim_feedforward: int | None = None,
        dropout: float = 0.1,
    ) -> None:
        super().__init__()
        hidden_dim = hidden_dim or latent_dim
        if hidden_dim % n_heads:
            raise ValueError(f"n_heads={n_heads} must divide hidden_dim={hidden_dim}.")
        self.latent_dim = latent_dim
        self.n_history = n_history
        self.hidden_dim = hidden_dim
        self.token_proj = nn.Linear(latent_dim, hidden_dim)
        self.intent_proj = nn.Linear(latent_dim, hidden_dim)
        self.pos_embedding = nn.Parameter(torch.zeros(1, n_history + 1, hidden_dim))
        nn.init.normal_(self.pos_embedding, std=0.02)
        layer = nn.TransformerEncoderLayer(
            hidden_dim,
            n_heads,
            dim_feedforward=dim_feedforward or 2 * hidden_dim,
            dropout=dropout,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        self.transformer = nn.TransformerEncoder(layer, n_layers, enable_nested_tensor=False)
        self.head = _LatentHead(hidden_dim, latent_dim)

    def forward_tokens(self, history: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """Token states after the encoder, shape (B, K + 1, hidden_dim); token 0 is ``c``."""
        _check_inputs(history, c, self.latent_dim)
        n_tok = history.shape[1] + 1
        if n_tok > self.n_history + 1:
            raise ValueError(f"history has {n_tok - 1} tokens; at most {self.n_history}.")
        x = torch.cat([self.intent_proj(c)[:, None], self.token_proj(history)], dim=1)
        x = x + self.pos_embedding[:, :n_tok]
        mask = nn.Transformer.generate_square_subsequent_mask(n_tok, device=x.device)
        return self.transformer(x, mask=mask, is_causal=True)

    def forward(self, history: torch.Tensor, c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Predict the next latent; see :meth:`RoPEPredictor.forward`."""
        return self.head(self.forward_tokens(history, c)[:, -1])


class RecurrentPredictor(nn.Module):
    """Ablation predictor: an LSTM or GRU over ``[s_k, c]``.

    Each history latent is concatenated with ``c`` along features; the last
    hidden output gives ``w`` and ``s_hat``.

    Parameters
    ----------
    latent_dim : int
        Width ``d`` of the latents, of ``c`` and of both outputs.
    n_history : int, default=4
        Number of history tokens ``K`` (kept for the common interface; a
        recurrent net accepts any length).
    cell : {"lstm", "gru"}, default="lstm"
        Recurrent cell.
    hidden_dim : int, optional
        Hidden size; ``latent_dim`` by default.
    n_layers : int, default=1
        Stacked recurrent layers.
    dropout : float, default=0.0
        Dropout between stacked layers (ignored with one layer, as in torch).
    """

    def __init__(
        self,
        latent_dim: int,
        n_history: int = 4,
        *,
        cell: str = "lstm",
        hidden_dim: int | None = None,
        n_layers: int = 1,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        cells = {"lstm": nn.LSTM, "gru": nn.GRU}
        cell = str(cell).lower()
        if cell not in cells:
            raise ValueError(f"cell must be 'lstm' or 'gru', got {cell!r}.")
        hidden_dim = hidden_dim or latent_dim
        self.latent_dim = latent_dim
        self.n_history = n_history
        self.cell = cell
        self.hidden_dim = hidden_dim
        self.rnn = cells[cell](
            2 * latent_dim,
            hidden_dim,
            num_layers=n_layers,
            batch_first=True,
            dropout=dropout if n_layers > 1 else 0.0,  # torch warns otherwise
        )
        self.head = _LatentHead(hidden_dim, latent_dim)

    def forward(self, history: torch.Tensor, c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Predict the next latent; see :meth:`RoPEPredictor.forward`."""
        _check_inputs(history, c, self.latent_dim)
        x = torch.cat([history, c[:, None].expand_as(history)], dim=-1)
        out, _ = self.rnn(x)
        return self.head(out[:, -1])


def make_predictor(name: str, latent_dim: int, n_history: int = 4, **kwargs) -> nn.Module:
    """Build a predictor by name.

    Parameters
    ----------
    name : {"rope", "lstm", "gru", "transformer"}
        Predictor family, case-insensitive.
    latent_dim : int
        Width ``d`` of the latents.
    n_history : int, default=4
        Number of history tokens ``K``.
    **kwargs
        Passed to the predictor's constructor.

    Returns
    -------
    nn.Module
        A module with ``forward(history, c) -> (s_hat, w)``.
    """
    key = str(name).lower()
    if key not in PREDICTORS:
        raise ValueError(f"Unknown predictor {name!r}; choose one of {PREDICTORS}.")
    if key == "rope":
        return RoPEPredictor(latent_dim, n_history, **kwargs)
    if key == "transformer":
        return TransformerPredictor(latent_dim, n_history, **kwargs)
    if kwargs.pop("cell", key) != key:
        raise ValueError(f"Predictor {name!r} fixes cell={key!r}; do not pass another cell.")
    return RecurrentPredictor(latent_dim, n_history, cell=key, **kwargs)

"""The intent branch ``G_psi`` of Stage 1 (method §5).

A small Transformer reads the K history latents plus one learnable summary
token and returns the intention vector ``c_t`` (the summary token's output)
and auxiliary class logits ``o_aux``.

Attention mask *(ours where the study is silent)*:

- the summary token attends to every history token and to itself;
- history token ``k`` attends causally to history tokens ``j <= k`` and never
  to the summary token, so the history representations are the same whatever
  the summary token learns, and ``c_t`` is the only place they are pooled;
- nothing sees the target window ``x_{t+1}``: it is simply never an input.
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["IntentTransformer", "intent_attention_mask"]


def intent_attention_mask(n_history: int, device: torch.device | None = None) -> torch.Tensor:
    """Boolean attention mask over ``[summary, h_1, ..., h_K]``.

    Parameters
    ----------
    n_history : int
        Number of history tokens ``K``.
    device : torch.device, optional
        Device of the returned mask.

    Returns
    -------
    mask : bool tensor of shape (K + 1, K + 1)
        ``mask[i, j]`` is True where query ``i`` may NOT attend to key ``j``
        (PyTorch's convention for boolean masks). Row 0 is the summary token.
    """
    size = n_history + 1
    # causal over all tokens: query i sees keys j <= i
    mask = torch.ones(size, size, dtype=torch.bool, device=device).triu(diagonal=1)
    mask[0, :] = False  # the summary token sees everything
    mask[1:, 0] = True  # history tokens do not see the summary token
    return mask


class IntentTransformer(nn.Module):
    """Intent branch: history latents -> intention vector and auxiliary logits.

    Parameters
    ----------
    latent_dim : int
        Width ``d`` of the latent states (and of the Transformer).
    n_outputs : int or None
        Number of classes of the auxiliary head. ``None`` or ``0`` builds no
        head, and ``forward`` returns ``None`` for the logits (pure latent
        prediction, ``lambda_cls = 0``).
    n_history : int, default=4
        Maximum number of history tokens ``K`` (size of the positional table).
    n_heads : int, default=4
        Attention heads; must divide ``latent_dim``.
    n_layers : int, default=2
        Number of Transformer encoder layers.
    dim_feedforward : int, optional
        Width of the feed-forward layers; ``2 * latent_dim`` by default.
    dropout : float, default=0.1
        Dropout in the Transformer layers.
    aux_dropout : float, default=0.0
        Dropout on ``c`` before the auxiliary head only (``c`` itself is
        returned undropped, so the predictor and the decoder are unaffected):
        a regulariser of the weak label guidance. 0 is the paper's branch.

    Notes
    -----
    Layers are pre-LayerNorm; the summary token's output passes through a
    final LayerNorm to give ``c``. See the module docstring for the mask.
    """

    def __init__(
        self,
        latent_dim: int,
        n_outputs: int | None,
        n_history: int = 4,
        *,
        n_heads: int = 4,
        n_layers: int = 2,
        dim_feedforward: int | None = None,
        dropout: float = 0.1,
        aux_dropout: float = 0.0,
    ) -> None:
        super().__init__()
        if latent_dim < 1 or n_history < 1 or n_layers < 1:
            raise ValueError(
                "latent_dim, n_history and n_layers must be >= 1, got "
                f"{latent_dim}, {n_history}, {n_layers}."
            )
        if latent_dim % n_heads:
            raise ValueError(f"n_heads={n_heads} must divide latent_dim={latent_dim}.")
        if n_outputs is not None and n_outputs < 0:
            raise ValueError(f"n_outputs must be None or >= 0, got {n_outputs}.")
        if not 0.0 <= aux_dropout < 1.0:
            raise ValueError(f"aux_dropout must be in [0, 1), got {aux_dropout}.")
        self.latent_dim = latent_dim
        self.n_outputs = n_outputs
        self.n_history = n_history
        self.summary_token = nn.Parameter(torch.zeros(1, 1, latent_dim))
        self.pos_embedding = nn.Parameter(torch.zeros(1, n_history, latent_dim))
        nn.init.normal_(self.summary_token, std=0.02)
        nn.init.normal_(self.pos_embedding, std=0.02)
        layer = nn.TransformerEncoderLayer(
            latent_dim,
            n_heads,
            dim_feedforward=dim_feedforward or 2 * latent_dim,
            dropout=dropout,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        # nested tensors only help with padding masks, and warn with norm_first
        self.transformer = nn.TransformerEncoder(layer, n_layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(latent_dim)
        self.aux_head = nn.Linear(latent_dim, n_outputs) if n_outputs else None
        # no module at 0: the paper's branch keeps its exact module tree
        self.aux_dropout = nn.Dropout(aux_dropout) if aux_dropout else None

    def forward(self, history: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Return the intention vector and the auxiliary logits.

        Parameters
        ----------
        history : tensor of shape (B, K, d)
            History latents, oldest first, ``K <= n_history``.

        Returns
        -------
        c : tensor of shape (B, d)
            Intention vector (summary token output after LayerNorm).
        aux_logits : tensor of shape (B, n_outputs) or None
            Auxiliary class logits; ``None`` when built without a head.
        """
        if history.ndim != 3 or history.shape[-1] != self.latent_dim:
            raise ValueError(
                f"history must have shape (B, K, {self.latent_dim}), got {tuple(history.shape)}."
            )
        n_tokens = history.shape[1]
        if not 1 <= n_tokens <= self.n_history:
            raise ValueError(f"history has {n_tokens} tokens; expected 1..{self.n_history}.")
        tokens = history + self.pos_embedding[:, :n_tokens]
        summary = self.summary_token.expand(history.shape[0], -1, -1)
        x = torch.cat([summary, tokens], dim=1)
        x = self.transformer(x, mask=intent_attention_mask(n_tokens, device=x.device))
        c = self.norm(x[:, 0])
        if self.aux_head is None:
            return c, None
        drop = getattr(self, "aux_dropout", None)  # modules pickled before it existed
        return c, self.aux_head(drop(c) if drop is not None else c)

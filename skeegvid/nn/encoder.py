"""The EEG-VID window encoder ``E_theta`` (method §4).

One window ``x`` of shape ``(n_chans, n_times)`` is mapped to a latent state
``S_t`` of size ``latent_dim`` by fusing two branches:

* a temporal branch (multi-scale convolutions, squeeze-and-excitation, dilated
  residual blocks, a Transformer over time and attention pooling) -> ``z_temp``;
* a statistical branch (per-channel amplitude descriptors, channel
  correlations and a binned log-power spectrum, mapped by an MLP) -> ``z_stat``.

:class:`EEGVIDEncoder` is a braindecode model (:class:`EEGModuleMixin`): it
takes ``(batch, n_chans, n_times)`` and returns class logits through
``final_layer``, so it runs inside :class:`braindecode.EEGClassifier`;
:meth:`EEGVIDEncoder.features` returns ``S_t`` itself.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from .._runtime import known_warnings_hidden
from .statistics import (  # noqa: F401  (importable from here, as before)
    DESCRIPTOR_NAMES,
    SPECTRAL_BAND,
    n_statistical_features,
    statistical_descriptors,
    statistical_features,
)

with known_warnings_hidden():  # braindecode warns while importing (skeegvid._runtime)
    from braindecode.models.base import EEGModuleMixin

__all__ = [
    "DESCRIPTOR_NAMES",
    "EEGVIDEncoder",
    "n_statistical_features",
    "statistical_descriptors",
    "statistical_features",
]


class _SqueezeExcite(nn.Module):
    """Channel squeeze-and-excitation: rescale each feature map by a learnt gate."""

    def __init__(self, n_channels: int, reduction: int = 4):
        super().__init__()
        hidden = max(1, n_channels // reduction)
        self.gate = nn.Sequential(
            nn.Linear(n_channels, hidden), nn.GELU(), nn.Linear(hidden, n_channels), nn.Sigmoid()
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.gate(x.mean(dim=-1)).unsqueeze(-1)


class _DilatedResidualBlock(nn.Module):
    """Two dilated 'same' convolutions with BatchNorm and a residual connection."""

    def __init__(self, n_channels: int, dilation: int, kernel_size: int = 3):
        super().__init__()
        pad = dilation * (kernel_size - 1) // 2
        self.body = nn.Sequential(
            nn.Conv1d(n_channels, n_channels, kernel_size, padding=pad, dilation=dilation),
            nn.BatchNorm1d(n_channels),
            nn.GELU(),
            nn.Conv1d(n_channels, n_channels, kernel_size, padding=pad, dilation=dilation),
            nn.BatchNorm1d(n_channels),
        )
        self.act = nn.GELU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(x + self.body(x))


class AttentionPooling(nn.Module):
    """Attention pooling over tokens: a learnt score, softmax over time, weighted sum."""

    def __init__(self, dim: int):
        super().__init__()
        self.score = nn.Linear(dim, 1)

    def weights(self, h: torch.Tensor) -> torch.Tensor:
        """Pooling weights of shape ``(batch, n_tokens)``; each row sums to 1."""
        return torch.softmax(self.score(h).squeeze(-1), dim=-1)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return torch.einsum("bn,bnd->bd", self.weights(h), h)


class EEGVIDEncoder(EEGModuleMixin, nn.Module):
    """EEG-VID window encoder: temporal and statistical branches fused into ``S_t``.

    Implements the encoder ``E_theta`` of the EEG-VID method (method §4) as a
    braindecode model. :meth:`forward` returns class logits
    ``final_layer(S_t)``; :meth:`features` returns ``S_t``.

    Parameters
    ----------
    latent_dim : int
        Size ``d`` of the latent state ``S_t``.
    emb_dim : int
        Width of both branches (``z_temp`` and ``z_stat`` have this size).
    n_heads : int
        Attention heads of the temporal Transformer; must divide ``emb_dim``.
    n_layers : int
        Layers of the temporal Transformer.
    n_spectral_bins : int
        Log-power bins per channel in the statistical branch.
    pool : int
        Average-pooling factor over time before the Transformer (ours, for CPU
        speed: 256 samples -> 64 tokens with ``pool=4``). ``1`` disables it.
    dropout : float
        Dropout in the residual blocks, the Transformer and the fusion MLP.
    n_chans, n_outputs, n_times, chs_info, input_window_seconds, sfreq
        braindecode's signal parameters (``EEGModuleMixin``); give those the others
        do not imply.

    Notes
    -----
    Temporal branch: parallel ``Conv1d`` over time with kernels 3, 7, 11 and 15
    (``emb_dim // 2`` filters each, 'same' padding), concatenated, BatchNorm,
    GELU, a 1x1 "FrontProj" convolution to ``emb_dim``, BatchNorm, GELU, channel
    squeeze-and-excitation, average pooling by ``pool``, two dilated residual
    blocks (dilation 1, then 2), a learnable positional embedding (sized for
    ``n_times // pool`` tokens, linearly interpolated if a window of another
    length comes in), a pre-norm Transformer encoder, LayerNorm and attention
    pooling -> ``z_temp``.

    Statistical branch: :func:`statistical_features` (six per-channel
    descriptors, channel correlations, binned log-power; bins over 0.5–45 Hz
    when ``sfreq`` is known) -> LayerNorm (so the branch does not depend on the
    signal's units) -> Linear -> GELU -> Linear -> ``z_stat``.

    Fusion: ``q = [z_temp, z_stat, z_temp * z_stat, |z_temp - z_stat|]`` ->
    LayerNorm -> Linear -> GELU -> Dropout -> Linear -> ``S_t``.

    References
    ----------
    .. [1] Task-guided latent predictive pretraining for EEG decoding and assistive
       target selection (the EEG-VID study); restated on the method page of the
       documentation, method §4.
    """

    #: This model exposes its latent state through :meth:`features`; the
    #: backbone adapter of :mod:`skeegvid.nn.backbone` relies on it.
    provides_latent = True

    #: Kernel sizes of the parallel temporal convolutions (method §4).
    kernel_sizes = (3, 7, 11, 15)

    def __init__(
        self,
        n_outputs: int | None = None,
        n_chans: int | None = None,
        chs_info=None,
        n_times: int | None = None,
        input_window_seconds: float | None = None,
        sfreq: float | None = None,
        *,
        latent_dim: int = 128,
        emb_dim: int = 64,
        n_heads: int = 4,
        n_layers: int = 2,
        n_spectral_bins: int = 8,
        pool: int = 4,
        dropout: float = 0.1,
    ):
        super().__init__(
            n_outputs=n_outputs,
            n_chans=n_chans,
            chs_info=chs_info,
            n_times=n_times,
            input_window_seconds=input_window_seconds,
            sfreq=sfreq,
        )
        del n_outputs, n_chans, chs_info, n_times, input_window_seconds, sfreq
        if emb_dim % n_heads != 0:
            raise ValueError(f"emb_dim ({emb_dim}) must be divisible by n_heads ({n_heads}).")
        if pool < 1:
            raise ValueError(f"pool must be a positive integer, got {pool}.")
        if self.n_times < 2 * pool:
            raise ValueError(
                f"n_times ({self.n_times}) must be at least 2 * pool ({2 * pool}) so the "
                "Transformer sees at least 2 tokens; use a longer window or a smaller pool."
            )
        self.latent_dim = latent_dim
        self.emb_dim = emb_dim
        self.n_heads = n_heads
        self.n_layers = n_layers
        self.n_spectral_bins = n_spectral_bins
        self.pool = pool
        self.dropout = dropout
        try:
            self._stat_sfreq: float | None = float(self.sfreq)
        except ValueError:  # braindecode raises when sfreq is neither given nor inferable
            self._stat_sfreq = None
        n_tokens = self.n_times // pool

        # ---- temporal branch ----
        n_branch = max(1, emb_dim // 2)
        self.temporal_convs = nn.ModuleList(
            nn.Conv1d(self.n_chans, n_branch, k, padding="same") for k in self.kernel_sizes
        )
        self.front = nn.Sequential(
            nn.BatchNorm1d(n_branch * len(self.kernel_sizes)),
            nn.GELU(),
            nn.Conv1d(n_branch * len(self.kernel_sizes), emb_dim, 1),  # "FrontProj"
            nn.BatchNorm1d(emb_dim),
            nn.GELU(),
            _SqueezeExcite(emb_dim),
        )
        self.res_blocks = nn.Sequential(
            _DilatedResidualBlock(emb_dim, dilation=1),
            _DilatedResidualBlock(emb_dim, dilation=2),
        )
        self.pos_embedding = nn.Parameter(torch.randn(1, n_tokens, emb_dim) * 0.02)
        layer = nn.TransformerEncoderLayer(
            d_model=emb_dim,
            nhead=n_heads,
            dim_feedforward=2 * emb_dim,
            dropout=dropout,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        # No dropout on the attention weights themselves: on CPU it costs as much as
        # the attention, and the residual/feed-forward dropouts remain.
        layer.self_attn.dropout = 0.0
        self.transformer = nn.TransformerEncoder(layer, n_layers, enable_nested_tensor=False)
        self.temporal_norm = nn.LayerNorm(emb_dim)
        self.attention_pool = AttentionPooling(emb_dim)

        # ---- statistical branch ----
        n_stat = n_statistical_features(self.n_chans, n_spectral_bins)
        self.stat_mlp = nn.Sequential(
            nn.LayerNorm(n_stat),
            nn.Linear(n_stat, 2 * emb_dim),
            nn.GELU(),
            nn.Linear(2 * emb_dim, emb_dim),
        )

        # ---- fusion ----
        self.fusion = nn.Sequential(
            nn.LayerNorm(4 * emb_dim),
            nn.Linear(4 * emb_dim, latent_dim),
            nn.GELU(),
            nn.Dropout(dropout),
            nn.Linear(latent_dim, latent_dim),
        )
        self.final_layer = nn.Linear(latent_dim, self.n_outputs)

    def temporal_tokens(self, x: torch.Tensor) -> torch.Tensor:
        """Transformer tokens of the temporal branch.

        These are the LayerNorm-ed Transformer outputs that attention pooling
        weighs.

        Parameters
        ----------
        x : tensor of shape (batch, n_chans, n_times)
            Windows.

        Returns
        -------
        tensor of shape (batch, n_tokens, emb_dim)
        """
        h = torch.cat([conv(x) for conv in self.temporal_convs], dim=1)
        h = self.front(h)
        if self.pool > 1:
            # Pool before the residual blocks: they then run on n_times // pool
            # steps, the dominant CPU cost otherwise (ours; the study is silent).
            h = F.avg_pool1d(h, self.pool)
        h = self.res_blocks(h)
        h = h.transpose(1, 2)  # (batch, n_tokens, emb_dim)
        pos = self.pos_embedding
        if pos.shape[1] != h.shape[1]:
            pos = F.interpolate(
                pos.transpose(1, 2), size=h.shape[1], mode="linear", align_corners=False
            ).transpose(1, 2)
        return self.temporal_norm(self.transformer(h + pos))

    def attention_weights(self, x: torch.Tensor) -> torch.Tensor:
        """Attention-pooling weights over the temporal tokens.

        Parameters
        ----------
        x : tensor of shape (batch, n_chans, n_times)
            Windows.

        Returns
        -------
        tensor of shape (batch, n_tokens)
        """
        return self.attention_pool.weights(self.temporal_tokens(x))

    def temporal_embedding(self, x: torch.Tensor) -> torch.Tensor:
        """``z_temp``, the temporal branch's output.

        Parameters
        ----------
        x : tensor of shape (batch, n_chans, n_times)
            Windows.

        Returns
        -------
        tensor of shape (batch, emb_dim)
        """
        return self.attention_pool(self.temporal_tokens(x))

    def statistical_embedding(self, x: torch.Tensor) -> torch.Tensor:
        """``z_stat``, the statistical branch's output.

        Parameters
        ----------
        x : tensor of shape (batch, n_chans, n_times)
            Windows.

        Returns
        -------
        tensor of shape (batch, emb_dim)
        """
        feats = statistical_features(x, sfreq=self._stat_sfreq, n_bins=self.n_spectral_bins)
        return self.stat_mlp(feats)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """Latent state ``S_t`` of each window, ``(batch, latent_dim)``.

        Parameters
        ----------
        x : tensor of shape (batch, n_chans, n_times)
            Windows.

        Returns
        -------
        tensor of shape (batch, latent_dim)
        """
        z_temp = self.temporal_embedding(x)
        z_stat = self.statistical_embedding(x)
        q = torch.cat([z_temp, z_stat, z_temp * z_stat, (z_temp - z_stat).abs()], dim=1)
        return self.fusion(q)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Class logits ``final_layer(S_t)``, ``(batch, n_outputs)``.

        Parameters
        ----------
        x : tensor of shape (batch, n_chans, n_times)

        Returns
        -------
        tensor of shape (batch, n_outputs)
        """
        return self.final_layer(self.features(x))

"""The Stage 1 stack and the Stage 2 heads over it (method §5–§7).

``TLPModule`` holds the online encoder (a backbone with its latent
adaptation layer), its EMA target copy, the intent branch and the latent
predictor. It consumes a :class:`~skeegvid.nn.data.ContextBatch`: every
window the histories need is encoded once by the online encoder, every
target window once by the EMA encoder, and latents are gathered by index.

Stage 2 wraps it:

- ``TLPDecoder`` (the EEG-VID path, method §6): a classifier on
  ``u_t = [S_t, c_t, w_t]``, plus the Stage 1 prediction kept for the keep
  loss (training only: inference needs only the history).
- ``WindowClassifier`` (the "TLP-" variants, method §7): a backbone under its
  original classifier head, deciding per window.
"""

from __future__ import annotations

import torch
from torch import nn

from .data import ContextBatch
from .ema import ema_update, make_ema_copy
from .losses import normalize_targets

__all__ = ["TLPDecoder", "TLPModule", "WindowClassifier", "load_matching_state"]


def _encode(encoder: nn.Module, windows: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Encode ``windows[index]`` running the encoder once per distinct window."""
    unique, inverse = torch.unique(index, return_inverse=True)
    return encoder(windows[unique])[inverse]


class TLPModule(nn.Module):
    """Task-guided latent prediction over one encoder (method §5, §7).

    Parameters
    ----------
    encoder : nn.Module
        Maps windows ``(B, C, L)`` to latents ``(B, d)``.
    intent : nn.Module
        ``history (B, K, d) -> (c (B, d), aux_logits (B, n_classes) or None)``.
    predictor : nn.Module
        ``(history (B, K, d), c (B, d)) -> (s_hat (B, d), w (B, d))``.
    target_norm : {"layer", None}, default=None
        Normalisation of the EMA targets (see
        :func:`~skeegvid.nn.losses.normalize_targets`); ``"layer"`` fixes
        their scale, as I-JEPA does, so the latent loss is comparable
        across epochs.

    Notes
    -----
    The EMA target encoder is created here as a frozen deep copy of
    ``encoder``; it stays in eval mode (no dropout, running statistics),
    and is updated only through :meth:`update_target`.
    """

    def __init__(
        self,
        encoder: nn.Module,
        intent: nn.Module,
        predictor: nn.Module,
        target_norm: str | None = None,
    ):
        super().__init__()
        normalize_targets(torch.zeros(1, 2), target_norm)  # fail early on a bad value
        self.target_norm = target_norm
        self.encoder = encoder
        self.target_encoder = make_ema_copy(encoder)
        self.intent = intent
        self.predictor = predictor
        self.target_encoder.eval()

    def train(self, mode: bool = True) -> TLPModule:  # noqa: D102 - torch API
        super().train(mode)
        self.target_encoder.eval()
        return self

    @torch.no_grad()
    def update_target(self, decay: float = 0.995) -> None:
        """EMA step: ``theta_bar <- decay * theta_bar + (1 - decay) * theta``."""
        ema_update(self.target_encoder, self.encoder, decay)

    def forward(self, batch: ContextBatch, *, with_target: bool | None = None) -> dict:
        """Run the stack on a batch of contexts.

        Parameters
        ----------
        batch : ContextBatch
        with_target : bool, optional
            Encode the target windows with the EMA encoder. Defaults to
            True; Stage 2 asks for it only in training.

        Returns
        -------
        dict
            ``history`` (B, K, d), ``s_current`` = S_t, ``c``, ``aux_logits``,
            ``s_hat``, ``w``; with targets also ``s_target`` (B, d, normalised
            by ``target_norm``, zeros where there is no next window) and
            ``has_target`` (B,) bool.
        """
        if with_target is None:
            with_target = True
        n, k = batch.history.shape
        latents = _encode(self.encoder, batch.windows, batch.history.reshape(-1))
        history = latents.reshape(n, k, -1)
        c, aux_logits = self.intent(history)
        s_hat, w = self.predictor(history, c)
        out = {
            "history": history,
            "s_current": history[:, -1],
            "c": c,
            "aux_logits": aux_logits,
            "s_hat": s_hat,
            "w": w,
        }
        if with_target:
            has_target = batch.target >= 0
            s_target = torch.zeros_like(s_hat)
            if bool(has_target.any()):
                with torch.no_grad():
                    encoded = _encode(self.target_encoder, batch.windows, batch.target[has_target])
                    norm = normalize_targets(encoded, self.target_norm)
                    s_target[has_target] = norm.to(s_hat.dtype)
            out["s_target"] = s_target.detach()
            out["has_target"] = has_target
        return out

    @staticmethod
    def features(out: dict) -> torch.Tensor:
        """Decoder input ``u_t = [S_t, c_t, w_t]`` (method §6)."""
        return torch.cat([out["s_current"], out["c"], out["w"]], dim=1)


class TLPDecoder(nn.Module):
    """EEG-VID Stage 2: classifier on ``[S_t, c_t, w_t]`` (method §6).

    Parameters
    ----------
    tlp : TLPModule
        The (pretrained or freshly initialised) Stage 1 stack, fine-tuned.
    n_outputs : int
        Number of classes.
    latent_dim : int
        Width ``d`` of the latents (the decoder input is ``3 d``).
    dropout : float, default=0.1
    keep : bool, default=True
        Encode the next window's EMA target in training, for the keep loss.
        ``False`` is the plain (no Stage 1) arm: the same architecture trained
        with supervision only, so no target encoder runs.
    """

    def __init__(
        self,
        tlp: TLPModule,
        n_outputs: int,
        latent_dim: int,
        dropout: float = 0.1,
        keep: bool = True,
    ):
        super().__init__()
        self.keep = keep
        self.tlp = tlp
        self.classifier = nn.Sequential(
            nn.LayerNorm(3 * latent_dim),
            nn.Linear(3 * latent_dim, latent_dim),
            nn.GELU(),
            nn.Dropout(dropout),
            nn.Linear(latent_dim, n_outputs),
        )

    @torch.no_grad()
    def update_target(self, decay: float = 0.995) -> None:
        """EMA step of the Stage 1 target encoder, kept during fine-tuning."""
        self.tlp.update_target(decay)

    def forward(self, batch: ContextBatch) -> dict:
        """Logits per context, and the keep-loss terms in training."""
        # The future window feeds only the keep loss, only in training.
        out = self.tlp(batch, with_target=self.training and self.keep)
        out["logits"] = self.classifier(TLPModule.features(out))
        return out


class WindowClassifier(nn.Module):
    """A backbone deciding per window (the plain and "TLP-" backbones, method §7).

    Parameters
    ----------
    backbone : nn.Module
        A braindecode model under its original classifier head.
    """

    def __init__(self, backbone: nn.Module):
        super().__init__()
        self.backbone = backbone

    def forward(self, batch: ContextBatch) -> dict:
        """Logits of each sample's current window."""
        return {"logits": self.backbone(batch.windows[batch.current])}


def load_matching_state(
    target: nn.Module, state: dict, *, skip_prefixes: tuple[str, ...] = ("final_layer",)
) -> list[str]:
    """Copy the entries of ``state`` whose name and shape match ``target``.

    Used to put a Stage 1 backbone body under a freshly built original head.

    Parameters
    ----------
    target : nn.Module
        Receives the weights (in place).
    state : dict
        A ``state_dict`` of the pretrained encoder.
    skip_prefixes : tuple of str
        Names never copied (the classifier head).

    Returns
    -------
    list of str
        Names of ``target``'s entries that were NOT loaded (kept at init).
    """
    own = target.state_dict()
    loaded = {}
    for name, tensor in state.items():
        if name.startswith(skip_prefixes):
            continue
        if name in own and own[name].shape == tensor.shape:
            loaded[name] = tensor
    target.load_state_dict(loaded, strict=False)
    return sorted(set(own) - set(loaded))

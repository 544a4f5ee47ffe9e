"""Window-by-window inference of a fitted estimator, with an incremental encoder cache.

Offline, each call of ``predict_proba`` on a trial of T windows encodes all T
windows and builds the K-window history of each (method §2). Online, windows
arrive one at a time and every history overlaps the previous one in K - 1
windows, so :class:`IncrementalModel` encodes each new window ONCE, keeps the
latents of the last K - 1 windows (:class:`LatentCache`), and runs only the
intent branch, the predictor and the classifier on the cached ``(K, d)``
history (method §5–§6). The first window of a segment (a trial, or the start of
the stream) is left-padded with itself, exactly as offline.

Backbones deciding per window (EEGNet, ... and their "TLP-" variants) need no
history: their network runs on the new window alone.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..scaling import InputScaling

__all__ = ["IncrementalModel", "LatentCache", "split_estimator"]


def split_estimator(estimator):
    """Load if needed, and split a fitted model into its preprocessing and decoder.

    Parameters
    ----------
    estimator : estimator, Pipeline or path
        A fitted :class:`~skeegvid.EEGVIDClassifier` (or any skeegvid window
        decoder), a fitted Pipeline ending in one, or a path that
        :func:`skeegvid.load` reads.

    Returns
    -------
    steps : list of (name, transformer)
        The fitted transformers before the decoder (empty without a Pipeline).
    decoder : estimator
        The final, fitted estimator (it has ``module_``).
    """
    if isinstance(estimator, str | Path):
        from ..persistence import load

        estimator = load(estimator)
    steps = list(getattr(estimator, "steps", []))
    decoder = steps[-1][1] if steps else estimator
    if not hasattr(decoder, "module_"):
        raise TypeError(
            f"Online decoding needs a fitted skeegvid decoder (with module_), got "
            f"{type(decoder).__name__}; fit it first, or pass the path of a skeegvid.save."
        )
    if not hasattr(decoder, "classes_"):
        raise TypeError(f"{type(decoder).__name__} is not a classifier (no classes_).")
    return steps[:-1], decoder


class LatentCache:
    """The latents of the last ``n_history - 1`` windows of the current segment.

    Parameters
    ----------
    n_history : int
        History length K.
    """

    def __init__(self, n_history: int):
        self.n_history = int(n_history)
        self._latents: deque = deque(maxlen=max(self.n_history - 1, 0))
        self._fresh = True
        self.n_encoded_ = 0

    def reset(self) -> None:
        """Start a new segment: the next window is its first."""
        self._latents.clear()
        self._fresh = True

    @property
    def fresh(self) -> bool:
        """True before the first window of a segment."""
        return self._fresh

    def previous(self, latent_dim: int) -> tuple[torch.Tensor, torch.Tensor]:
        """``(prev (1, K - 1, d), first (1, 1, 1))`` for the next window's history.

        ``first`` is 1 for the first window of a segment, whose history is
        the window itself repeated (left padding, method §2).

        Parameters
        ----------
        latent_dim : int
            ``d``, for the zeros of an empty cache.

        Returns
        -------
        prev : tensor of shape (1, K - 1, d)
        first : tensor of shape (1, 1, 1)
        """
        if self._fresh:
            return torch.zeros(1, self.n_history - 1, latent_dim), torch.ones(1, 1, 1)
        return torch.stack(tuple(self._latents))[None], torch.zeros(1, 1, 1)

    def push(self, latent: torch.Tensor) -> None:
        """Remember the latent ``(d,)`` of the window just encoded.

        Parameters
        ----------
        latent : tensor of shape (d,)
        """
        if self._fresh:
            self._latents.extend([latent] * (self._latents.maxlen or 0))
            self._fresh = False
        else:
            self._latents.append(latent)
        self.n_encoded_ += 1


class _TLPStep(nn.Module):
    """One EEG-VID decision: encode the new window, reuse the cached history."""

    def __init__(self, decoder: nn.Module):
        super().__init__()
        self.encoder = decoder.tlp.encoder
        self.intent = decoder.tlp.intent
        self.predictor = decoder.tlp.predictor
        self.classifier = decoder.classifier

    def forward(self, x, prev, first):
        z = self.encoder(x)  # (1, d): the only encoder run
        history = torch.cat([prev, z[:, None]], dim=1)
        history = history * (1.0 - first) + z[:, None] * first  # padding of a first window
        c, _ = self.intent(history)
        _, w = self.predictor(history, c)
        logits = self.classifier(torch.cat([z, c, w], dim=1))  # u_t = [S_t, c_t, w_t]
        return z, logits


class _WindowStep(nn.Module):
    """One decision of a per-window backbone."""

    def __init__(self, decoder: nn.Module):
        super().__init__()
        self.backbone = decoder.backbone

    def forward(self, x):
        return self.backbone(x)


class IncrementalModel:
    """Decide window by window with a fitted decoder.

    Parameters
    ----------
    decoder : estimator
        A fitted skeegvid decoder (``module_``, ``classes_``, ``n_history``,
        ``window_size_``, ``n_chans_`` and the input scaling).
    cache : bool, default=True
        Reuse the latents of earlier windows (EEG-VID). False re-runs the
        whole network on the K-window history each time, as offline: slower,
        the same decisions (to float rounding).
    accelerate : bool, default=True
        Run an exact, faster inference copy of the network (see
        :mod:`skeegvid.online.accel`); False runs the estimator's network as is.

    Attributes
    ----------
    kind : {"tlp", "window", "generic"}
        How decisions are computed: the cached EEG-VID step, a per-window
        backbone, or the whole network on the history (``cache=False`` or an
        unknown network).
    """

    def __init__(self, decoder, *, cache: bool = True, accelerate: bool = True):
        from ..nn.tlp import TLPDecoder, WindowClassifier

        self.decoder = decoder
        module = decoder.module_
        self.n_chans = int(decoder.n_chans_)
        self.window_size = int(decoder.window_size_)
        self.n_history = int(getattr(decoder, "n_history", 1))
        center = getattr(decoder, "input_center_", None)
        self._scaling = (
            None if center is None else InputScaling(center=center, scale=decoder.input_scale_)
        )
        if cache and isinstance(module, TLPDecoder) and self.n_history >= 2:
            self.kind = "tlp"
        elif isinstance(module, WindowClassifier):
            self.kind = "window"
        else:
            self.kind = "generic"
        self.cache = LatentCache(self.n_history)
        self._windows: deque = deque(maxlen=self.n_history)
        self.accelerated = False
        if self.kind == "generic":
            self._module = module
            self._step = None
            return
        net = _build_step(module, self.kind, accelerate)
        if self.kind == "tlp":
            self.latent_dim = int(net.classifier[1].in_features // 3)
            prev = torch.zeros(1, self.n_history - 1, self.latent_dim)
            example = (torch.randn(1, self.n_chans, self.window_size), prev, torch.zeros(1, 1, 1))
        else:
            example = (torch.randn(1, self.n_chans, self.window_size),)
        if accelerate:
            from .accel import trace_step

            self._step = trace_step(net, example)
        else:
            self._step = net
        self.accelerated = self._step is not net

    def reset(self) -> None:
        """Start a new segment (trial): forget the history."""
        self.cache.reset()
        self._windows.clear()

    def prepare(self, window: np.ndarray) -> np.ndarray:
        """The window as the network sees it: float32, the estimator's input scaling.

        Parameters
        ----------
        window : ndarray of shape (n_chans, window_size)
            One preprocessed window.

        Returns
        -------
        ndarray of shape (1, n_chans, window_size), float32
        """
        w = np.asarray(window, dtype=np.float32)[None]  # validated trials are float32
        return w if self._scaling is None else self._scaling.apply(w)

    def step(self, window: np.ndarray) -> np.ndarray:
        """Logits of the next window of the current segment.

        Parameters
        ----------
        window : ndarray of shape (n_chans, window_size)
            A preprocessed window.

        Returns
        -------
        ndarray of shape (n_classes,), float64
        """
        x = torch.from_numpy(self.prepare(window))
        with torch.inference_mode():
            if self.kind == "tlp":
                prev, first = self.cache.previous(self.latent_dim)
                z, logits = self._step(x, prev, first)
                self.cache.push(z[0].clone())
            elif self.kind == "window":
                logits = self._step(x)
            else:
                logits = self._generic(x)
        return logits[0].double().numpy()

    def _generic(self, x: torch.Tensor) -> torch.Tensor:
        from ..nn.data import EventCollator

        self._windows.append(x[0])
        windows = torch.stack(tuple(self._windows))
        batch, _ = EventCollator(self.n_history, include_last=True)([(windows, -1)])
        was_training = self._module.training
        self._module.eval()
        try:
            out = self._module(batch)["logits"]
        finally:
            self._module.train(was_training)
        return out[-1:]


def _build_step(module: nn.Module, kind: str, accelerate: bool) -> nn.Module:
    from .accel import inference_copy

    source = inference_copy(module, rewrite=accelerate)
    return _TLPStep(source) if kind == "tlp" else _WindowStep(source)

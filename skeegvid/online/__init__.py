"""Online decoding: a fitted skeegvid model on a live EEG stream, window by window.

Built on mne-lsl (``pip install "skeegvid[online]"``), which ships liblsl:

- :class:`CausalPreprocessor` — the study's preprocessing, causal, with the
  filter state carried across chunks (same parameters as the fitted Pipeline);
- :class:`CausalBandPass` — that chain as a training step
  (``make_preprocessing(sfreq, causal=True)``: trained as deployed);
- :class:`SampleRing` / :class:`WindowSchedule` — the ring buffer that cuts
  1-s windows as samples arrive, back to back or from each marker;
- :class:`IncrementalModel` / :class:`LatentCache` — each new window encoded
  once, the K-window history latents reused;
- :class:`OnlineDecoder` — all of it on a :class:`mne_lsl.stream.StreamLSL`
  (or a stream name), decisions with timestamps to a callback or an iterator;
- :class:`DecisionOutlet` — every decision out as an LSL stream (``outlet=``);
- :func:`replay` — a recording played through :class:`mne_lsl.player.PlayerLSL`
  on localhost (or pushed in-process as fast as possible) and decoded live.

See ``docs/online.md``; the command line is ``skeegvid online``.
"""

from __future__ import annotations

import importlib

#: Public name -> module (imported on first use: ``skeegvid online --help`` stays light).
_LAZY = {
    "ALIGNMENTS": "decoder",
    "CausalBandPass": "training",
    "CausalPreprocessor": "causal",
    "ChannelMismatchError": "source",
    "DecisionOutlet": "outlet",
    "IncrementalModel": "model",
    "LatentCache": "model",
    "OnlineDecoder": "decoder",
    "OnlineWarning": "results",
    "ReplayResult": "playback",
    "RunningAccuracy": "results",
    "SampleRing": "buffer",
    "TrialDecision": "results",
    "WindowDecision": "results",
    "WindowSchedule": "buffer",
    "latency_summary": "results",
    "offline_reference": "playback",
    "replay": "playback",
    "split_estimator": "model",
    "trials_to_raw": "playback",
}

__all__ = [
    "ALIGNMENTS",
    "CausalBandPass",
    "CausalPreprocessor",
    "ChannelMismatchError",
    "DecisionOutlet",
    "IncrementalModel",
    "LatentCache",
    "OnlineDecoder",
    "OnlineWarning",
    "ReplayResult",
    "RunningAccuracy",
    "SampleRing",
    "TrialDecision",
    "WindowDecision",
    "WindowSchedule",
    "latency_summary",
    "offline_reference",
    "replay",
    "split_estimator",
    "trials_to_raw",
]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(__all__)

"""skeegvid: task-guided latent predictive pretraining (EEG-VID) for EEG decoding.

The estimators follow scikit-learn's API and wrap braindecode models:

- :class:`TLPPretrainer` — Stage 1, a transformer giving trial embeddings;
- :class:`EEGVIDClassifier` — Stage 2, window- and trial-level decoding;
- :class:`CandidateSelector` — candidate-constrained target selection;
- :func:`make_pipeline` — a Pipeline that also routes the per-window methods;
- :func:`save` / :func:`load` — the pickle-free format (:mod:`skeegvid.persistence`).

Heavy dependencies (torch, braindecode, MOABB) load on first use.

The method is that of "Task-guided latent predictive pretraining for EEG
decoding and assistive target selection" (the EEG-VID study). The method page
of the documentation restates it in numbered sections, which the docstrings
cite as "method §N"; it also sets our measured results beside the study's.
"""

from __future__ import annotations

import importlib

from ._version import __version__

__all__ = [
    "CandidateSelector",
    "EEGNetv4",
    "EEGVIDClassifier",
    "EEGVIDEncoder",
    "TLPPretrainer",
    "WindowPipeline",
    "__version__",
    "calibrate",
    "load",
    "make_pipeline",
    "make_preprocessing",
    "save",
]

_LAZY = {
    "TLPPretrainer": ("skeegvid.pretrain", "TLPPretrainer"),
    "EEGVIDClassifier": ("skeegvid.classifier", "EEGVIDClassifier"),
    "calibrate": ("skeegvid.classifier", "calibrate"),
    "CandidateSelector": ("skeegvid.selection", "CandidateSelector"),
    "EEGVIDEncoder": ("skeegvid.nn.encoder", "EEGVIDEncoder"),
    "make_preprocessing": ("skeegvid.preprocessing", "make_preprocessing"),
    "make_pipeline": ("skeegvid.pipeline", "make_pipeline"),
    "WindowPipeline": ("skeegvid.pipeline", "WindowPipeline"),
    # as braindecode and skops users expect: skeegvid.save(est, path), skeegvid.load(path)
    "save": ("skeegvid.persistence", "save"),
    "load": ("skeegvid.persistence", "load"),
}


def __getattr__(name: str):
    if name == "EEGNetv4":
        # braindecode renamed EEGNetv4 to EEGNet; keep the old name importable.
        from ._runtime import known_warnings_hidden

        with known_warnings_hidden():  # braindecode warns while importing
            from braindecode.models import EEGNet

        return EEGNet
    if name in _LAZY:
        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'skeegvid' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)

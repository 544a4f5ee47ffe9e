"""One step of :class:`~skeegvid.online.OnlineDecoder`: preprocess a chunk, decide a window.

The decoder is passed first: these are its methods, kept
apart so that each module has one job. A window whose data is corrupt is
decided as :func:`~skeegvid.online.health.window_flags` says: flagged, with
no label, and the encoder's history restarts after a non-finite one.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.special import log_softmax

from .health import alarm, check_units, window_flags
from .results import OnlineWarning, WindowDecision

__all__ = ["decide_window", "preprocess"]


def preprocess(decoder, raw: np.ndarray) -> np.ndarray:
    """Run the causal chain on raw samples; report filter resets and out-of-range values."""
    pre = decoder.preprocessor
    resets, big = pre.n_resets_, pre.n_out_of_range_
    x = pre.process(raw)
    if pre.n_resets_ > resets:
        decoder.faults_["filter_reset"] += 1
        warnings.warn(
            "The filter state went non-finite (NaN or inf reached the filters): it is "
            "reset; the windows holding those samples are flagged.",
            OnlineWarning,
            stacklevel=5,
        )
    decoder.faults_["out_of_range"] += pre.n_out_of_range_ - big
    alarm(
        decoder,
        "out_of_range",
        pre.n_out_of_range_ > big,
        f"{pre.n_out_of_range_ - big} values beyond max_abs={pre.max_abs:g} (a corrupt "
        "device, or units): they are repaired as missing values.",
        stacklevel=6,
    )
    return x


def decide_window(decoder, seg, start: int, stop: int, received: float) -> WindowDecision:
    """Decide window ``start:stop`` of segment ``seg``; flag it when its data is corrupt."""
    window, ts, n_filled = decoder.ring.get(start, stop)
    n_repaired = decoder.ring.n_repaired(start, stop)
    if seg.n_cut == 0:
        decoder.model.reset()
    finite = np.isfinite(window).all()
    logits = decoder.model.step(window) if finite else np.full(len(decoder.classes_), np.nan)
    flags = window_flags(decoder, window, logits, n_repaired)
    if "nonfinite" in flags:
        decoder.model.reset()  # a non-finite latent would spoil the next K - 1 histories
    elif not decoder._units_checked and decoder._n_windows >= 2:
        check_units(decoder, window)
    logp = log_softmax(logits)
    decided = time.perf_counter()
    lag = None if decoder._clock is None else decoder._clock() - float(ts[-1])
    centre = start + decoder.window_size // 2
    label = seg.label if decoder.align == "markers" else decoder._markers.label_at(centre)
    decision = WindowDecision(
        index=decoder._n_windows,
        segment=seg.id,
        position=seg.n_cut,
        start=start,
        t_start=float(ts[0]),
        t_end=float(ts[-1]),
        label=None if flags else decoder.classes_[int(np.argmax(logp))],
        proba=np.exp(logp),
        true_label=label,
        latency=decided - received,
        lag=lag,
        n_filled=n_filled,
        n_repaired=n_repaired,
        flags=flags,
    )
    decoder._n_windows += 1
    seg.n_cut += 1
    seg.logp.append(logp)
    seg.decisions.append(decision)
    return decision

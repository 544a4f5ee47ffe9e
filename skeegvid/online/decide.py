"""Steps of :class:`~skeegvid.online.OnlineDecoder`: preprocess, open trials, cut and decide.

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
from .results import OnlineWarning, WindowDecision, trial_decision

__all__ = ["cut_windows", "decide_window", "preprocess", "resolve_markers"]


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


def resolve_markers(decoder) -> None:
    """Open a trial segment for each marker whose samples arrived (``align="markers"``)."""
    for description, ts, onset, label in decoder._markers.resolve(decoder.ring):
        starts_trial = (
            description in decoder.trial_markers
            if decoder.trial_markers is not None
            else label is not None
        )
        if decoder.align == "markers" and starts_trial:
            start = onset + int(round(decoder.tmin * decoder.sfreq))
            if start < decoder.ring.oldest:
                decoder.faults_["late_marker"] += 1
                warnings.warn(
                    f"Marker {description!r} at t={ts:.3f} arrived after its samples "
                    "left the buffer; its trial is skipped (raise bufsize).",
                    OnlineWarning,
                    stacklevel=5,
                )
                continue
            for seg in decoder._segments:
                seg.close(start)
            decoder._new_segment(start, decoder.trial_windows, label)


def cut_windows(decoder, received: float) -> list:
    """Decide every window (and trial) the buffer now completes."""
    out = []
    while decoder._segments:
        seg = decoder._segments[0]
        nxt = seg.next_window()
        if nxt is None:
            if seg.stop is None and seg.n_windows is None:
                break  # an open segment waits for more samples
            decoder._segments.popleft()
            if decoder.align == "markers" and seg.logp:  # a trial ended
                out.append(trial_decision(seg, decoder.classes_, decoder.decision))
            continue
        start, stop = nxt
        if stop > decoder.ring.n_total:
            break
        if start < decoder.ring.oldest:
            seg.n_cut += 1  # fell out of the buffer (a marker far in the past)
            decoder.n_skipped_ += 1
            warnings.warn(
                f"The window at samples {start}:{stop} left the buffer before it could "
                f"be decided; it is skipped ({decoder.n_skipped_} so far; raise bufsize).",
                OnlineWarning,
                stacklevel=5,
            )
            continue
        out.append(decoder._decide(seg, start, stop, received))
    return out

"""Stream health checks of :class:`~skeegvid.online.OnlineDecoder`: gaps and units.

A gap in the timestamps means the stream dropped samples (a lost chunk, a
device hiccup, a buffer overflow). Up to ``max_fill`` seconds are filled by
holding the last raw sample, so that the windows keep their place in time and
the filters see a flat stretch rather than a jump; the decisions on windows
holding filled samples report ``n_filled``. A longer gap restarts the filters
and the history. Every case is reported with an :class:`OnlineWarning`.
"""

from __future__ import annotations

import warnings

import numpy as np

from .results import OnlineWarning

__all__ = ["check_chunk", "check_gap", "check_units"]


def check_chunk(decoder, data, timestamps=None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Check one pushed chunk, give it timestamps, and cut it at the gaps inside it.

    A pull from a stream can hold a gap (a chunk lost between two that arrived
    together); :func:`check_gap` sees only the gap before a chunk, so the
    chunk is cut there and each piece goes through it alone.

    Parameters
    ----------
    decoder : OnlineDecoder
    data : array-like of shape (n_chans, n_samples)
    timestamps : array-like of shape (n_samples,), optional
        Default: regular, continuing from the last chunk.

    Returns
    -------
    list of (data, timestamps)
        The pieces in order (none for an empty chunk).
    """
    data = np.asarray(data, dtype=np.float64)
    if data.ndim != 2 or data.shape[0] != decoder.n_chans:
        raise ValueError(
            f"Expected a chunk of shape ({decoder.n_chans} channels, n_samples), got "
            f"{data.shape}: the model was fitted on {decoder.n_chans} channels."
        )
    n = data.shape[1]
    if n == 0:
        return []
    if timestamps is None:
        last = decoder._last_ts
        first = 0.0 if last is None else last + 1.0 / decoder.sfreq
        timestamps = first + np.arange(n) / decoder.sfreq
    timestamps = np.asarray(timestamps, dtype=np.float64)
    if timestamps.shape != (n,):
        raise ValueError(f"{n} samples but {timestamps.size} timestamps.")
    step = np.diff(timestamps) - 1.0 / decoder.sfreq
    cuts = np.flatnonzero(np.abs(step) > decoder.gap_tolerance) + 1
    bounds = [0, *cuts.tolist(), n]
    return [(data[:, a:b], timestamps[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]


def check_gap(decoder, data: np.ndarray, timestamps: np.ndarray):
    """Report a gap in the timestamps; fill it, or restart after a long one.

    Returns
    -------
    data, timestamps : ndarray
        With the filled samples first, if any.
    filled : ndarray of bool or None
        Which samples were filled.
    """
    if decoder._last_ts is None:
        return data, timestamps, None
    gap = float(timestamps[0] - decoder._last_ts) - 1.0 / decoder.sfreq
    if gap < -decoder.gap_tolerance:
        warnings.warn(
            f"Timestamps went back by {-gap:.3f} s at t={timestamps[0]:.3f}: the stream "
            "restarted or its clock jumped; decoding goes on.",
            OnlineWarning,
            stacklevel=3,
        )
        return data, timestamps, None
    if gap <= decoder.gap_tolerance:
        return data, timestamps, None
    n_missing = int(round(gap * decoder.sfreq))
    decoder.n_dropped_ += n_missing
    if gap > decoder.max_fill:
        warnings.warn(
            f"{n_missing} samples ({gap:.2f} s) are missing before t={timestamps[0]:.3f} "
            f"(more than max_fill={decoder.max_fill:g} s): the stream dropped data; the "
            "filters and the history restart.",
            OnlineWarning,
            stacklevel=3,
        )
        decoder._restart()
        return data, timestamps, None
    warnings.warn(
        f"{n_missing} samples ({gap:.3f} s) are missing before t={timestamps[0]:.3f}: "
        "the stream dropped a chunk; they are filled with the last value and the "
        "windows holding them report n_filled.",
        OnlineWarning,
        stacklevel=3,
    )
    fill = np.repeat(decoder._last_raw[:, None], n_missing, axis=1)
    fill_ts = decoder._last_ts + np.arange(1, n_missing + 1) / decoder.sfreq
    flags = np.r_[np.ones(n_missing, bool), np.zeros(data.shape[1], bool)]
    return np.hstack([fill, data]), np.r_[fill_ts, timestamps], flags


def check_units(decoder, window: np.ndarray) -> None:
    """Warn once when the model's input is far from unit scale (V vs µV)."""
    decoder._units_checked = True
    std = float(np.std(decoder.model.prepare(window)))
    if 0 < std < 1e-3 or std > 1e3 or std == 0:
        hint = "" if std == 0 else f" (e.g. unit_scale={10 ** -round(np.log10(std)):g})"
        warnings.warn(
            f"The model's input has a standard deviation of {std:.3g}, not about 1: the "
            "stream's units differ from the training data's (V vs µV?). Pass unit_scale="
            f"{hint}.",
            OnlineWarning,
            stacklevel=4,
        )

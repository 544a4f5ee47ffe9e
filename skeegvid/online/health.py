"""Stream health checks of :class:`~skeegvid.online.OnlineDecoder`: gaps, rate, units, data.

A gap in the timestamps means the stream dropped samples (a lost chunk, a
device hiccup, a buffer overflow). Up to ``max_fill`` seconds are filled by
holding the last raw sample, so that the windows keep their place in time and
the filters see a flat stretch rather than a jump; the decisions on windows
holding filled samples report ``n_filled``. A longer gap restarts the filters
and the history. Every case is reported with an :class:`OnlineWarning`.

Corrupt data never becomes a decision: a chunk with non-finite timestamps is
dropped; a window whose input or probabilities are not finite, or holds more
than ``max_repaired`` repaired values, is flagged (``label=None``) and
counted in ``faults_``; a declared rate the timestamps contradict is reported.
Recurring faults warn once per episode (again after the stream was healthy).
"""

from __future__ import annotations

import warnings

import numpy as np

from .results import OnlineWarning

__all__ = ["alarm", "check_chunk", "check_gap", "check_rate", "check_units", "window_flags"]


def alarm(decoder, key: str, active: bool, message: str, stacklevel: int = 4) -> None:
    """Warn when fault ``key`` starts (once per episode); forget it when it ends."""
    if not active:
        decoder._alarms.discard(key)
    elif key not in decoder._alarms:
        decoder._alarms.add(key)
        warnings.warn(message, OnlineWarning, stacklevel=stacklevel)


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
    if not np.isfinite(timestamps).all():
        decoder.faults_["bad_timestamps"] += 1
        warnings.warn(
            f"A chunk of {n} samples has {np.count_nonzero(~np.isfinite(timestamps))} "
            "non-finite timestamps (NaN or inf): the chunk is dropped.",
            OnlineWarning,
            stacklevel=3,
        )
        return []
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
        decoder._rate_track.clear()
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


def check_rate(decoder, timestamps: np.ndarray) -> None:
    """Compare the declared rate with the timestamps' over the last ``rate_span`` seconds.

    A stream that declares 64 Hz but sends 128 would be cut into 0.5-s
    "1-s" windows without a word; a warning says so past ``rate_tolerance``
    (relative). The measured rate is kept in ``measured_sfreq_``.
    """
    track, n0 = decoder._rate_track, decoder.ring.n_total
    track.append((n0, float(timestamps[0])))  # one chunk alone can span the whole check
    track.append((n0 + timestamps.size - 1, float(timestamps[-1])))
    need = decoder.rate_span * decoder.sfreq
    while len(track) > 2 and track[-1][0] - track[1][0] >= need:
        track.popleft()
    dn, dt = track[-1][0] - track[0][0], track[-1][1] - track[0][1]
    if dn < need:
        return
    rate = dn / dt if dt > 0 else np.inf
    decoder.measured_sfreq_ = rate
    off = not abs(rate / decoder.sfreq - 1) <= decoder.rate_tolerance
    if off and "rate" not in decoder._alarms:
        decoder.faults_["rate"] += 1  # one per episode
    stuck = not rate < 100 * decoder.sfreq  # inf, or only the clock correction moves
    shown = "do not advance" if stuck else f"run at {rate:.4g} Hz"
    alarm(
        decoder,
        "rate",
        off,
        f"The stream declares {decoder.sfreq:g} Hz but its timestamps {shown} over the "
        f"last {dn} samples: its windows are not {decoder.window_size / decoder.sfreq:g} s "
        "long (wrong nominal rate, or broken timestamps).",
    )


def window_flags(decoder, window: np.ndarray, logits: np.ndarray, n_repaired: int) -> tuple:
    """The flags of one window decision (see :class:`~skeegvid.online.WindowDecision`)."""
    flags = []
    if not (np.isfinite(window).all() and np.isfinite(logits).all()):
        flags.append("nonfinite")
    if n_repaired > decoder.max_repaired * window.size:
        flags.append("repaired")
    for key in flags:
        decoder.faults_[key] += 1
    alarm(
        decoder,
        "nonfinite",
        "nonfinite" in flags,
        "A window's input or class probabilities are not finite (corrupt samples "
        "upstream): it is flagged (label=None) and the history restarts after it.",
        stacklevel=5,
    )
    alarm(
        decoder,
        "repaired",
        "repaired" in flags,
        f"{n_repaired} of the {window.size} values of a window were NaN, inf or out "
        f"of range and were repaired (more than max_repaired={decoder.max_repaired:g}): "
        "its decision is flagged (label=None). Is an electrode off, or the stream broken?",
        stacklevel=5,
    )
    return tuple(flags)


def check_units(decoder, window: np.ndarray) -> None:
    """Warn once when the model's input is far from unit scale (V vs µV)."""
    decoder._units_checked = True
    with np.errstate(over="ignore", invalid="ignore"):
        std = float(np.std(decoder.model.prepare(window).astype(np.float64)))
    if not np.isfinite(std):  # a flagged window: nothing to say about units
        decoder._units_checked = False
        return
    if 0 < std < 1e-3 or std > 1e3 or std == 0:
        hint = "" if std == 0 else f" (e.g. unit_scale={10 ** -round(np.log10(std)):g})"
        warnings.warn(
            f"The model's input has a standard deviation of {std:.3g}, not about 1: the "
            "stream's units differ from the training data's (V vs µV?). Pass unit_scale="
            f"{hint}.",
            OnlineWarning,
            stacklevel=4,
        )

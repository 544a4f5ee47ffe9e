"""Trials, windows and contexts (method §1–§2).

A trial is one *event*: a stretch of EEG with one label. It is cut into
non-overlapping windows, and each window gets a history of the ``n_history``
windows that end at it, left-padded with the event's first window. Stage 1
pairs a history with the NEXT window of the same event.

Windows are numbered consecutively across events (event 0 first), so a
context is a handful of integer indices into one flat bank of windows; the
models gather windows by index instead of copying them per context.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from sklearn.utils import check_random_state

__all__ = [
    "Contexts",
    "cut_events",
    "event_offsets",
    "event_rows",
    "event_train_val_split",
    "make_contexts",
    "make_windows",
    "n_windows_per_trial",
    "to_windows",
    "trial_index",
]


class Contexts(NamedTuple):
    """Integer indices of the windows that make up each context.

    Attributes
    ----------
    history : ndarray of shape (n_samples, n_history)
        Window indices of each history, oldest first; the last column is the
        current window.
    current : ndarray of shape (n_samples,)
        Index of the current window ``t``.
    target : ndarray of shape (n_samples,)
        Index of the next window ``t + 1`` of the same event, or ``-1`` when
        there is none (only with ``include_last=True``).
    event : ndarray of shape (n_samples,)
        Index of the event each sample belongs to.
    """

    history: np.ndarray
    current: np.ndarray
    target: np.ndarray
    event: np.ndarray


def n_windows_per_trial(n_times: int, window_size: int) -> int:
    """Number of whole non-overlapping windows in a trial of ``n_times`` samples.

    Raises
    ------
    ValueError
        If the trial is shorter than one window.
    """
    n_times = int(n_times)
    window_size = int(window_size)
    if window_size < 1:
        raise ValueError(f"window_size must be a positive integer, got {window_size}.")
    if n_times < window_size:
        raise ValueError(
            f"Trials have {n_times} samples, shorter than one window of {window_size} "
            "samples; use longer trials or a smaller window_size."
        )
    return n_times // window_size


def make_windows(X: np.ndarray, window_size: int) -> np.ndarray:
    """Cut trials into consecutive non-overlapping windows.

    Parameters
    ----------
    X : array-like of shape (n_trials, n_chans, n_times)
        Trials.
    window_size : int
        Samples per window. A trailing remainder shorter than a window is
        dropped.

    Returns
    -------
    windows : ndarray of shape (n_trials, n_windows, n_chans, window_size)
        A view of ``X`` where possible (no copy of the data).

    Raises
    ------
    ValueError
        If ``X`` is not 3-D or its trials are shorter than one window.
    """
    X = np.asarray(X)
    if X.ndim != 3:
        raise ValueError(
            f"Expected trials of shape (n_trials, n_chans, n_times), got an array with "
            f"{X.ndim} dimension(s) and shape {X.shape}."
        )
    n_trials, n_chans, n_times = X.shape
    n_win = n_windows_per_trial(n_times, window_size)
    cut = X[:, :, : n_win * window_size]
    # (trials, chans, windows, size) -> (trials, windows, chans, size); a view.
    return cut.reshape(n_trials, n_chans, n_win, window_size).transpose(0, 2, 1, 3)


def event_offsets(n_windows: Sequence[int]) -> np.ndarray:
    """Global index of the first window of each event (length ``n_events + 1``)."""
    counts = _check_counts(n_windows)
    return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def to_windows(X, window_size: int) -> tuple[np.ndarray, np.ndarray]:
    """Cut validated trials into one flat bank of windows.

    Parameters
    ----------
    X : ndarray (n_trials, n_chans, n_times) or list of 2-D arrays
        Trials, already validated (:func:`skeegvid.validation.check_trials`).
    window_size : int

    Returns
    -------
    windows : ndarray of shape (n_windows_total, n_chans, window_size), float32
        Windows of all trials, trial by trial (contiguous, one copy).
    n_windows : ndarray of shape (n_trials,)
        Number of windows of each trial.
    """
    if isinstance(X, np.ndarray):
        win = make_windows(X, window_size)
        n_trials, n_win = win.shape[:2]
        bank = np.ascontiguousarray(win.reshape(n_trials * n_win, *win.shape[2:]))
        return bank, np.full(n_trials, n_win, dtype=np.int64)
    pieces = [make_windows(t[None], window_size)[0] for t in X]
    counts = np.array([len(p) for p in pieces], dtype=np.int64)
    return np.ascontiguousarray(np.concatenate(pieces)), counts


def trial_index(n_windows: Sequence[int]) -> np.ndarray:
    """Trial (event) index of every window of a bank, in bank order."""
    counts = np.asarray(n_windows, dtype=np.int64)
    return np.repeat(np.arange(len(counts)), counts)


def event_rows(n_windows: Sequence[int], events) -> np.ndarray:
    """Rows of the window bank that belong to ``events`` (in the order given)."""
    offsets = event_offsets(n_windows)
    events = np.asarray(events, dtype=np.int64)
    if len(events) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.concatenate([np.arange(offsets[e], offsets[e + 1]) for e in events])


def make_contexts(
    n_windows: Sequence[int], n_history: int = 4, *, include_last: bool = False
) -> Contexts:
    """Build the history/target indices of every context, event by event.

    Parameters
    ----------
    n_windows : sequence of int
        Number of windows of each event, in order. Windows are numbered
        consecutively across events, event 0 first.
    n_history : int, default=4
        Length ``K`` of a history ``[t-K+1, ..., t]``.
    include_last : bool, default=False
        If False (Stage 1), one sample per window that has a next window in
        the same event. If True (decoding), one sample per window, the last
        window of each event included with ``target = -1``.

    Returns
    -------
    Contexts
        ``history``, ``current``, ``target`` and ``event`` index arrays.

    Examples
    --------
    >>> ctx = make_contexts([4, 2])
    >>> ctx.current.tolist(), ctx.target.tolist()
    ([0, 1, 2, 4], [1, 2, 3, 5])
    >>> ctx.history.tolist()
    [[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 2], [4, 4, 4, 4]]
    """
    counts = _check_counts(n_windows)
    if int(n_history) < 1:
        raise ValueError(f"n_history must be a positive integer, got {n_history}.")
    n_history = int(n_history)
    starts = event_offsets(counts)[:-1]
    per_event = counts if include_last else np.maximum(counts - 1, 0)
    event = np.repeat(np.arange(len(counts)), per_event)
    # Position of each sample's current window inside its event.
    first_sample = np.concatenate([[0], np.cumsum(per_event)])[:-1]
    pos = np.arange(per_event.sum()) - np.repeat(first_sample, per_event)
    start = starts[event]
    current = start + pos
    lags = np.arange(-n_history + 1, 1)
    # Left padding: positions before the event start repeat its first window.
    history = start[:, None] + np.maximum(pos[:, None] + lags[None, :], 0)
    has_next = pos + 1 < counts[event]
    target = np.where(has_next, current + 1, -1)
    return Contexts(
        history.astype(np.int64),
        current.astype(np.int64),
        target.astype(np.int64),
        event.astype(np.int64),
    )


def event_train_val_split(
    n_events: int, val_ratio: float = 0.2, random_state=None, *, stratify=None
) -> tuple[np.ndarray, np.ndarray]:
    """Split whole events into training and validation events.

    Parameters
    ----------
    n_events : int
        Number of events.
    val_ratio : float, default=0.2
        Fraction of events held out for validation (at least one event when
        positive, at least one left for training).
    random_state : int, RandomState or None
        Seed of the shuffle.
    stratify : array-like of shape (n_events,), optional
        Event labels; when given, the split keeps the class proportions.

    Returns
    -------
    train_events, val_events : ndarray of int
        Sorted, disjoint event indices.
    """
    n_events = int(n_events)
    if not 0.0 <= float(val_ratio) < 1.0:
        raise ValueError(f"val_ratio must be in [0, 1), got {val_ratio}.")
    if n_events < 1:
        raise ValueError("Need at least one event to split.")
    if val_ratio == 0 or n_events < 2:
        return np.arange(n_events), np.array([], dtype=np.int64)
    n_val = min(max(int(round(val_ratio * n_events)), 1), n_events - 1)
    rng = check_random_state(random_state)
    if stratify is not None:
        from sklearn.model_selection import train_test_split

        stratify = np.asarray(stratify)
        _, counts = np.unique(stratify, return_counts=True)
        if counts.min() >= 2 and n_val >= len(counts) and n_events - n_val >= len(counts):
            train, val = train_test_split(
                np.arange(n_events),
                test_size=n_val,
                random_state=rng.randint(np.iinfo(np.int32).max),
                stratify=stratify,
            )
            return np.sort(train), np.sort(val)
    perm = rng.permutation(n_events)
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def cut_events(
    data: np.ndarray,
    onsets: Sequence[int],
    durations: Sequence[int],
    labels: Sequence,
    window_size: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cut a continuous recording into events made of whole windows.

    Variable-length events (e.g. VIG-48's 3–6 s cues) become runs of
    windows; an event's trailing remainder is dropped and events shorter
    than one window are skipped.

    Parameters
    ----------
    data : ndarray of shape (n_chans, n_samples)
        Continuous recording.
    onsets, durations : sequence of int
        Start and length of each event, in samples.
    labels : sequence
        Label of each event.
    window_size : int
        Samples per window.

    Returns
    -------
    windows : ndarray of shape (n_windows_total, n_chans, window_size)
        The windows of all kept events, event by event.
    n_windows : ndarray of shape (n_kept_events,)
        Number of windows of each kept event (the input of ``make_contexts``).
    kept : ndarray of shape (n_kept_events,)
        Indices of the kept events in the input order; ``labels[kept]`` are
        their labels.
    """
    data = np.asarray(data)
    if data.ndim != 2:
        raise ValueError(f"data must be (n_chans, n_samples), got shape {data.shape}.")
    onsets = np.asarray(onsets, dtype=np.int64)
    durations = np.asarray(durations, dtype=np.int64)
    labels = np.asarray(labels)
    if not len(onsets) == len(durations) == len(labels):
        raise ValueError(
            f"onsets, durations and labels differ in length: "
            f"{len(onsets)}, {len(durations)}, {len(labels)}."
        )
    if window_size < 1:
        raise ValueError(f"window_size must be a positive integer, got {window_size}.")
    n_samples = data.shape[1]
    if np.any(durations < 0):
        raise ValueError("Event durations cannot be negative.")
    if np.any(onsets < 0) or np.any(onsets + durations > n_samples):
        raise ValueError("An event runs outside the recording.")
    pieces, counts, kept = [], [], []
    for i, (onset, duration) in enumerate(zip(onsets, durations)):
        n_win = int(duration) // window_size
        if n_win == 0:
            continue
        seg = data[:, onset : onset + n_win * window_size]
        pieces.append(seg.reshape(data.shape[0], n_win, window_size).transpose(1, 0, 2))
        counts.append(n_win)
        kept.append(i)
    if not pieces:
        raise ValueError(f"No event is at least one window ({window_size} samples) long.")
    return (
        np.concatenate(pieces, axis=0),
        np.asarray(counts, dtype=np.int64),
        np.asarray(kept, dtype=np.int64),
    )


def _check_counts(n_windows: Sequence[int]) -> np.ndarray:
    counts = np.asarray(n_windows)
    if counts.ndim != 1:
        raise ValueError(f"n_windows must be a 1-D sequence of counts, got shape {counts.shape}.")
    if counts.size and not np.issubdtype(counts.dtype, np.integer):
        if not np.all(np.mod(counts, 1) == 0):
            raise ValueError("n_windows must hold whole numbers of windows.")
    counts = counts.astype(np.int64)
    if np.any(counts < 0):
        raise ValueError("n_windows cannot hold negative counts.")
    return counts

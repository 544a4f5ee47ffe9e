"""Input checks shared by the estimators.

Every check raises early, with a message that says what is wrong with the
user's input, so that nothing fails later with an obscure error from deep
inside torch or braindecode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "TrialInfo",
    "check_grid_shape",
    "check_labels",
    "check_trials",
    "to_windows",
]


@dataclass
class TrialInfo:
    """What an estimator learns about its input at ``fit`` time."""

    n_chans: int
    sfreq: float | None = None
    ch_names: list[str] | None = None
    n_times: list[int] = field(default_factory=list)


def _epochs_to_array(X) -> tuple[np.ndarray, float, list[str]]:
    # mne.Epochs.get_data() is in Volts, like MOABB arrays.
    data = X.get_data(copy=True)
    return data, float(X.info["sfreq"]), list(X.ch_names)


def _is_epochs(X) -> bool:
    try:
        from mne import BaseEpochs
    except ImportError:  # pragma: no cover - mne is a dependency
        return False
    return isinstance(X, BaseEpochs)


def _as_float_trial(x, index: int | None = None) -> np.ndarray:
    where = "" if index is None else f" (trial {index})"
    arr = np.asarray(x)
    if np.iscomplexobj(arr):
        raise TypeError(f"EEG must be real-valued; got complex data{where}.")
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.floating)
        or np.issubdtype(arr.dtype, np.integer)
        or arr.dtype == bool
    ):
        raise TypeError(f"EEG must be numeric; got dtype {arr.dtype}{where}.")
    # float16 and integer input are cast: the models compute in float32.
    return arr.astype(np.float32, copy=False)


def check_trials(
    X,
    *,
    window_size: int | None = None,
    allow_nan: bool = False,
    min_trials: int = 1,
    expected_chans: int | None = None,
    expected_sfreq: float | None = None,
    expected_ch_names: Sequence[str] | None = None,
) -> tuple[list[np.ndarray] | np.ndarray, TrialInfo]:
    """Validate trials and return them as float32.

    Parameters
    ----------
    X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
        Trials. A list holds variable-length trials ``(n_chans, n_times_i)``.
    window_size : int, optional
        When given, every trial must hold at least one window.
    allow_nan : bool, default=False
        If False, NaN or infinite values raise (run the preprocessing first).
    min_trials : int, default=1
        Smallest accepted number of trials.
    expected_chans, expected_sfreq, expected_ch_names : optional
        What ``fit`` saw; a mismatch at predict time raises.

    Returns
    -------
    X : ndarray (n_trials, n_chans, n_times) float32, or list of float32 arrays
    info : TrialInfo
    """
    sfreq = None
    ch_names = None
    if _is_epochs(X):
        X, sfreq, ch_names = _epochs_to_array(X)
    if isinstance(X, (list, tuple)):
        if len(X) == 0:
            raise ValueError("X is empty: got 0 trials.")
        trials = [_as_float_trial(x, i) for i, x in enumerate(X)]
        for i, trial in enumerate(trials):
            if trial.ndim != 2:
                raise ValueError(
                    f"Each trial in a list must be 2-D (n_chans, n_times); trial {i} has "
                    f"shape {trial.shape}."
                )
        chans = {t.shape[0] for t in trials}
        if len(chans) != 1:
            raise ValueError(f"Trials differ in their number of channels: {sorted(chans)}.")
        lengths = {t.shape[1] for t in trials}
        out: list[np.ndarray] | np.ndarray
        if len(lengths) == 1:
            out = np.stack(trials)
        else:
            out = trials
        n_chans = trials[0].shape[0]
        n_times = [t.shape[1] for t in trials]
        n_trials = len(trials)
    else:
        arr = _as_float_trial(X)
        if arr.ndim != 3:
            hint = (
                " A 2-D array looks like one trial (n_chans, n_times) or flattened "
                "features; pass trials as (n_trials, n_chans, n_times)."
                if arr.ndim == 2
                else ""
            )
            raise ValueError(
                f"Expected trials of shape (n_trials, n_chans, n_times); got an array with "
                f"{arr.ndim} dimension(s) and shape {arr.shape}.{hint}"
            )
        if arr.shape[0] == 0:
            raise ValueError("X is empty: got 0 trials.")
        out = arr
        n_trials, n_chans = arr.shape[:2]
        n_times = [arr.shape[2]] * n_trials
    if n_chans == 0:
        raise ValueError("Trials have 0 channels.")
    if n_trials < min_trials:
        raise ValueError(f"Need at least {min_trials} trials; got {n_trials}.")
    if not allow_nan:
        n_bad = (
            int(np.size(out) - np.isfinite(out).sum())
            if isinstance(out, np.ndarray)
            else int(sum(np.size(t) - np.isfinite(t).sum() for t in out))
        )
        if n_bad:
            raise ValueError(
                f"X contains {n_bad} NaN or infinite value(s). Repair them first, e.g. with "
                "skeegvid.preprocessing.make_preprocessing(sfreq) in a Pipeline."
            )
    if window_size is not None:
        short = [i for i, n in enumerate(n_times) if n < window_size]
        if short:
            raise ValueError(
                f"{len(short)} trial(s) are shorter than one window of {window_size} samples "
                f"(e.g. trial {short[0]} has {n_times[short[0]]} samples); use longer trials "
                "or a smaller window_size."
            )
    if expected_chans is not None and n_chans != expected_chans:
        raise ValueError(
            f"X has {n_chans} channels, but the estimator was fitted on {expected_chans}."
        )
    if expected_sfreq is not None and sfreq is not None and not np.isclose(sfreq, expected_sfreq):
        raise ValueError(
            f"Epochs have sfreq={sfreq} Hz, but the estimator was fitted at {expected_sfreq} Hz."
        )
    if expected_ch_names is not None and ch_names is not None:
        if list(ch_names) != list(expected_ch_names):
            raise ValueError(
                f"Epochs have channels {list(ch_names)}, but the estimator was fitted on "
                f"{list(expected_ch_names)}."
            )
    return out, TrialInfo(n_chans=n_chans, sfreq=sfreq, ch_names=ch_names, n_times=n_times)


def to_windows(X, window_size: int) -> tuple[np.ndarray, np.ndarray]:
    """Cut validated trials into one flat bank of windows.

    Returns
    -------
    windows : ndarray of shape (n_windows_total, n_chans, window_size), float32
        Windows of all trials, trial by trial (contiguous, one copy).
    n_windows : ndarray of shape (n_trials,)
        Number of windows of each trial.
    """
    from .windows import make_windows

    if isinstance(X, np.ndarray):
        win = make_windows(X, window_size)
        n_trials, n_win = win.shape[:2]
        bank = np.ascontiguousarray(win.reshape(n_trials * n_win, *win.shape[2:]))
        return bank, np.full(n_trials, n_win, dtype=np.int64)
    pieces = [make_windows(t[None], window_size)[0] for t in X]
    counts = np.array([len(p) for p in pieces], dtype=np.int64)
    return np.ascontiguousarray(np.concatenate(pieces)), counts


def check_labels(y, n_trials: int, *, min_classes: int = 2) -> np.ndarray:
    """Check labels: 1-D, one per trial, no missing values, enough classes."""
    if y is None:
        raise ValueError("y is required.")
    y = np.asarray(y)
    if y.ndim == 2 and y.shape[1] == 1:
        y = y.ravel()
    if y.ndim != 1:
        raise ValueError(f"y must be 1-D with one label per trial; got shape {y.shape}.")
    if len(y) != n_trials:
        raise ValueError(f"X has {n_trials} trials but y has {len(y)} labels.")
    if y.dtype.kind == "f" and not np.all(np.isfinite(y)):
        raise ValueError("y contains NaN or infinite labels.")
    n_classes = len(np.unique(y))
    if n_classes < min_classes:
        raise ValueError(f"y has {n_classes} class(es); a classifier needs at least {min_classes}.")
    return y


def check_grid_shape(grid_shape) -> tuple[int, int]:
    """Check an ``(n_rows, n_cols)`` grid of at least two cells; return it as ints."""
    try:
        n_rows, n_cols = (int(v) for v in grid_shape)
    except (TypeError, ValueError):
        raise ValueError(
            f"grid_shape must be a pair (n_rows, n_cols), got {grid_shape!r}."
        ) from None
    if n_rows < 1 or n_cols < 1 or n_rows * n_cols < 2:
        raise ValueError(f"grid_shape must hold at least 2 cells, got {grid_shape!r}.")
    return n_rows, n_cols

"""Input checks shared by the estimators and the preprocessing steps.

:func:`check_trials` is the one validator of EEG trials. Every check raises
early, with a message that says what is wrong with the user's input, so that
nothing fails later with an obscure error from deep inside torch or braindecode.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from .braindecode_data import is_braindecode_dataset, trials_from_dataset
from .labels import check_labels  # noqa: F401  (re-exported: its old home)
from .windows import to_windows  # noqa: F401  (re-exported: its old home)

__all__ = [
    "TrialInfo",
    "check_grid_shape",
    "check_labels",
    "check_sfreq",
    "check_trials",
    "check_window_length",
    "to_windows",
]


@dataclass
class TrialInfo:
    """What :func:`check_trials` learns about its input.

    Attributes
    ----------
    n_chans : int
        Number of channels (the same in every trial).
    sfreq : float or None
        Sampling frequency in Hz, read from an :class:`mne.Epochs` input; None otherwise.
    ch_names : list of str or None
        Channel names of an :class:`mne.Epochs` input (its bad channels left out);
        None otherwise.
    n_times : list of int
        Number of samples of each trial.
    container : {"array", "list", "object", "epochs", "dataset"}
        What the trials came in: a numeric array, a list (or tuple) of trials, a 1-D
        object array of trials (only accepted with ``keep_container=True``), an
        :class:`mne.Epochs` or a braindecode dataset (its trials rebuilt by
        :func:`skeegvid.braindecode_data.trials_from_dataset`, which also gives
        ``sfreq`` and ``ch_names``).
    epochs : mne.Epochs or None
        The input Epochs when ``keep_container=True``, so that the caller can give
        Epochs back (same info, events and metadata; without its bad channels);
        None otherwise.
    bads : list of str
        The channels of ``info["bads"]`` that an :class:`mne.Epochs` input had and
        that were left out.
    """

    n_chans: int
    sfreq: float | None = None
    ch_names: list[str] | None = None
    n_times: list[int] = field(default_factory=list)
    container: str = "array"
    epochs: Any = field(default=None, repr=False, compare=False)
    bads: list[str] = field(default_factory=list)


def _drop_bads(X, prefix: str):
    """``X`` without the channels of ``info["bads"]`` (a copy), and their names.

    MNE's analyses leave bad channels out (``exclude="bads"``), and so do we, at
    fit and at predict alike, so that the channel checks compare good channels.
    """
    bads = [ch for ch in X.info["bads"] if ch in X.ch_names]
    if not bads:
        return X, []
    if len(bads) == len(X.ch_names):
        raise ValueError(f"{prefix}Every channel of the Epochs is marked bad: {bads}.")
    return X.copy().drop_channels(bads), bads


def _epochs_to_array(X) -> tuple[np.ndarray, float, list[str]]:
    # mne.Epochs.get_data() is in Volts, like MOABB arrays.
    data = X.get_data(copy=True)
    return data, float(X.info["sfreq"]), list(X.ch_names)


def _is_epochs(X) -> bool:
    # mne is only imported if the caller already did so: an Epochs cannot exist otherwise.
    if "mne" not in sys.modules:
        return False
    import mne

    return isinstance(X, mne.BaseEpochs)


def _as_float_trial(
    x, index: int | None = None, *, dtype=np.float32, allow_bool: bool = True, prefix: str = ""
) -> np.ndarray:
    where = "" if index is None else f" (trial {index})"
    arr = np.asarray(x)
    if np.iscomplexobj(arr):
        raise TypeError(f"{prefix}EEG must be real-valued; got complex data{where}.")
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.floating)
        or np.issubdtype(arr.dtype, np.integer)
        or (allow_bool and arr.dtype == bool)
    ):
        raise TypeError(f"{prefix}EEG must be numeric; got non-numeric dtype {arr.dtype}{where}.")
    # float16, integer (and bool) input are cast; never a copy when already ``dtype``.
    # Values beyond ``dtype``'s range become inf: check_trials says so (_overflow_error).
    with np.errstate(over="ignore"):
        return arr.astype(dtype, copy=False)


def _overflow_error(X, container: str, dtype, n_bad: int, prefix: str) -> ValueError | None:
    """The error for finite input that the cast to ``dtype`` made infinite, if any.

    Only run once non-finite values were found, so valid input pays nothing.
    """
    limit = float(np.finfo(dtype).max)
    trials = X if container in ("list", "object") else np.asarray(X)
    n_over, first = 0, None
    for i, trial in enumerate(trials):
        trial = np.asarray(trial)
        if trial.dtype.kind != "f" or np.finfo(trial.dtype).max <= limit:
            continue
        with np.errstate(invalid="ignore"):
            over = np.isfinite(trial) & (np.abs(trial) > limit)
        if over.any():
            n_over += int(over.sum())
            if first is None:
                chan, sample = (int(k[0]) for k in np.nonzero(over))
                first = f"{trial[chan, sample]:.3g} in trial {i}, channel {chan}, sample {sample}"
    if not n_over:
        return None
    also = f" (and {n_bad - n_over} NaN or infinite value(s))" if n_bad > n_over else ""
    return ValueError(
        f"{prefix}X holds {n_over} finite value(s) beyond the range of {np.dtype(dtype).name} "
        f"(|x| > {limit:.3g}){also}, e.g. {first}: computed in {np.dtype(dtype).name}, they "
        "would become inf. No EEG unit gives such amplitudes: check how these trials were "
        "loaded or scaled, and remove or rescale them."
    )


def check_trials(
    X,
    *,
    window_size: int | None = None,
    allow_nan: bool = False,
    min_trials: int = 1,
    expected_chans: int | None = None,
    expected_sfreq: float | None = None,
    expected_ch_names: Sequence[str] | None = None,
    dtype: DTypeLike = np.float32,
    allow_bool: bool = True,
    min_times: int = 0,
    keep_container: bool = False,
    estimator: str | None = None,
) -> tuple[list[np.ndarray] | np.ndarray, TrialInfo]:
    """Validate trials and return them as floating-point arrays (float32 by default).

    The one validator of EEG trials: the estimators call it with the defaults, the
    preprocessing steps with ``dtype=np.float64`` and ``keep_container=True``. The
    input is never modified, reshaped or copied when it is already of ``dtype``.

    Parameters
    ----------
    X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
        Trials. A list (or tuple) holds variable-length trials ``(n_chans, n_times_i)``.
        An :class:`mne.Epochs` gives its ``get_data()`` (Volts), ``info["sfreq"]`` and
        channel names, without the channels of ``info["bads"]`` (as MNE's analyses).
    window_size : int, optional
        When given, every trial must hold at least one window.
    allow_nan : bool, default=False
        If False, NaN or infinite values raise (run the preprocessing first).
    min_trials : int, default=1
        Smallest accepted number of trials.
    expected_chans, expected_sfreq, expected_ch_names : optional
        What ``fit`` saw; a mismatch at predict time raises.
    dtype : numpy dtype, default=np.float32
        Floating-point type of the returned trials. Integer, float16 and (with
        ``allow_bool``) boolean input is cast to it.
    allow_bool : bool, default=True
        Whether boolean input is accepted (and cast) rather than rejected as
        non-numeric.
    min_times : int, default=0
        Smallest accepted number of samples per trial.
    keep_container : bool, default=False
        If False, a list of trials of equal length is stacked into a 3-D array. If
        True, a list or tuple comes back as a list even when all trials have the same
        length, a 1-D object array of 2-D trials is accepted (and comes back as a
        list), and ``info.epochs`` holds an :class:`mne.Epochs` input, so that the
        caller can give its result back in the container it got (``info.container``).
    estimator : str, optional
        Name put in front of every error message, e.g. the calling step's class name.

    Returns
    -------
    X : ndarray of shape (n_trials, n_chans, n_times) or list of 2-D ndarrays
        The trials as ``dtype``: a 3-D array, or a list of 2-D arrays for ragged
        trials (and, with ``keep_container=True``, for any list input).
    info : TrialInfo
        Channels, sampling frequency and channel names (Epochs only), trial lengths
        and the input container.

    Raises
    ------
    TypeError
        If the trials are complex or not numeric.
    ValueError
        If the trials have the wrong shape, are empty, too few or too short, hold NaN
        or inf (unless ``allow_nan``), hold finite values beyond ``dtype``'s range
        (1e39 in float32, say; unless ``allow_nan``), or do not match ``expected_*``.
    """
    prefix = f"{estimator}: " if estimator else ""
    cast = dict(dtype=dtype, allow_bool=allow_bool, prefix=prefix)
    sfreq = None
    ch_names = None
    epochs = None
    bads: list[str] = []
    container = "array"
    if _is_epochs(X):
        container = "epochs"
        X, bads = _drop_bads(X, prefix)
        epochs = X if keep_container else None
        X, sfreq, ch_names = _epochs_to_array(X)
    elif is_braindecode_dataset(X):  # trials rebuilt from its windows, rate and channels
        container = "dataset"
        X, _, sfreq, ch_names = trials_from_dataset(X)
    elif isinstance(X, (list, tuple)):
        container = "list"
    elif keep_container and isinstance(X, np.ndarray) and X.dtype == object:
        if X.ndim != 1:
            raise ValueError(
                f"{prefix}an object array of trials must be 1-D (one 2-D array per trial), "
                f"got shape {X.shape}."
            )
        container = "object"
    out: list[np.ndarray] | np.ndarray
    if container in ("list", "object") or isinstance(X, list):
        if len(X) == 0:
            raise ValueError(f"{prefix}X is empty: got 0 trials.")
        trials = [_as_float_trial(x, i, **cast) for i, x in enumerate(X)]
        for i, trial in enumerate(trials):
            if trial.ndim != 2:
                raise ValueError(
                    f"{prefix}Each trial in a list must be 2-D (n_chans, n_times); trial {i} "
                    f"has shape {trial.shape}."
                )
        chans = {t.shape[0] for t in trials}
        if len(chans) != 1:
            raise ValueError(
                f"{prefix}Trials differ in their number of channels: {sorted(chans)}. All "
                "trials must have the same channels."
            )
        lengths = {t.shape[1] for t in trials}
        if len(lengths) == 1 and not keep_container:
            out = np.stack(trials)
        else:
            out = trials
        n_chans = trials[0].shape[0]
        n_times = [t.shape[1] for t in trials]
        n_trials = len(trials)
    else:
        arr = _as_float_trial(X, **cast)
        if arr.ndim != 3:
            hint = (
                " A 2-D array looks like one trial (n_chans, n_times) or flattened "
                "features; pass trials as (n_trials, n_chans, n_times)."
                if arr.ndim == 2
                else ""
            )
            raise ValueError(
                f"{prefix}Expected trials of shape (n_trials, n_chans, n_times); got an array "
                f"with {arr.ndim} dimension(s) and shape {arr.shape}.{hint}"
            )
        if arr.shape[0] == 0:
            raise ValueError(f"{prefix}X is empty: got 0 trials.")
        out = arr
        n_trials, n_chans = arr.shape[:2]
        n_times = [arr.shape[2]] * n_trials
    if n_chans == 0:
        raise ValueError(f"{prefix}Trials have 0 channels.")
    if n_trials < min_trials:
        raise ValueError(f"{prefix}Need at least {min_trials} trials; got {n_trials}.")
    if min_times > 0:
        short = [i for i, n in enumerate(n_times) if n < min_times]
        if short:
            raise ValueError(
                f"{prefix}Trials need at least {min_times} sample(s); trial {short[0]} has "
                f"{n_times[short[0]]}."
            )
    if not allow_nan:
        n_bad = (
            int(np.size(out) - np.isfinite(out).sum())
            if isinstance(out, np.ndarray)
            else int(sum(np.size(t) - np.isfinite(t).sum() for t in out))
        )
        if n_bad:
            overflow = _overflow_error(X, container, dtype, n_bad, prefix)
            if overflow is not None:
                raise overflow
            raise ValueError(
                f"{prefix}X contains {n_bad} NaN or infinite value(s). Repair them first, e.g. "
                "with skeegvid.preprocessing.make_preprocessing(sfreq) in a Pipeline (its "
                "first step, NonFiniteRepair, interpolates them)."
            )
    if window_size is not None:
        check_window_length(n_times, n_chans, window_size, prefix=prefix)
    source = "The braindecode dataset has" if container == "dataset" else "Epochs have"
    if expected_ch_names is not None and ch_names is not None:  # the names say more
        if list(ch_names) != list(expected_ch_names):
            left_out = (
                f" (info['bads'] {bads} left out: bad channels are never used; "
                "epochs.interpolate_bads() repairs them)"
                if bads
                else ""
            )
            raise ValueError(
                f"{prefix}{source} channels {list(ch_names)}{left_out}, but the estimator "
                f"was fitted on {list(expected_ch_names)}."
            )
    if expected_chans is not None and n_chans != expected_chans:
        names = "" if expected_ch_names is None else f" ({list(expected_ch_names)})"
        raise ValueError(
            f"{prefix}X has {n_chans} channels, but the estimator was fitted on "
            f"{expected_chans}{names}."
        )
    if expected_sfreq is not None and sfreq is not None and not np.isclose(sfreq, expected_sfreq):
        raise ValueError(
            f"{prefix}{source} sfreq={sfreq} Hz, but the estimator was fitted at "
            f"{expected_sfreq} Hz."
        )
    info = TrialInfo(
        n_chans=n_chans,
        sfreq=sfreq,
        ch_names=ch_names,
        n_times=n_times,
        container=container,
        epochs=epochs,
        bads=bads,
    )
    return out, info


def check_window_length(
    n_times: Sequence[int], n_chans: int, window_size: int, *, prefix: str = ""
) -> None:
    """Raise if a trial is shorter than one window, with a hint for swapped axes.

    Parameters
    ----------
    n_times : sequence of int
        Samples of each trial (``TrialInfo.n_times``).
    n_chans : int
        Channels of the trials.
    window_size : int
        Samples per window.
    prefix : str, optional
        Put in front of the message (e.g. the estimator's name).

    Returns
    -------
    None
    """
    short = [i for i, n in enumerate(n_times) if n < window_size]
    if not short:
        return
    first = n_times[short[0]]
    hint = (
        f" The trials have {n_chans} channels and {first} samples: are the axes "
        "swapped? Trials must be (n_trials, n_chans, n_times); for (n_trials, "
        "n_times, n_chans) data use X.transpose(0, 2, 1)."
        if n_chans > first
        else " Use longer trials or a smaller window_size."
    )
    raise ValueError(
        f"{prefix}{len(short)} trial(s) are shorter than one window of {window_size} "
        f"samples (e.g. trial {short[0]} has {first} samples).{hint}"
    )


def check_sfreq(sfreq, *, name: str = "sfreq", allow_none: bool = True) -> float | None:
    """Check a sampling frequency: a finite, positive number of Hz (or None).

    Parameters
    ----------
    sfreq : float or None
        The value given.
    name : str, default="sfreq"
        The parameter's name, for the message.
    allow_none : bool, default=True
        Whether None (unknown) is accepted.

    Returns
    -------
    float or None
        ``sfreq`` as a float.

    Raises
    ------
    ValueError
        If ``sfreq`` is NaN, infinite, zero, negative, not a number, or None
        where ``allow_none`` is False. Without this, NaN or inf fail deep
        inside as "cannot convert float NaN to integer".
    """
    if sfreq is None and allow_none:
        return None
    try:
        value = float(sfreq)
    except (TypeError, ValueError):
        value = float("nan")
    if isinstance(sfreq, bool) or not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite, positive number in Hz, got {sfreq!r}.")
    return value


def check_grid_shape(grid_shape) -> tuple[int, int]:
    """Check an ``(n_rows, n_cols)`` grid of at least two cells.

    Parameters
    ----------
    grid_shape : pair of int
        Number of rows and columns.

    Returns
    -------
    n_rows, n_cols : int
        The grid shape as ints.
    """
    try:
        n_rows, n_cols = (int(v) for v in grid_shape)
    except (TypeError, ValueError):
        raise ValueError(
            f"grid_shape must be a pair (n_rows, n_cols), got {grid_shape!r}."
        ) from None
    if n_rows < 1 or n_cols < 1 or n_rows * n_cols < 2:
        raise ValueError(f"grid_shape must hold at least 2 cells, got {grid_shape!r}.")
    return n_rows, n_cols

"""braindecode datasets as input: trials rebuilt from a ``BaseConcatDataset`` of windows.

A braindecode user holds EEG as a :class:`braindecode.datasets.BaseConcatDataset`
of ``WindowsDataset`` / ``EEGWindowsDataset`` (from
:func:`~braindecode.preprocessing.create_windows_from_events`,
:func:`~braindecode.preprocessing.create_fixed_length_windows` or
:func:`~braindecode.datasets.create_from_X_y`). skeegvid's estimators work on
whole trials (a trial's windows form its history, method §1), so this module
rebuilds the trials from the window metadata:

- the windows of one trial are the consecutive windows of one recording with
  the same ``i_trial_in_dataset`` (``create_windows_from_events``), or, without
  that column, a run of windows whose ``i_window_in_trial`` counts up from 0;
- they must be contiguous: each window starts (``i_start_in_trial``) where the
  previous one stops (``i_stop_in_trial``). Overlapping windows or gaps raise,
  naming the fix (non-overlapping ``window_stride_samples`` equal to
  ``window_size_samples``, or one trial-length window per trial);
- a trial's target is its windows' ``target``; ``-1`` (braindecode's "no target",
  skeegvid's unlabelled marker) everywhere means the dataset carries no targets;
- the sampling rate and channel names come from the recordings' ``info``, which
  must agree across recordings.

The data are kept in their units: ``create_from_X_y`` keeps the user's,
recordings read through MNE or MOABB (``MOABBDataset``) are in Volts. The
estimators' input scaling (``scaling="global"``) makes the unit irrelevant.

braindecode is never imported here unless the caller already imported it: a
dataset cannot exist otherwise.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

__all__ = [
    "dataset_targets",
    "is_braindecode_dataset",
    "labels_from_dataset",
    "n_trials",
    "trials_from_dataset",
    "true_labels",
]

_FIX = (
    "Cut the windows with window_stride_samples equal to window_size_samples (e.g. "
    "create_windows_from_events(ds, window_size_samples=250, window_stride_samples=250, "
    "drop_last_window=True)), or use one window per trial (create_windows_from_events "
    "without window_size_samples, or create_from_X_y without window_size_samples)."
)


def _window_classes() -> tuple[type, ...]:
    from braindecode.datasets import BaseConcatDataset

    classes: list[type] = [BaseConcatDataset]
    for name in ("WindowsDataset", "EEGWindowsDataset"):
        try:
            module = __import__("braindecode.datasets.base", fromlist=[name])
            classes.append(getattr(module, name))
        except (ImportError, AttributeError):  # pragma: no cover - older braindecode
            pass
    return tuple(classes)


def is_braindecode_dataset(X) -> bool:
    """Whether ``X`` is a braindecode ``BaseConcatDataset`` (or one windows dataset).

    Parameters
    ----------
    X : object
        Anything an estimator was given.

    Returns
    -------
    bool
    """
    if "braindecode" not in sys.modules:
        return False
    return isinstance(X, _window_classes())


def _recordings(ds) -> list:
    from braindecode.datasets import BaseConcatDataset

    subs = list(ds.datasets) if isinstance(ds, BaseConcatDataset) else [ds]
    if not subs:
        raise ValueError("The braindecode dataset is empty: it holds no recordings.")
    for i, sub in enumerate(subs):
        if not hasattr(sub, "crop_inds"):
            raise TypeError(
                f"The braindecode dataset holds a {type(sub).__name__} (recording {i}), not "
                "windows. Cut it into windows first: braindecode.preprocessing."
                "create_windows_from_events(ds, ...) or create_fixed_length_windows(ds, ...)."
            )
        if getattr(sub, "targets_from", "metadata") != "metadata":
            raise ValueError(
                f"Recording {i} takes its targets from channels (targets_from="
                f"{sub.targets_from!r}); skeegvid needs one target per trial, from the "
                "window metadata (targets_from='metadata')."
            )
    return subs


def _metadata(sub):
    windows = getattr(sub, "_windows", None)
    return windows.metadata if windows is not None else sub.metadata


def _info(sub):
    windows = getattr(sub, "_windows", None)
    if windows is not None:
        return windows.info
    if hasattr(sub, "raw") and sub.raw is not None:
        return sub.raw.info
    return sub.windows.info


def _where(sub, index: int) -> str:
    desc = getattr(sub, "description", None)
    if desc is None or len(desc) == 0:
        return f"recording {index}"
    items = ", ".join(f"{k}={v}" for k, v in dict(desc).items() if k != "target")
    return f"recording {index} ({items})" if items else f"recording {index}"


def _trial_rows(meta, where: str) -> list[np.ndarray]:
    """Row positions of each trial's windows, checked to be contiguous and in order."""
    n = len(meta)
    if n == 0:
        return []
    if "i_trial_in_dataset" in meta.columns:
        key = meta["i_trial_in_dataset"].to_numpy()
        starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    else:
        starts = np.flatnonzero(meta["i_window_in_trial"].to_numpy() == 0)
        if len(starts) == 0 or starts[0] != 0:
            raise ValueError(
                f"{where}: its first window has i_window_in_trial != 0, so its trials "
                "cannot be rebuilt. Pass the windows of whole trials, in order."
            )
    bounds = np.r_[starts, n]
    i_win = meta["i_window_in_trial"].to_numpy()
    i_start = meta["i_start_in_trial"].to_numpy()
    i_stop = meta["i_stop_in_trial"].to_numpy()
    trials = []
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        rows = np.arange(a, b)
        if not np.array_equal(i_win[rows], np.arange(len(rows))):
            raise ValueError(
                f"{where}, trial {k}: its windows are not in order (i_window_in_trial "
                f"{i_win[rows][:6].tolist()}...). Pass the windows of whole trials, in order."
            )
        step = i_start[rows[1:]] - i_stop[rows[:-1]]
        if np.any(step < 0):
            raise ValueError(
                f"{where}, trial {k}: its windows overlap (a window starts at sample "
                f"{int(i_start[rows[1:]][step < 0][0])} before the previous one stops), so "
                f"the trial cannot be rebuilt from them. {_FIX}"
            )
        if np.any(step > 0):
            raise ValueError(
                f"{where}, trial {k}: its windows are not contiguous (a gap of "
                f"{int(step[step > 0][0])} samples between two windows). {_FIX}"
            )
        trials.append(rows)
    return trials


def _layout(ds) -> tuple[list, list[tuple[int, np.ndarray]], list]:
    """Recordings, ``(recording, rows)`` of every trial, and every trial's target."""
    subs = _recordings(ds)
    trials, targets = [], []
    for i, sub in enumerate(subs):
        meta = _metadata(sub)
        where = _where(sub, i)
        for k, rows in enumerate(_trial_rows(meta, where)):
            values = meta["target"].to_numpy()[rows]
            first = values[0]
            if any(not _same(v, first) for v in values[1:]):
                raise ValueError(
                    f"{where}, trial {k}: its windows carry different targets "
                    f"({list(dict.fromkeys(values.tolist()))[:4]}); a trial has one target."
                )
            trials.append((i, rows))
            targets.append(first)
    if not trials:
        raise ValueError("The braindecode dataset holds no windows.")
    return subs, trials, targets


def _same(a, b) -> bool:
    try:
        return bool(a == b) or (a != a and b != b)  # NaN == NaN
    except (TypeError, ValueError):
        return a is b


def _no_target(v) -> bool:
    if v is None:
        return True
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return int(v) == -1
    if isinstance(v, (float, np.floating)):
        return bool(np.isnan(v)) or float(v) == -1.0
    return False


def _targets_array(targets: list) -> np.ndarray | None:
    if all(_no_target(t) for t in targets):
        return None
    y = np.asarray(targets)
    if y.dtype == object:  # mixed: keep None as skeegvid's unlabelled marker
        y = np.asarray([None if _no_target(t) else t for t in targets], dtype=object)
    return y


def dataset_targets(ds) -> np.ndarray | None:
    """One target per trial of a braindecode dataset (window metadata only, no data read).

    Parameters
    ----------
    ds : braindecode.datasets.BaseConcatDataset
        Windows, e.g. from ``create_windows_from_events`` or ``create_from_X_y``.

    Returns
    -------
    ndarray of shape (n_trials,) or None
        The trials' targets, or None when no window carries one (every target is
        braindecode's ``-1``). Some ``-1`` among real targets mark unlabelled trials
        (see :mod:`skeegvid.labels`).
    """
    return _targets_array(_layout(ds)[2])


def n_trials(X) -> int | None:
    """Number of trials of a braindecode dataset; None for any other input.

    Parameters
    ----------
    X : object

    Returns
    -------
    int or None
    """
    if not is_braindecode_dataset(X):
        return None
    return len(_layout(X)[1])


def _rate_and_channels(subs) -> tuple[float, list[str]]:
    infos = [_info(sub) for sub in subs]
    sfreq = float(infos[0]["sfreq"])
    ch_names = list(infos[0]["ch_names"])
    for i, info in enumerate(infos[1:], start=1):
        if not np.isclose(float(info["sfreq"]), sfreq):
            raise ValueError(
                f"The recordings of the braindecode dataset differ in sampling rate: "
                f"{sfreq} Hz (recording 0) and {info['sfreq']} Hz (recording {i}). Resample "
                "them to one rate (braindecode.preprocessing.Preprocessor('resample', ...))."
            )
        if list(info["ch_names"]) != ch_names:
            raise ValueError(
                f"The recordings of the braindecode dataset differ in channels: {ch_names} "
                f"(recording 0) and {list(info['ch_names'])} (recording {i}). Pick the same "
                "channels in every recording."
            )
    return sfreq, ch_names


def trials_from_dataset(ds) -> tuple[Any, np.ndarray | None, float, list[str]]:
    """Rebuild the trials of a braindecode dataset from its windows.

    Parameters
    ----------
    ds : braindecode.datasets.BaseConcatDataset
        A ``BaseConcatDataset`` of ``WindowsDataset`` / ``EEGWindowsDataset`` (or one
        of them) whose windows within each trial are contiguous and do not overlap.

    Returns
    -------
    trials : ndarray of shape (n_trials, n_chans, n_times) or list of 2-D ndarrays
        Each trial's windows joined in time (a list when trials differ in length),
        float32, in the dataset's units.
    y : ndarray of shape (n_trials,) or None
        The trials' targets (see :func:`dataset_targets`).
    sfreq : float
        Sampling rate of the recordings (their ``info``).
    ch_names : list of str
        Channel names of the recordings (all channels the windows hold).

    Raises
    ------
    ValueError
        If windows overlap, leave gaps or are out of order within a trial, if a
        trial's windows carry different targets, or if recordings differ in rate
        or channels.
    TypeError
        If the dataset holds continuous recordings instead of windows.
    """
    subs, trials, targets = _layout(ds)
    sfreq, ch_names = _rate_and_channels(subs)
    data = [
        np.concatenate([np.asarray(subs[i][int(r)][0]) for r in rows], axis=1) for i, rows in trials
    ]
    lengths = {d.shape[1] for d in data}
    out = np.stack(data).astype(np.float32, copy=False) if len(lengths) == 1 else data
    return out, _targets_array(targets), sfreq, ch_names


def labels_from_dataset(X, y, *, required: bool = True, estimator: str | None = None):
    """``y`` as given, or the targets of a braindecode dataset ``X`` when ``y`` is None.

    Parameters
    ----------
    X : object
        The estimator's input; anything but a braindecode dataset gives ``y`` back
        unchanged (its own checks say when ``y`` is missing).
    y : array-like or None
        The user's labels; they win over the dataset's targets.
    required : bool, default=True
        Whether a dataset without targets raises (``fit`` of a classifier) or gives
        None (e.g. latent-only pretraining).
    estimator : str, optional
        Name put in front of the error message.

    Returns
    -------
    array-like or None
        ``y``, or the dataset's targets, or None.

    Raises
    ------
    ValueError
        If ``required`` and neither ``y`` nor the dataset gives labels.
    """
    if y is not None or not is_braindecode_dataset(X):
        return y
    targets = dataset_targets(X)
    if targets is None and required:
        prefix = f"{estimator}: " if estimator else ""
        raise ValueError(
            f"{prefix}y is required: the braindecode dataset carries no targets (every "
            "window's target is -1). Pass y= (one label per trial), or build the windows "
            "with targets: create_windows_from_events (targets from the events' "
            "descriptions) or create_from_X_y(X, y, ...)."
        )
    return targets


def true_labels(X, y, *, estimator: str | None = None):
    """The labels a score needs: ``y``, or a braindecode dataset's targets.

    Parameters
    ----------
    X : object
        The estimator's input.
    y : array-like or None
        The user's labels.
    estimator : str, optional
        Name put in front of the error message.

    Returns
    -------
    array-like

    Raises
    ------
    ValueError
        If there are no labels: ``y`` is None and ``X`` carries no targets.
    """
    y = labels_from_dataset(X, y, estimator=estimator)
    if y is None:
        prefix = f"{estimator}: " if estimator else ""
        raise ValueError(
            f"{prefix}y is required: pass one label per trial (only a braindecode dataset "
            "carries its own targets)."
        )
    return y

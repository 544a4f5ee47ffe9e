"""Trials of any lengths in a ``.npz`` file, without pickle.

Trials of different lengths do not fit one 3-D array, and an object array of
them can only be read with ``allow_pickle=True``, which runs whatever code
the file holds. :func:`save_trials` writes them as one concatenated array
``X_concat`` of shape ``(n_chans, total_samples)`` plus ``lengths``; every
array is numeric (or a fixed-width string), so :func:`load_trials` reads it
with ``allow_pickle=False``. ``skeegvid simulate --save`` writes this format,
and ``skeegvid online --replay`` reads it (and plain 3-D ``X`` files).
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

__all__ = ["TrialsFile", "load_trials", "save_trials"]

#: Value of the ``format`` entry of a file written by :func:`save_trials`.
TRIALS_FORMAT = "skeegvid-trials-1"
_RESERVED = {"X", "X_concat", "lengths", "y", "sfreq", "format"}


class TrialsFile(NamedTuple):
    """What :func:`load_trials` read.

    Parameters
    ----------
    X : list of ndarray
        The trials, each ``(n_chans, n_times_i)`` float64.
    y : ndarray of shape (n_trials,)
        One label per trial.
    sfreq : float
        Sampling rate in Hz.
    extra : dict
        Any other arrays of the file (e.g. ``day``).
    """

    X: list
    y: np.ndarray
    sfreq: float
    extra: dict


def save_trials(path: str | os.PathLike, X, y, sfreq: float, **extra) -> Path:
    """Write trials of any lengths to a ``.npz`` that loads without pickle.

    Parameters
    ----------
    path : path-like
        The ``.npz`` file to write (compressed).
    X : list of arrays of shape (n_chans, n_times_i), or array (n_trials, n_chans, n_times)
        The trials; every trial has the same channels.
    y : array-like of shape (n_trials,)
        Labels: numbers or strings.
    sfreq : float
        Sampling rate in Hz.
    **extra : array-like
        More per-file arrays (e.g. ``day=``), numeric or strings.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        If the trials do not share their channels, or ``y`` has another length.
    TypeError
        If a label or an extra array would need pickle (an object array).
    """
    trials = [np.asarray(t, dtype=np.float64) for t in X]
    if not trials or any(t.ndim != 2 or t.shape[0] != trials[0].shape[0] for t in trials):
        raise ValueError("X must be a non-empty sequence of (n_chans, n_times) trials.")
    arrays = {"y": np.asarray(y), **{k: np.asarray(v) for k, v in extra.items()}}
    if len(arrays["y"]) != len(trials):
        raise ValueError(f"y has {len(arrays['y'])} labels for {len(trials)} trials.")
    bad = [k for k in extra if k in _RESERVED] + [k for k, v in arrays.items() if v.dtype == object]
    if bad:
        raise TypeError(f"{bad}: reserved names or object arrays (which need pickle).")
    path = Path(path)
    np.savez_compressed(
        path,
        X_concat=np.concatenate(trials, axis=1),
        lengths=np.array([t.shape[1] for t in trials], dtype=np.int64),
        sfreq=np.float64(sfreq),
        format=np.str_(TRIALS_FORMAT),
        **arrays,
    )
    return path


def _pickled(path: Path) -> ValueError:
    return ValueError(
        f"{path} stores an object array, which only pickle can read, and unpickling a file "
        "runs any code it holds: skeegvid does not read it. If this copy of the file is one "
        "you trust (you wrote it, e.g. with an older 'skeegvid simulate --save'), convert it "
        "once with:\n"
        f'  python -c "import numpy as np; from skeegvid.datasets import save_trials; '
        f"f = np.load('{path}', allow_pickle=True); "
        f"save_trials('converted.npz', list(f['X']), f['y'], float(f['sfreq']))\"\n"
        "or write it again with the current skeegvid."
    )


def load_trials(path: str | os.PathLike, *, require_labels: bool = True) -> TrialsFile:
    """Read trials from a ``.npz`` with ``allow_pickle=False``.

    Reads the format of :func:`save_trials` (``X_concat`` + ``lengths``) and a
    plain numeric 3-D ``X``; both need ``sfreq``, and ``y`` unless
    ``require_labels=False``.

    Parameters
    ----------
    path : path-like
        The ``.npz`` file.
    require_labels : bool, default=True
        Whether a file without ``y`` is an error; if ``False`` such a file
        reads with ``y=None`` (trials to predict).

    Returns
    -------
    TrialsFile
        ``X`` (list of float64 trials), ``y`` (``None`` if absent and not
        required), ``sfreq`` and the other arrays.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ValueError
        If the file needs pickle (an object array: the message says how to
        convert a copy you trust), is not a ``.npz`` of trials, or its arrays
        do not fit together.
    """
    path = Path(path)
    if path.is_file() and not zipfile.is_zipfile(path):  # np.load would take it for a pickle
        raise ValueError(f"{path} is not a .npz of trials (not a zip file).")
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except ValueError as err:
        if "allow_pickle" in str(err):
            raise _pickled(path) from err
        raise ValueError(f"{path} is not a .npz of trials ({err}).") from err
    except FileNotFoundError:
        raise
    except (OSError, EOFError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path} is not a .npz of trials ({err}).") from err
    missing = ({"y", "sfreq"} if require_labels else {"sfreq"}) - arrays.keys()
    if missing or not ({"X"} <= arrays.keys() or {"X_concat", "lengths"} <= arrays.keys()):
        raise ValueError(
            f"{path} holds {sorted(arrays)}; a trials file needs X (3-D) or X_concat and "
            "lengths, and y and sfreq."
        )
    if "X_concat" in arrays:
        data, lengths = arrays["X_concat"], arrays["lengths"]
        ok = data.ndim == 2 and lengths.ndim == 1 and lengths.dtype.kind in "iu"
        if not ok or (lengths < 0).any() or int(lengths.sum()) != data.shape[1]:
            raise ValueError(f"{path}: lengths do not add up to the samples of X_concat.")
        trials = np.split(data.astype(np.float64, copy=False), np.cumsum(lengths)[:-1], axis=1)
    else:
        if arrays["X"].ndim != 3:
            raise ValueError(f"{path}: X must be 3-D (n_trials, n_chans, n_times).")
        trials = list(arrays["X"].astype(np.float64, copy=False))
    y = arrays.get("y")
    if arrays["sfreq"].size != 1:
        raise ValueError(f"{path}: sfreq must be one number, got shape {arrays['sfreq'].shape}.")
    if y is not None and (y.ndim != 1 or len(y) != len(trials)):
        raise ValueError(f"{path}: {len(trials)} trials, but y has shape {y.shape}.")
    extra = {k: v for k, v in arrays.items() if k not in _RESERVED}
    return TrialsFile(list(trials), y, float(arrays["sfreq"]), extra)

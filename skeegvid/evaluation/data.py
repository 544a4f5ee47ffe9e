"""Data for the protocols: trials, labels and metadata, and the session split.

:func:`load_dataset` reads a MOABB dataset (the local BCI IV-2b export fast,
any other through :func:`~skeegvid.datasets.make_moabb_paradigm`), a tuple
``(X, y, metadata)`` or a Bunch into one form; :func:`split_sessions` marks
which trials belong to training sessions. The benchmark's dataset names
(``"bciciv2b"``, ``"sim"``) are resolved here too.

This is the first step of the evaluation flow: data -> protocols (folds,
fits, predictions) -> runner (the grid, ``results.csv``) -> report.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import pandas as pd
from sklearn.utils import Bunch

from ..validation import check_sfreq

__all__ = ["load_dataset", "split_sessions"]


def _dataset_name(dataset) -> str:
    code = getattr(dataset, "code", None)
    if code == "BCIIV2b-Local":
        return "bciciv2b"
    return str(code) if code is not None else "arrays"


def load_dataset(dataset, subjects=None) -> tuple[np.ndarray, np.ndarray, pd.DataFrame, str]:
    """Trials, labels and metadata of ``dataset``.

    Parameters
    ----------
    dataset : MOABB dataset, tuple ``(X, y, metadata)`` or Bunch
        :class:`~skeegvid.datasets.BCIIV2bLocal` is read with the fast
        :func:`~skeegvid.datasets.load_bciciv2b` (arrays in V); any other
        MOABB dataset through
        :func:`~skeegvid.datasets.make_moabb_paradigm` (every event, no
        MOABB filter; arrays in µV as MOABB gives them — skeegvid's
        preprocessing standardises per channel, so units do not matter).
        A tuple or a Bunch (keys ``X``, ``y``, ``metadata``; a ``name`` key
        is used as the dataset name) is taken as is; ``metadata`` needs the
        columns ``subject`` and ``session``.
    subjects : list of int, optional
        Subjects to keep (default: all).

    Returns
    -------
    X : ndarray (n_trials, n_chans, n_times) or list of 2-D arrays
    y : ndarray (n_trials,)
    metadata : DataFrame with at least ``subject`` and ``session``, index 0..n-1
    name : str
    """
    from .._runtime import known_warnings_hidden

    with known_warnings_hidden():  # MOABB, MNE and wfdb warn while importing
        from moabb.datasets.base import BaseDataset

    if isinstance(dataset, BaseDataset):
        name = _dataset_name(dataset)
        if dataset.code == "BCIIV2b-Local":
            from ..datasets import load_bciciv2b

            X, y, meta = load_bciciv2b(subjects=subjects, path=dataset.path)
        else:
            from ..datasets import make_moabb_paradigm

            subj = list(dataset.subject_list) if subjects is None else list(subjects)
            with known_warnings_hidden():  # MNE's epochs metadata, on pandas 3
                X, y, meta = make_moabb_paradigm(dataset).get_data(dataset, subjects=subj)
        return X, np.asarray(y), meta.reset_index(drop=True), name

    name = "arrays"
    if isinstance(dataset, dict) or hasattr(dataset, "keys"):
        try:
            X, y, meta = dataset["X"], dataset["y"], dataset["metadata"]
        except KeyError as err:
            raise ValueError(
                f"A dict/Bunch dataset needs the keys 'X', 'y' and 'metadata'; missing {err}."
            ) from None
        name = str(dataset.get("name", name))
    elif isinstance(dataset, tuple | list) and len(dataset) in (3, 4):
        X, y, meta = dataset[:3]
        if len(dataset) == 4:
            name = str(dataset[3])
    else:
        raise TypeError(
            "dataset must be a MOABB dataset, a tuple (X, y, metadata) or a Bunch with "
            f"X, y, metadata; got {type(dataset).__name__}."
        )
    meta = pd.DataFrame(meta).reset_index(drop=True)
    missing = {"subject", "session"} - set(meta.columns)
    if missing:
        raise ValueError(f"metadata lacks the column(s) {sorted(missing)}.")
    y = np.asarray(y)
    if len(X) != len(y) or len(y) != len(meta):
        raise ValueError(
            f"X, y and metadata must have one entry per trial; got {len(X)}, {len(y)} and "
            f"{len(meta)}."
        )
    if subjects is not None:
        keep = meta["subject"].isin(list(subjects)).to_numpy()
        if not keep.any():
            raise ValueError(
                f"None of the subjects {list(subjects)} is in the data "
                f"(subjects: {sorted(meta['subject'].unique().tolist())})."
            )
        X = _subset(X, keep)
        y, meta = y[keep], meta[keep].reset_index(drop=True)
    return X, y, meta, name


def _natural_key(name: str) -> list:
    return [int(tok) if tok.isdigit() else tok for tok in re.split(r"(\d+)", str(name))]


def _session_role(names: Sequence[str]) -> dict[str, bool]:
    """``{session: is_training}`` for one subject's sessions (see :func:`split_sessions`)."""
    names = sorted({str(n) for n in names}, key=_natural_key)
    lower = [n.lower() for n in names]
    if all("train" in n or "test" in n for n in lower) and any("test" in n for n in lower):
        return {n: "train" in low for n, low in zip(names, lower, strict=True)}
    if all(re.search(r"[TE]$", n) for n in names) and any(n.endswith("E") for n in names):
        return {n: n.endswith("T") for n in names}
    if len(names) < 2:
        raise ValueError(
            f"A cross-session protocol needs at least two sessions per subject; got {names}. "
            "Use MOABB's WithinSessionEvaluation for single-session data."
        )
    n_train = (len(names) + 1) // 2
    return {n: i < n_train for i, n in enumerate(names)}


def split_sessions(metadata: pd.DataFrame, dataset=None, train_sessions=None) -> np.ndarray:
    """Which trials belong to training sessions (True) vs evaluation sessions (False).

    The rule, per subject, first match wins:

    1. ``train_sessions`` (a list of session names) when given;
    2. names containing ``"train"`` / ``"test"`` (MOABB's ``"0train"``,
       ``"1test"``, … of BNCI2014_001/004): "train" sessions train;
    3. names ending in ``T`` / ``E`` (BCI Competition codes ``"01T"`` …
       ``"05E"``): ``T`` sessions train;
    4. otherwise the sessions in natural order, the first half (rounded up)
       train and the rest evaluate (``"0", "1", "2"`` -> ``0, 1`` | ``2``).

    Parameters
    ----------
    metadata : DataFrame with ``subject`` and ``session`` columns
    dataset : object, optional
        A dataset with a ``train_sessions`` attribute overrides the rule.
    train_sessions : list of str, optional

    Returns
    -------
    ndarray of bool, shape (n_trials,)
    """
    if train_sessions is None and dataset is not None:
        train_sessions = getattr(dataset, "train_sessions", None)
    sessions = metadata["session"].astype(str).to_numpy()
    subjects = metadata["subject"].to_numpy()
    if train_sessions is not None:
        train = np.isin(sessions, [str(s) for s in train_sessions])
        if train.all() or not train.any():
            raise ValueError(
                f"train_sessions={list(train_sessions)} leaves no training or no evaluation "
                f"trials (sessions: {sorted(set(sessions))})."
            )
        return train
    train = np.zeros(len(sessions), dtype=bool)
    for subject in pd.unique(subjects):
        rows = subjects == subject
        roles = _session_role(sessions[rows])
        train[rows] = [roles[s] for s in sessions[rows]]
    return train


def _subset(X, mask: np.ndarray):
    """The trials of ``X`` where ``mask`` is True (an array stays an array, a list a list)."""
    return X[mask] if isinstance(X, np.ndarray) else [x for x, k in zip(X, mask, strict=True) if k]


# -- the benchmark's named datasets ---------------------------------------------------
def _simulated(n_subjects: int = 3, n_days: int = 3, n_trials_per_day: int = 96) -> Bunch:
    """Simulated VIG-48 recordings, days as sessions (``"0"`` ``"1"`` train, ``"2"`` tests)."""
    from ..datasets import simulate_vig48

    Xs, ys, metas = [], [], []
    for subject in range(1, n_subjects + 1):
        sim = simulate_vig48(
            n_days=n_days,
            n_trials_per_day=n_trials_per_day,
            fixed_duration=4.0,
            random_state=1000 + subject,
        )
        Xs.append(sim.X)
        ys.append(sim.y)
        metas.append(pd.DataFrame({"subject": subject, "session": sim.day.astype(str), "run": "0"}))
    return Bunch(
        X=np.concatenate(Xs),
        y=np.concatenate(ys),
        metadata=pd.concat(metas, ignore_index=True),
        name="sim",
        sfreq=sim.sfreq,
        grid_shape=sim.grid_shape,
    )


def _resolve_dataset(
    dataset, data_path=None, sfreq: float | None = None
) -> tuple[object, str, float, tuple[int, int] | None]:
    """Resolve the benchmark's ``dataset`` argument.

    Parameters
    ----------
    dataset : {"bciciv2b", "sim"} or dataset object
        A name, or anything :func:`load_dataset` accepts.
    data_path : path-like, optional
        Folder of the local BCI IV-2b export.
    sfreq : float, optional
        Sampling rate, when the dataset does not carry one.

    Returns
    -------
    dataset : object
        What the protocols load.
    name : str
    sfreq : float
    grid_shape : (int, int) or None
    """
    if isinstance(dataset, str):
        if dataset == "bciciv2b":
            from ..datasets import BCIIV2bLocal

            return BCIIV2bLocal(path=data_path), "bciciv2b", 250.0, None
        if dataset == "sim":
            sim = _simulated()
            return sim, "sim", sim.sfreq, sim.grid_shape
        raise ValueError(f"dataset must be 'bciciv2b' or 'sim' (or an object), got {dataset!r}.")
    grid = None
    if hasattr(dataset, "keys"):
        sfreq = sfreq or dataset.get("sfreq")
        grid = dataset.get("grid_shape")
        name = str(dataset.get("name", "arrays"))
    elif isinstance(dataset, tuple | list):
        name = str(dataset[3]) if len(dataset) == 4 else "arrays"
    else:
        name = str(getattr(dataset, "code", "dataset"))
        if name == "BCIIV2b-Local":
            name, sfreq = "bciciv2b", sfreq or 250.0
    if sfreq is None:
        raise ValueError(f"Pass sfreq for the dataset {name!r}.")
    return dataset, name, check_sfreq(sfreq), grid

"""The study's evaluation protocols (SPEC §9) on MOABB or array datasets.

MOABB's own evaluations (``WithinSessionEvaluation``,
``CrossSessionEvaluation``, ``CrossSubjectEvaluation``) run skeegvid's
estimators directly, since they are plain scikit-learn estimators on 3-D
arrays. This module adds the protocols of the EEG-VID study that MOABB does
not have, and reports them at both window and trial level:

- :func:`pooled_cross_session`: one model on the training sessions of all
  subjects, tested on their evaluation sessions (2b: 01T, 02T, 03T -> 04E,
  05E), with an overall row and one row per subject from the same model;
- :func:`within_subject`: one model per subject, its training sessions ->
  its evaluation sessions;
- :func:`leave_one_subject_out`: all other subjects (every session) -> the
  held-out subject (every session).

Leakage: each fit sees only the training side. The estimator is cloned per
fit, so a Pipeline with :func:`~skeegvid.preprocessing.make_preprocessing`
inside learns its normalisation on the training side only, and the
estimator's own validation split (20 % of training events for skeegvid's
estimators) is drawn inside ``fit`` from the training side. The held-out
trials are used only after ``fit``, to predict.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd
from sklearn.base import clone

__all__ = [
    "RESULT_COLUMNS",
    "load_dataset",
    "leave_one_subject_out",
    "pooled_cross_session",
    "split_sessions",
    "within_subject",
]

#: Columns of the tidy result tables, in order.
RESULT_COLUMNS = [
    "dataset",
    "protocol",
    "model",
    "pretrain",
    "seed",
    "subject",
    "n_train_trials",
    "n_test_trials",
    "n_train_windows",
    "n_test_windows",
    "window_accuracy",
    "trial_accuracy",
    "fit_time",
]

#: Default seeds: the study's five fixed seeds (SPEC §10).
DEFAULT_SEEDS = (0, 1, 2, 3, 4)


# -- data ---------------------------------------------------------------------------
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
    from moabb.datasets.base import BaseDataset

    if isinstance(dataset, BaseDataset):
        name = _dataset_name(dataset)
        if dataset.code == "BCIIV2b-Local":
            from .datasets import load_bciciv2b

            X, y, meta = load_bciciv2b(subjects=subjects, path=dataset.path)
        else:
            from .datasets import make_moabb_paradigm

            subj = list(dataset.subject_list) if subjects is None else list(subjects)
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


def _natural_key(name: str):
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


# -- estimators -----------------------------------------------------------------------
def _make_estimator(estimator, seed):
    """A fresh estimator for one fit: the factory's output, or a seeded clone."""
    if callable(estimator) and not hasattr(estimator, "fit"):
        est = estimator(seed)
        if not hasattr(est, "fit"):
            raise TypeError(
                f"The estimator factory returned {type(est).__name__}, not an estimator."
            )
        return est
    est = clone(estimator)
    seeds = {k: seed for k in est.get_params(deep=True) if k.endswith("random_state")}
    if seeds:
        est.set_params(**seeds)
    return est


def _final_step(est):
    steps = getattr(est, "steps", None)
    return _final_step(steps[-1][1]) if steps else est


def _transform_to_final(est, X):
    """Apply every step but the last (recursively through nested Pipelines)."""
    steps = getattr(est, "steps", None)
    if not steps:
        return X, est
    for _, step in steps[:-1]:
        if step is not None and step != "passthrough":
            X = step.transform(X)
    return _transform_to_final(steps[-1][1], X)


def _default_model_name(estimator) -> str:
    est = estimator(0) if callable(estimator) and not hasattr(estimator, "fit") else estimator
    final = _final_step(est)
    module = getattr(final, "module", None)
    if isinstance(module, str):
        return module
    return type(final).__name__


def _default_pretrain_label(estimator) -> str:
    est = estimator(0) if callable(estimator) and not hasattr(estimator, "fit") else estimator
    final = _final_step(est)
    if "pretrain" not in final.get_params(deep=False):
        return "n/a"
    return "no" if final.get_params(deep=False)["pretrain"] in (False, None) else "yes"


def _predict(est, X):
    """Trial predictions, and window predictions with their trial index when available."""
    Xt, final = _transform_to_final(est, X)
    trial_pred = np.asarray(final.predict(Xt))
    if hasattr(final, "predict_windows") and hasattr(final, "window_trial_index"):
        return trial_pred, np.asarray(final.predict_windows(Xt)), final.window_trial_index(Xt)
    return trial_pred, None, None


def _n_windows(est, X) -> int | float:
    size = getattr(_final_step(est), "window_size_", None)
    if not size:
        return np.nan
    lengths = [np.shape(x)[-1] for x in X]
    return int(sum(n // int(size) for n in lengths))


def _subset(X, mask):
    return X[mask] if isinstance(X, np.ndarray) else [x for x, k in zip(X, mask, strict=True) if k]


def _fit_and_score(
    estimator,
    X,
    y,
    meta,
    train,
    test,
    *,
    seed,
    per_subject: bool,
    fold_subject,
) -> list[dict]:
    """Fit on ``train`` only, predict ``test``; rows for the fold (and its subjects)."""
    est = _make_estimator(estimator, seed)
    X_train, y_train = _subset(X, train), y[train]
    X_test, y_test = _subset(X, test), y[test]
    start = time.perf_counter()
    est.fit(X_train, y_train)
    fit_time = time.perf_counter() - start
    trial_pred, win_pred, win_index = _predict(est, X_test)
    trial_ok = trial_pred == y_test
    win_ok = win_pred == y_test[win_index] if win_pred is not None else None
    n_train_windows = _n_windows(est, X_train)
    subjects_test = meta["subject"].to_numpy()[test]

    def row(subject, trial_mask):
        n_test = int(trial_mask.sum())
        if win_ok is not None:
            wmask = trial_mask[win_index]
            n_test_windows, win_acc = int(wmask.sum()), float(win_ok[wmask].mean())
        else:
            n_test_windows, win_acc = _n_windows(est, _subset(X_test, trial_mask)), np.nan
        return {
            "seed": seed,
            "subject": subject,
            "n_train_trials": int(train.sum()),
            "n_test_trials": n_test,
            "n_train_windows": n_train_windows,
            "n_test_windows": n_test_windows,
            "window_accuracy": win_acc,
            "trial_accuracy": float(trial_ok[trial_mask].mean()),
            "fit_time": fit_time,
        }

    rows = [row(fold_subject, np.ones(len(y_test), dtype=bool))]
    if per_subject:
        for subject in sorted(pd.unique(subjects_test)):
            rows.append(row(subject, subjects_test == subject))
    return rows


def _run(
    protocol: str,
    folds: Callable,
    dataset,
    estimator,
    *,
    seeds,
    subjects,
    model_name,
    pretrain_label,
    n_jobs,
    verbose,
    per_subject,
) -> pd.DataFrame:
    from joblib import Parallel, delayed

    X, y, meta, name = load_dataset(dataset, subjects)
    model_name = model_name or _default_model_name(estimator)
    pretrain_label = pretrain_label or _default_pretrain_label(estimator)
    jobs = [(seed, fold, train, test) for seed in seeds for fold, train, test in folds(meta)]

    def one(seed, fold, train, test):
        start = time.perf_counter()
        rows = _fit_and_score(
            estimator,
            X,
            y,
            meta,
            train,
            test,
            seed=seed,
            per_subject=per_subject,
            fold_subject=fold,
        )
        if verbose:
            print(
                f"[{protocol}] {name} {model_name} pretrain={pretrain_label} seed={seed} "
                f"subject={fold}: window acc {rows[0]['window_accuracy']:.4f}, trial acc "
                f"{rows[0]['trial_accuracy']:.4f} ({time.perf_counter() - start:.1f} s)",
                file=sys.stderr,
                flush=True,
            )
        return rows

    results = Parallel(n_jobs=n_jobs)(delayed(one)(*job) for job in jobs)
    rows = [r for rs in results for r in rs]
    frame = pd.DataFrame(rows)
    frame.insert(0, "pretrain", pretrain_label)
    frame.insert(0, "model", model_name)
    frame.insert(0, "protocol", protocol)
    frame.insert(0, "dataset", name)
    frame["subject"] = frame["subject"].astype(str)
    return frame[RESULT_COLUMNS]


_DOC_PARAMS = """
    Parameters
    ----------
    dataset : MOABB dataset, tuple ``(X, y, metadata)`` or Bunch
        See :func:`load_dataset`.
    estimator : estimator or callable
        An unfitted scikit-learn estimator on 3-D trials (cloned per fit, and
        every ``*random_state`` parameter set to the seed), or a factory
        ``seed -> estimator``.
    seeds : sequence of int, default=(0, 1, 2, 3, 4)
    subjects : list of int, optional
        Subjects to use (default: all).
    model_name, pretrain_label : str, optional
        Labels of the ``model`` and ``pretrain`` columns (default: the
        backbone name and ``"yes"``/``"no"`` from the final step's
        ``pretrain`` parameter, ``"n/a"`` without one).
    n_jobs : int, default=1
        Fits run in parallel with joblib (any joblib backend, e.g. dask).
    verbose : bool, default=True
        One line per fit on stderr.

    Returns
    -------
    DataFrame
        Columns :data:`RESULT_COLUMNS`; accuracies are fractions; window
        accuracy is NaN for estimators without window-level predictions.
"""


def pooled_cross_session(
    dataset,
    estimator,
    *,
    seeds=DEFAULT_SEEDS,
    subjects=None,
    model_name: str | None = None,
    pretrain_label: str | None = None,
    n_jobs: int = 1,
    verbose: bool = True,
    train_sessions=None,
) -> pd.DataFrame:
    def folds(meta):
        train = split_sessions(meta, dataset, train_sessions)
        yield "all", train, ~train

    return _run(
        "pooled",
        folds,
        dataset,
        estimator,
        seeds=seeds,
        subjects=subjects,
        model_name=model_name,
        pretrain_label=pretrain_label,
        n_jobs=n_jobs,
        verbose=verbose,
        per_subject=True,
    )


pooled_cross_session.__doc__ = (
    """Pooled cross-session: one model on every subject's training sessions (SPEC §9).

    Tested on every subject's evaluation sessions; one row with subject
    ``"all"`` per seed, then one row per subject from the same fitted model.
    Sessions are split by :func:`split_sessions` (``train_sessions``
    overrides it).
"""
    + _DOC_PARAMS
)


def within_subject(
    dataset,
    estimator,
    *,
    seeds=DEFAULT_SEEDS,
    subjects=None,
    model_name: str | None = None,
    pretrain_label: str | None = None,
    n_jobs: int = 1,
    verbose: bool = True,
    train_sessions=None,
) -> pd.DataFrame:
    def folds(meta):
        train_all = split_sessions(meta, dataset, train_sessions)
        subj = meta["subject"].to_numpy()
        for subject in sorted(pd.unique(subj)):
            rows = subj == subject
            yield subject, rows & train_all, rows & ~train_all

    return _run(
        "within",
        folds,
        dataset,
        estimator,
        seeds=seeds,
        subjects=subjects,
        model_name=model_name,
        pretrain_label=pretrain_label,
        n_jobs=n_jobs,
        verbose=verbose,
        per_subject=False,
    )


within_subject.__doc__ = (
    """Within-subject cross-session: one model per subject (SPEC §9).

    Each subject's training sessions -> its evaluation sessions
    (:func:`split_sessions`); one row per subject and seed.
"""
    + _DOC_PARAMS
)


def leave_one_subject_out(
    dataset,
    estimator,
    *,
    seeds=DEFAULT_SEEDS,
    subjects=None,
    model_name: str | None = None,
    pretrain_label: str | None = None,
    n_jobs: int = 1,
    verbose: bool = True,
    held_out=None,
) -> pd.DataFrame:
    def folds(meta):
        subj = meta["subject"].to_numpy()
        everyone = sorted(pd.unique(subj))
        if len(everyone) < 2:
            raise ValueError(f"Leave-one-subject-out needs two subjects or more; got {everyone}.")
        targets = everyone if held_out is None else list(held_out)
        unknown = [s for s in targets if s not in everyone]
        if unknown:
            raise ValueError(f"held_out subjects {unknown} are not in the data ({everyone}).")
        for subject in targets:
            test = subj == subject
            yield subject, ~test, test

    return _run(
        "loso",
        folds,
        dataset,
        estimator,
        seeds=seeds,
        subjects=subjects,
        model_name=model_name,
        pretrain_label=pretrain_label,
        n_jobs=n_jobs,
        verbose=verbose,
        per_subject=False,
    )


leave_one_subject_out.__doc__ = (
    """Leave-one-subject-out: all other subjects -> the held-out one (SPEC §9).

    Every session of the other subjects trains; every session of the
    held-out subject tests, and never reaches ``fit`` (so neither
    normalisation nor early stopping nor model selection sees it). One row
    per held-out subject and seed; ``held_out`` restricts which subjects are
    held out in turn (the training pool stays every other subject in
    ``subjects``).
"""
    + _DOC_PARAMS
)

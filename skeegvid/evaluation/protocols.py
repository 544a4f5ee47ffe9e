"""The study's evaluation protocols (method §9) on MOABB or array datasets.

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

import sys
import time
from collections.abc import Callable

import numpy as np
import pandas as pd
from sklearn.base import clone

from .data import _subset, load_dataset, split_sessions

__all__ = [
    "DEFAULT_SEEDS",
    "RESULT_COLUMNS",
    "leave_one_subject_out",
    "pooled_cross_session",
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
    "stage1_epochs",
    "stage1_best_epoch",
    "stage2_epochs",
    "stage2_best_epoch",
    "hit_max_epochs",
]

#: Default seeds: the study's five fixed seeds (method §10).
DEFAULT_SEEDS = (0, 1, 2, 3, 4)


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


def _predict(est, X) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Trial predictions, and window predictions with their trial index when available.

    A final step with ``predict_with_windows``
    (:class:`~skeegvid.decisions.WindowDecisionMixin`) gives all three from one
    model run; otherwise ``predict`` then ``predict_windows`` and
    ``window_trial_index`` where the step has them.

    Returns
    -------
    trial_pred : ndarray of shape (n_trials,)
    window_pred, window_trial : ndarray of shape (n_windows_total,) or None
    """
    Xt, final = _transform_to_final(est, X)
    if hasattr(final, "predict_with_windows"):
        trial_pred, win_pred, win_index = final.predict_with_windows(Xt)
        return np.asarray(trial_pred), np.asarray(win_pred), np.asarray(win_index)
    trial_pred = np.asarray(final.predict(Xt))
    if hasattr(final, "predict_windows") and hasattr(final, "window_trial_index"):
        return trial_pred, np.asarray(final.predict_windows(Xt)), final.window_trial_index(Xt)
    return trial_pred, None, None


def _training_record(est) -> dict:
    """Epochs run and the epoch restored, per stage, of a fitted skeegvid estimator.

    ``hit_max_epochs`` is True when a stage ran to its epoch cap (so it may
    not have converged); NaN for estimators that are not trained by epochs.
    """
    final = _final_step(est)
    record = dict.fromkeys(
        ["stage1_epochs", "stage1_best_epoch", "stage2_epochs", "stage2_best_epoch"], np.nan
    )
    record["hit_max_epochs"] = np.nan
    if not hasattr(final, "n_epochs_"):
        return record
    record["stage2_epochs"], record["stage2_best_epoch"] = final.n_epochs_, final.selected_epoch_
    hit = final.n_epochs_ >= final.max_epochs
    pre = getattr(final, "pretrainer_", None)
    if pre is not None and hasattr(pre, "n_epochs_"):
        record["stage1_epochs"], record["stage1_best_epoch"] = pre.n_epochs_, pre.selected_epoch_
        hit = hit or pre.n_epochs_ >= pre.max_epochs
    record["hit_max_epochs"] = bool(hit)
    return record


def _n_windows(est, X) -> int | float:
    size = getattr(_final_step(est), "window_size_", None)
    if not size:
        return np.nan
    lengths = [np.shape(x)[-1] for x in X]
    return int(sum(n // int(size) for n in lengths))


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
    training = _training_record(est)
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
            **training,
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
        See :func:`~skeegvid.evaluation.data.load_dataset`.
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
    """Pooled cross-session: one model on every subject's training sessions (method §9).

    Tested on every subject's evaluation sessions; one row with subject
    ``"all"`` per seed, then one row per subject from the same fitted model.
    Sessions are split by :func:`~skeegvid.evaluation.data.split_sessions` (``train_sessions``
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
    """Within-subject cross-session: one model per subject (method §9).

    Each subject's training sessions -> its evaluation sessions
    (:func:`~skeegvid.evaluation.data.split_sessions`); one row per subject and seed.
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
    """Leave-one-subject-out: all other subjects -> the held-out one (method §9).

    Every session of the other subjects trains; every session of the
    held-out subject tests, and never reaches ``fit`` (so neither
    normalisation nor early stopping nor model selection sees it). One row
    per held-out subject and seed; ``held_out`` restricts which subjects are
    held out in turn (the training pool stays every other subject in
    ``subjects``).
"""
    + _DOC_PARAMS
)

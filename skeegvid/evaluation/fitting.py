"""One fit of a protocol: build the estimator, fit it, predict, and write the rows.

The protocols (:mod:`skeegvid.evaluation.protocols`) choose the folds; this
module runs one (seed, fold): a fresh estimator (a seeded clone or a
factory's output), the training set of :func:`~skeegvid.evaluation.semisupervised.fit_set`
(the fold's training trials, optionally with hidden labels or the test
trials' unlabelled EEG), the predictions, and one result row per subject.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from sklearn.base import clone

from ..labels import unlabeled_mask
from ..pipeline import as_window_pipeline
from .data import _subset
from .semisupervised import fit_set

__all__: list[str] = []


# -- estimators -----------------------------------------------------------------------
def _make_estimator(estimator, seed):
    """A fresh estimator for one fit: the factory's output, or a seeded clone.

    A plain Pipeline comes back as a :class:`~skeegvid.pipeline.WindowPipeline`
    (the same steps), so the per-window methods route through its transformers.
    """
    if callable(estimator) and not hasattr(estimator, "fit"):
        est = estimator(seed)
        if not hasattr(est, "fit"):
            raise TypeError(
                f"The estimator factory returned {type(est).__name__}, not an estimator."
            )
        return as_window_pipeline(est)
    est = clone(estimator)
    seeds = {k: seed for k in est.get_params(deep=True) if k.endswith("random_state")}
    if seeds:
        est.set_params(**seeds)
    return as_window_pipeline(est)


def _final_step(est):
    steps = getattr(est, "steps", None)
    return _final_step(steps[-1][1]) if steps else est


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
    ``window_trial_index`` where the step has them. A Pipeline's transformers
    are applied by :class:`~skeegvid.pipeline.WindowPipeline`'s routing.

    Returns
    -------
    trial_pred : ndarray of shape (n_trials,)
    window_pred, window_trial : ndarray of shape (n_windows_total,) or None
    """
    est = as_window_pipeline(est)
    if hasattr(est, "predict_with_windows"):
        trial_pred, win_pred, win_index = est.predict_with_windows(X)
        return np.asarray(trial_pred), np.asarray(win_pred), np.asarray(win_index)
    trial_pred = np.asarray(est.predict(X))
    if hasattr(est, "predict_windows") and hasattr(est, "window_trial_index"):
        return trial_pred, np.asarray(est.predict_windows(X)), est.window_trial_index(X)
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


def resumed_seconds(est) -> float:
    """Training seconds of a fitted estimator spent before its last restart.

    A fit resumed from its :class:`~skeegvid.callbacks.TrainingCheckpoint` ran
    part of its epochs in earlier processes; their durations (restored with
    the history) are summed over both stages, so ``fit_time`` can report the
    whole fit. 0 for a fit that ran in one go.
    """
    from ..callbacks import TrainingCheckpoint

    final = _final_step(est)
    stages = [final, getattr(final, "pretrainer_", None)]
    callbacks = [
        cb
        for stage in stages
        if stage is not None
        for cb in getattr(stage, "callbacks", None) or []
    ]
    return float(
        sum(
            getattr(cb, "resumed_time_", 0.0)
            for cb in callbacks
            if isinstance(cb, TrainingCheckpoint)
        )
    )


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
    stage1_data: str = "train",
    label_fraction: float = 1.0,
) -> list[dict]:
    """Fit on the fold's training side, predict ``test``; rows for the fold (and its subjects).

    The test labels are read only after ``fit`` and ``predict``; with
    ``stage1_data="train+test"`` the test trials' EEG joins the fit unlabelled.
    """
    est = _make_estimator(estimator, seed)
    X_fit, y_fit = fit_set(
        X,
        y,
        train,
        test,
        groups=meta["subject"].to_numpy(),
        stage1_data=stage1_data,
        label_fraction=label_fraction,
        seed=seed,
    )
    start = time.perf_counter()
    est.fit(X_fit, y_fit)
    # a fit resumed from its checkpoints counts the epochs run before the restart
    fit_time = time.perf_counter() - start + resumed_seconds(est)
    X_train, X_test = _subset(X, train), _subset(X, test)
    trial_pred, win_pred, win_index = _predict(est, X_test)
    y_test = y[test]  # first read here, after fit and predict
    trial_ok = trial_pred == y_test
    win_ok = win_pred == y_test[win_index] if win_pred is not None else None
    n_train_windows = _n_windows(est, X_train)
    n_labeled = int(np.sum(~unlabeled_mask(y_fit)))  # the estimators' own marker rule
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
            "n_labeled_trials": n_labeled,
            "n_test_trials": n_test,
            "n_train_windows": n_train_windows,
            "n_test_windows": n_test_windows,
            "window_accuracy": win_acc,
            "trial_accuracy": float(trial_ok[trial_mask].mean()),
            "fit_time": fit_time,
            "stage1_data": stage1_data,
            "label_fraction": float(label_fraction),
            **training,
        }

    rows = [row(fold_subject, np.ones(len(y_test), dtype=bool))]
    if per_subject:
        for subject in sorted(pd.unique(subjects_test)):
            rows.append(row(subject, subjects_test == subject))
    return rows

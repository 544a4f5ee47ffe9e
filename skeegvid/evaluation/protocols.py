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

import pandas as pd

from .data import load_dataset, split_sessions
from .fitting import _default_model_name, _default_pretrain_label, _fit_and_score
from .semisupervised import STAGE1_DATA, check_label_fraction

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
    "stage1_data",
    "label_fraction",
    "seed",
    "subject",
    "n_train_trials",
    "n_labeled_trials",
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


# -- the fold rules: (subject label, training mask, test mask) per fold -------------
def _pooled_folds(meta, dataset, train_sessions=None):
    train = split_sessions(meta, dataset, train_sessions)
    yield "all", train, ~train


def _within_folds(meta, dataset, train_sessions=None):
    train_all = split_sessions(meta, dataset, train_sessions)
    subj = meta["subject"].to_numpy()
    for subject in sorted(pd.unique(subj)):
        rows = subj == subject
        yield subject, rows & train_all, rows & ~train_all


def _loso_folds(meta, dataset, held_out=None):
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


#: Protocol name -> (fold rule, whether each fold also gets one row per subject).
_PROTOCOLS = {
    "pooled": (_pooled_folds, True),
    "within": (_within_folds, False),
    "loso": (_loso_folds, False),
}


def _run(
    protocol: str,
    dataset,
    estimator,
    *,
    seeds,
    subjects,
    model_name,
    pretrain_label,
    n_jobs,
    verbose,
    stage1_data,
    label_fraction,
    **fold_args,
) -> pd.DataFrame:
    """The one implementation of the three protocols: folds x seeds, fitted with joblib."""
    from joblib import Parallel, delayed

    if stage1_data not in STAGE1_DATA:
        raise ValueError(f"stage1_data must be one of {STAGE1_DATA}, got {stage1_data!r}.")
    label_fraction = check_label_fraction(label_fraction)
    folds, per_subject = _PROTOCOLS[protocol]

    X, y, meta, name = load_dataset(dataset, subjects)
    model_name = model_name or _default_model_name(estimator)
    pretrain_label = pretrain_label or _default_pretrain_label(estimator)
    jobs = [
        (seed, fold, train, test)
        for seed in seeds
        for fold, train, test in folds(meta, dataset, **fold_args)
    ]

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
            stage1_data=stage1_data,
            label_fraction=label_fraction,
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
{extra}    stage1_data : {{"train", "train+test"}}, default="train"
        ``"train+test"``: the test trials' EEG joins the fit without labels
        (transductive Stage 1; only Stage 1 learns from it). Normalisation,
        the validation split and checkpoint selection still come from the
        labelled training trials, and the test labels are first read after
        ``predict``. Its rows are their own configuration (column
        ``stage1_data``), never the study's.
    label_fraction : float, default=1.0
        Fraction of the training trials that keep their label, drawn per
        subject from the seed (never from the labels); the rest join the fit
        unlabelled (see :mod:`skeegvid.evaluation.semisupervised`).

    Returns
    -------
    DataFrame
        Columns :data:`RESULT_COLUMNS`; accuracies are fractions; window
        accuracy is NaN for estimators without window-level predictions.
"""
_TRAIN_SESSIONS = """    train_sessions : list of str, optional
        The training sessions' names (default: the rule of
        :func:`~skeegvid.evaluation.data.split_sessions`).
"""
_HELD_OUT = """    held_out : list of int, optional
        The subjects held out in turn (default: every subject).
"""


def _protocol_doc(extra: str):
    """Complete a protocol's docstring with the parameters the three protocols share."""

    def decorate(func):
        func.__doc__ = func.__doc__.rstrip() + "\n" + _DOC_PARAMS.format(extra=extra)
        return func

    return decorate


# -- the protocols: each passes its arguments, as given, to the one implementation ------
@_protocol_doc(_TRAIN_SESSIONS)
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
    stage1_data: str = "train",
    label_fraction: float = 1.0,
) -> pd.DataFrame:
    """Pooled cross-session: one model on every subject's training sessions.

    The study's pooled protocol (method §9), tested on every subject's
    evaluation sessions; one row with subject ``"all"`` per seed, then one
    row per subject from the same fitted model. Sessions are split by
    :func:`~skeegvid.evaluation.data.split_sessions` (``train_sessions``
    overrides it).
    """
    return _run("pooled", **locals())


@_protocol_doc(_TRAIN_SESSIONS)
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
    stage1_data: str = "train",
    label_fraction: float = 1.0,
) -> pd.DataFrame:
    """Within-subject cross-session: one model per subject (method §9).

    Each subject's training sessions -> its evaluation sessions
    (:func:`~skeegvid.evaluation.data.split_sessions`); one row per subject and seed.
    """
    return _run("within", **locals())


@_protocol_doc(_HELD_OUT)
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
    stage1_data: str = "train",
    label_fraction: float = 1.0,
) -> pd.DataFrame:
    """Leave-one-subject-out: all other subjects -> the held-out one.

    The study's cross-subject protocol (method §9). Every session of the
    other subjects trains; every session of the held-out subject tests, and
    never reaches ``fit`` (so neither normalisation nor early stopping nor
    model selection sees it) unless ``stage1_data="train+test"``. One row
    per held-out subject and seed; ``held_out`` restricts which subjects are
    held out in turn (the training pool stays every other subject in
    ``subjects``).
    """
    return _run("loso", **locals())

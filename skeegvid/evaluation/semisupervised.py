"""What one protocol fit trains on when Stage 1 may use unlabelled EEG.

Two protocol options build on :mod:`skeegvid.labels` (``-1`` / ``None`` marks
an unlabelled trial):

- ``label_fraction < 1`` keeps the labels of that fraction of the training
  trials, drawn per subject from the seed (never from the labels), and marks the rest
  unlabelled: Stage 1 learns from every training trial, Stage 2 and a plain
  network from the labelled ones only (the label-scarcity curve);
- ``stage1_data="train+test"`` appends the test trials' EEG, unlabelled, to
  the training set (transductive new-session Stage 1). Their labels are never
  read before scoring: :func:`fit_set` does not take them.

Either way the estimator measures its input scaling, draws its validation
split and selects its checkpoints on the labelled training trials only, so
these options change what Stage 1 trains on and nothing else.
"""

from __future__ import annotations

import numpy as np
from sklearn.utils import check_random_state

from .data import _subset

__all__ = ["STAGE1_DATA", "check_label_fraction", "fit_set", "labeled_subset"]

#: ``stage1_data`` choices: the training trials only, or also the test trials' EEG.
STAGE1_DATA = ("train", "train+test")


def check_label_fraction(label_fraction) -> float:
    """Check a fraction of labelled training trials in ``(0, 1]``.

    Parameters
    ----------
    label_fraction : float

    Returns
    -------
    float
    """
    fraction = float(label_fraction)
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"label_fraction must be in (0, 1], got {label_fraction}.")
    return fraction


def labeled_subset(groups, fraction: float, seed) -> np.ndarray:
    """Which trials keep their label: ``fraction`` of each group (subject), at least one.

    The draw never reads a label, so the labels it hides cannot change which
    trials it hides (nor, then, anything the estimator sees).

    Parameters
    ----------
    groups : array-like of shape (n_trials,)
        A group per trial (the subject), so that each keeps its share.
    fraction : float
        In ``(0, 1]``; 1 keeps every label.
    seed : int, RandomState or None
        Seed of the draw; the same seed draws the same trials for every
        model, so arms at one seed are paired.

    Returns
    -------
    ndarray of bool, shape (n_trials,)
    """
    fraction = check_label_fraction(fraction)
    groups = np.asarray(groups)
    keep = np.zeros(len(groups), dtype=bool)
    if fraction == 1.0:
        keep[:] = True
        return keep
    rng = check_random_state(seed)
    for group in sorted(set(groups.tolist()), key=str):
        members = np.flatnonzero(groups == group)
        n_keep = max(1, int(round(fraction * len(members))))
        keep[rng.choice(members, size=n_keep, replace=False)] = True
    return keep


def fit_set(
    X,
    y,
    train: np.ndarray,
    test: np.ndarray,
    *,
    groups=None,
    stage1_data: str = "train",
    label_fraction: float = 1.0,
    seed=None,
):
    """The trials and labels one protocol fit trains on.

    Parameters
    ----------
    X : ndarray or list of trials
        Every trial of the dataset.
    y : ndarray of shape (n_trials,)
        Every label; only ``y[train]`` is read.
    train, test : ndarray of bool, shape (n_trials,)
        The fold's training and test trials.
    groups : ndarray of shape (n_trials,), optional
        Subject of each trial (``label_fraction`` draws per subject).
    stage1_data : {"train", "train+test"}, default="train"
        ``"train+test"`` appends the test trials, unlabelled.
    label_fraction : float, default=1.0
        Fraction of the training trials that keep their label.
    seed : int, optional
        Seed of the labelled draw.

    Returns
    -------
    X_fit : ndarray or list
        The training trials, then (``"train+test"``) the test trials.
    y_fit : ndarray
        Their labels: ``y[train]`` unchanged when every trial is labelled;
        otherwise an object array with ``None`` for the unlabelled trials
        (``None`` cannot clash with a real class, unlike ``-1``).
    """
    if stage1_data not in STAGE1_DATA:
        raise ValueError(f"stage1_data must be one of {STAGE1_DATA}, got {stage1_data!r}.")
    fraction = check_label_fraction(label_fraction)
    y_train = np.asarray(y)[train]
    X_fit = _subset(X, train)
    if fraction == 1.0 and stage1_data == "train":
        return X_fit, y_train  # the study's setting, untouched
    groups_train = np.zeros(len(y_train)) if groups is None else np.asarray(groups)[train]
    keep = labeled_subset(groups_train, fraction, seed)
    y_fit = np.empty(len(y_train), dtype=object)
    y_fit[keep] = list(y_train[keep])
    if stage1_data == "train+test":
        X_fit = _concat(X_fit, _subset(X, test))
        y_fit = np.concatenate([y_fit, np.full(int(np.sum(test)), None, dtype=object)])
    return X_fit, y_fit


def _concat(a, b):
    """Trials of ``a`` then ``b`` (arrays of one length, else a list)."""
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape[1:] == b.shape[1:]:
        return np.concatenate([a, b])
    return list(a) + list(b)

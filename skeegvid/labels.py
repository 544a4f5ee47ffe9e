"""Partially labelled targets: which trials are unlabelled, and their encoding.

scikit-learn's semi-supervised estimators (``SelfTrainingClassifier``,
``LabelPropagation``) mark an unlabelled sample with the label ``-1``. We
follow them: in a numeric ``y``, ``-1`` is the marker; in an object array
(string labels, say) ``None`` and ``-1`` are. A string array cannot hold a
marker, so every one of its labels counts (``"-1"`` is a label). When ``-1`` is
a real class, recode the labels first (e.g. to strings, or ``0..n-1``).
"""

from __future__ import annotations

import numpy as np
from sklearn.preprocessing import LabelEncoder

from .validation import check_labels

__all__ = ["UNLABELED", "encode_partial_labels", "unlabeled_mask"]

#: The marker of an unlabelled trial (``None`` also marks one in object arrays).
UNLABELED = -1


def unlabeled_mask(y) -> np.ndarray:
    """Which labels mark an unlabelled trial.

    Parameters
    ----------
    y : array-like of shape (n_trials,)
        Labels; ``-1`` (numeric), or ``None`` / ``-1`` (object arrays) mark
        unlabelled trials.

    Returns
    -------
    ndarray of bool, shape (n_trials,)
        True where the trial is unlabelled.
    """
    y = np.asarray(y)
    if y.dtype.kind in "iuf":
        return y == UNLABELED
    if y.dtype.kind == "O":
        return np.array(
            [v is None or (isinstance(v, int | np.integer) and v == UNLABELED) for v in y],
            dtype=bool,
        )
    return np.zeros(len(y), dtype=bool)  # strings, booleans: nothing can mark one


def encode_partial_labels(
    y, n_trials: int, *, min_classes: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Encode labels to ``0..n_classes-1``, with :data:`UNLABELED` for unlabelled trials.

    Parameters
    ----------
    y : array-like of shape (n_trials,)
        Labels of any type, unlabelled trials marked (see :func:`unlabeled_mask`).
    n_trials : int
        Number of trials the labels must match.
    min_classes : int, default=1
        Smallest accepted number of distinct classes among the labelled trials.

    Returns
    -------
    classes : ndarray
        The distinct labels of the labelled trials, sorted, in their own dtype
        (an object array of ints gives an int array); empty when no trial is
        labelled.
    y_enc : ndarray of int64, shape (n_trials,)
        Class indices, ``-1`` for the unlabelled trials.

    Raises
    ------
    ValueError
        For labels of the wrong shape or length, NaN labels, or fewer than
        ``min_classes`` classes among the labelled trials (unless none is
        labelled).
    """
    y = check_labels(y, n_trials, min_classes=0)
    unlabeled = unlabeled_mask(y)
    y_enc = np.full(len(y), UNLABELED, dtype=np.int64)
    if unlabeled.all():
        return np.array([]), y_enc
    labeled = y[~unlabeled]
    if y.dtype.kind == "O":
        labeled = np.asarray(labeled.tolist())  # back to the labels' own dtype
    n_classes = len(np.unique(labeled))
    if n_classes < min_classes:
        among = " among its labelled trials" if unlabeled.any() else ""
        raise ValueError(
            f"y has {n_classes} class(es){among}; a classifier needs at least {min_classes}."
        )
    encoder = LabelEncoder().fit(labeled)
    y_enc[~unlabeled] = encoder.transform(labeled)
    return encoder.classes_, y_enc

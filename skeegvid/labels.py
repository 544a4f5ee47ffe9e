"""Partially labelled targets: which trials are unlabelled, and their encoding.

scikit-learn's semi-supervised estimators (``SelfTrainingClassifier``,
``LabelPropagation``) mark an unlabelled sample with the label ``-1``. We
follow them: in a numeric ``y``, ``-1`` is the marker; in an object array
(string labels, say) ``None`` and ``-1`` are. A string array cannot hold a
marker, so every one of its labels counts (``"-1"`` is a label). When ``-1`` is
a real class, recode the labels first (e.g. to strings, or ``0..n-1``).

A missing value -- NaN, ±inf, or pandas' ``NA``/``NaT``, also inside an object
array (a pandas Series with missing string labels gives one) -- is no marker:
:func:`encode_partial_labels` raises and says how to mark the trial instead
(``y.astype(object).where(y.notna(), None)`` for a Series of strings,
``y.fillna(-1)`` for numbers). A missing label is as often a bookkeeping error
as a deliberate "unlabelled", so it is never read as one silently.
"""

from __future__ import annotations

import numpy as np
from sklearn.preprocessing import LabelEncoder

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
        For labels of the wrong shape or length, missing labels (NaN, ±inf,
        pandas' ``NA``, also in an object array), or fewer than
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


def check_labels(y, n_trials: int, *, min_classes: int = 2) -> np.ndarray:
    """Check labels: 1-D, one per trial, no missing values, enough classes.

    Parameters
    ----------
    y : array-like of shape (n_trials,) or (n_trials, 1)
        One label per trial.
    n_trials : int
        Number of trials the labels must match.
    min_classes : int, default=2
        Smallest accepted number of distinct labels.

    Returns
    -------
    y : ndarray of shape (n_trials,)
        The labels, raveled.

    Raises
    ------
    ValueError
        If ``y`` is missing, of the wrong shape or length, has too few classes,
        or holds NaN, ±inf or pandas' ``NA``/``NaT`` (also inside an object
        array, as a pandas Series with missing values gives): a missing value
        is not an unlabelled marker (``-1``, or ``None`` in an object array;
        see :mod:`skeegvid.labels`), and the message says how to mark one.
    """
    if y is None:
        raise ValueError("y is required.")
    y = np.asarray(y)
    if y.ndim == 2 and y.shape[1] == 1:
        y = y.ravel()
    if y.ndim != 1:
        raise ValueError(f"y must be 1-D with one label per trial; got shape {y.shape}.")
    if len(y) != n_trials:
        raise ValueError(f"X has {n_trials} trials but y has {len(y)} labels.")
    missing = _missing_labels(y)
    if missing.any():
        first = int(np.flatnonzero(missing)[0])
        raise ValueError(
            f"y contains NaN or infinite labels ({int(missing.sum())} of {len(y)}, e.g. "
            f"trial {first}: {y[first]}). A missing label is not read as 'unlabelled': "
            f"{_UNLABELLED_HINT[y.dtype.kind == 'O']}"
        )
    if min_classes < 1:  # partial labels: counted after the markers are removed
        return y
    n_classes = len(np.unique(y))
    if n_classes < min_classes:
        raise ValueError(f"y has {n_classes} class(es); a classifier needs at least {min_classes}.")
    return y


#: How to mark unlabelled trials (the contract of :mod:`skeegvid.labels`), for
#: numeric labels and for an object array.
_UNLABELLED_HINT = (
    "mark an unlabelled trial with -1 (skeegvid.labels.UNLABELED; for a pandas Series, "
    "y.fillna(-1)), or leave those trials out.",
    "mark an unlabelled trial with None (or -1; skeegvid.labels.UNLABELED) in an object "
    "array (for a pandas Series, y.astype(object).where(y.notna(), None)), or leave those "
    "trials out.",
)


def _missing_labels(y: np.ndarray) -> np.ndarray:
    """Where ``y`` holds NaN, ±inf or pandas' NA/NaT: values that are no label.

    ``None`` in an object array is not among them: it is the documented
    unlabelled marker (:mod:`skeegvid.labels`).
    """
    if y.dtype.kind == "f":
        return ~np.isfinite(y)
    if y.dtype.kind != "O":
        return np.zeros(len(y), dtype=bool)
    return np.fromiter((_is_missing(v) for v in y), dtype=bool, count=len(y))


def _is_missing(value) -> bool:
    if isinstance(value, float | np.floating):
        return not np.isfinite(value)
    # pandas' missing values, recognised by type so that pandas is never imported here.
    return type(value).__name__ in ("NAType", "NaTType")

"""Window scores -> decisions: the last step of the data flow.

Every estimator that decides per 1-s window (the study's level) and per
trial shares :class:`WindowDecisionMixin`. A subclass supplies one method,
``_window_scores(X)``, returning the raw scores of every window (logits or
log-probabilities) and the number of windows of each trial; the mixin turns
them into window-level and trial-level predictions, probabilities and scores,
running the model once per call.
"""

from __future__ import annotations

import numpy as np
from scipy.special import log_softmax, softmax
from sklearn.metrics import top_k_accuracy_score

from .braindecode_data import true_labels
from .windows import trial_index

__all__ = ["DECISIONS", "WindowDecisionMixin", "aggregate_windows"]

#: How window decisions become a trial decision.
DECISIONS = ("trial", "vote", "last")


def aggregate_windows(log_proba: np.ndarray, counts: np.ndarray, decision: str) -> np.ndarray:
    """Trial scores from window log-probabilities.

    Parameters
    ----------
    log_proba : ndarray of shape (n_windows_total, n_classes)
        Windows in trial order.
    counts : ndarray of shape (n_trials,)
        Windows per trial.
    decision : {"trial", "vote", "last"}
        ``"trial"``: the mean of the windows' log-probabilities; ``"vote"``: the
        fraction of windows voting for each class; ``"last"``: the last window.

    Returns
    -------
    ndarray of shape (n_trials, n_classes)
    """
    if decision not in DECISIONS:
        raise ValueError(f"decision must be one of {DECISIONS}, got {decision!r}.")
    counts = np.asarray(counts)
    if decision == "last":
        return log_proba[np.cumsum(counts) - 1]
    index = trial_index(counts)
    if decision == "vote":
        votes = np.zeros((len(counts), log_proba.shape[1]))
        np.add.at(votes, (index, log_proba.argmax(1)), 1.0)
        return votes / counts[:, None]
    sums = np.zeros((len(counts), log_proba.shape[1]))
    np.add.at(sums, index, log_proba)
    return sums / counts[:, None]


class WindowDecisionMixin:
    """Window- and trial-level decisions for estimators that score 1-s windows.

    Subclasses define ``classes_`` in ``fit``, the parameter ``decision``
    (or inherit the default ``"trial"``), and ``_window_scores(X)``.
    """

    decision = "trial"

    def _window_scores(self, X) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _window_log_proba(self, X) -> tuple[np.ndarray, np.ndarray]:
        scores, counts = self._window_scores(X)
        return log_softmax(scores.astype(np.float64), axis=1), counts

    def _trial_scores(self, X) -> np.ndarray:
        logp, counts = self._window_log_proba(X)
        return aggregate_windows(logp, counts, self.decision)

    # -- windows -------------------------------------------------------------------
    def decision_function_windows(self, X) -> np.ndarray:
        """Raw scores (logits) of every window, windows in trial order.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_windows_total, n_classes)
        """
        return self._window_scores(X)[0].astype(np.float64)

    def predict_proba_windows(self, X) -> np.ndarray:
        """Class probabilities of every window (the study's level).

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_windows_total, n_classes)
        """
        return softmax(self.decision_function_windows(X), axis=1)

    def predict_windows(self, X) -> np.ndarray:
        """Predicted label of every window.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_windows_total,)
        """
        scores = self.decision_function_windows(X)  # raises NotFittedError before classes_
        return self.classes_[scores.argmax(axis=1)]

    def predict_with_windows(self, X) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Trial labels, window labels and each window's trial, from ONE model run.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        trial_pred : ndarray of shape (n_trials,)
        window_pred : ndarray of shape (n_windows_total,)
        window_trial : ndarray of shape (n_windows_total,)
        """
        logp, counts = self._window_log_proba(X)
        trial = aggregate_windows(logp, counts, self.decision)
        return (
            self.classes_[trial.argmax(1)],
            self.classes_[logp.argmax(1)],
            trial_index(counts),
        )

    # -- trials --------------------------------------------------------------------
    def decision_function(self, X) -> np.ndarray:
        """Trial scores from the window decisions, as set by ``decision``.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_trials, n_classes), or (n_trials,) with two classes
            As in scikit-learn, a binary problem gives one score per trial,
            positive for ``classes_[1]`` (the difference of the two scores).
        """
        scores = self._trial_scores(X)
        if scores.shape[1] == 2:
            return scores[:, 1] - scores[:, 0]
        return scores

    def predict_proba(self, X) -> np.ndarray:
        """Trial class probabilities (normalised trial scores).

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_trials, n_classes)
        """
        scores = self._trial_scores(X)
        if self.decision == "vote":
            return scores
        return softmax(scores, axis=1)

    def predict(self, X) -> np.ndarray:
        """Trial labels.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_trials,)
        """
        scores = self._trial_scores(X)  # raises NotFittedError before classes_
        return self.classes_[np.argmax(scores, axis=1)]

    # -- scores --------------------------------------------------------------------
    def _encode_true(self, y, n: int) -> np.ndarray:
        y = np.asarray(y)
        if len(y) != n:
            raise ValueError(f"X has {n} trials but y has {len(y)} labels.")
        unseen = np.setdiff1d(np.unique(y), self.classes_)
        if len(unseen):
            raise ValueError(
                f"y holds labels not seen in fit: {unseen[:5].tolist()}; known classes are "
                f"{self.classes_.tolist()[:10]}."
            )
        return np.searchsorted(self.classes_, y)

    def score(self, X, y=None, sample_weight=None) -> float:
        """Trial accuracy over the labelled trials.

        Trials marked unlabelled (``-1``, see :mod:`skeegvid.labels`) are left
        out, so cross-validation over partially labelled ``y`` (e.g.
        ``GridSearchCV``) scores only the trials whose label is known.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.
        y : array-like of shape (n_trials,), optional
            True labels; ``-1`` (or ``None``) marks a trial left out. Required,
            except with a braindecode dataset, whose targets are the default.
        sample_weight : array-like of shape (n_trials,), optional
            Weights of the trials.

        Returns
        -------
        float
        """
        from .labels import unlabeled_mask

        y = true_labels(X, y, estimator=type(self).__name__)
        pred = self._trial_scores(X).argmax(1)
        y = np.asarray(y)
        if len(y) != len(pred):
            raise ValueError(f"X has {len(pred)} trials but y has {len(y)} labels.")
        keep = ~unlabeled_mask(y)
        if not keep.any():
            raise ValueError("Every trial of y is unlabelled (-1); there is nothing to score.")
        labeled = y[keep] if y.dtype != object else np.asarray(y[keep].tolist())
        true = self._encode_true(labeled, int(keep.sum()))
        weights = None if sample_weight is None else np.asarray(sample_weight)[keep]
        return float(np.average(pred[keep] == true, weights=weights))

    def score_windows(self, X, y=None) -> float:
        """Window accuracy (each window carries its trial's label).

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.
        y : array-like of shape (n_trials,), optional
            True labels (a braindecode dataset's targets by default). Each window
            carries its trial's label.

        Returns
        -------
        float
        """
        return self.top_k_score(X, y, k=1, level="window")

    def top_k_score(self, X, y=None, k: int = 5, level: str = "window") -> float:
        """Top-k accuracy at window or trial level (Top-1/Top-5 for 48 cells).

        Parameters
        ----------
        X : trials
            Test trials, as ``fit`` takes them.
        y : array-like of shape (n_trials,), optional
            Their true labels; a braindecode dataset's targets by default.
        k : int, default=5
            Clipped to the number of classes.
        level : {"window", "trial"}, default="window"
            Score every 1-s window, or each trial's decision.

        Returns
        -------
        float
        """
        y = true_labels(X, y, estimator=type(self).__name__)
        if level == "window":
            scores, counts = self._window_scores(X)
            true = np.repeat(self._encode_true(y, len(counts)), counts)
        elif level == "trial":
            scores = self._trial_scores(X)
            true = self._encode_true(y, len(scores))
        else:
            raise ValueError(f"level must be 'window' or 'trial', got {level!r}.")
        n_classes = scores.shape[1]
        k = min(int(k), n_classes)
        if k >= n_classes:
            return 1.0
        if n_classes == 2:  # k == 1: scikit-learn wants one score per sample
            return float(np.mean(scores.argmax(1) == true))
        labels = np.arange(n_classes)
        return float(top_k_accuracy_score(true, scores, k=k, labels=labels))

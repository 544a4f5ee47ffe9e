"""Step 5 of the study's preprocessing (method §3): per-channel standardisation.

The only step that learns from its training data: the statistics come from the
trials given to ``fit`` and are applied unchanged to validation and test data.
"""

from __future__ import annotations

from numbers import Real

import numpy as np

from ..scaling import check_finite_statistics
from ._trials import _TrialTransformer

__all__ = ["ChannelStandardizer"]


class ChannelStandardizer(_TrialTransformer):
    """Standardise each channel with statistics of the training trials.

    ``fit`` computes each channel's mean and standard deviation over all trials
    and samples (ragged trials weigh by their length); ``transform`` applies
    ``(x - mean_) / scale_`` unchanged, so validation and test data never feed
    the statistics (method §2).

    Parameters
    ----------
    eps : float, default=1e-8
        Floor of ``scale_``: a channel whose standard deviation is below
        ``eps`` (flat) is divided by ``eps`` instead of by ~0. A floor rather
        than ``std + eps`` keeps ordinary channels exactly at unit variance
        even for data in Volts (std ~1e-5).

    Attributes
    ----------
    mean_ : ndarray of shape (n_chans,)
        Per-channel mean of the training data.
    scale_ : ndarray of shape (n_chans,)
        Per-channel standard deviation of the training data, at least ``eps``.
    n_chans_ : int
        Number of channels seen in ``fit``.
    n_samples_seen_ : int
        Number of time samples per channel used (all trials together).
    """

    def __init__(self, eps: float = 1e-8):
        self.eps = eps

    def fit(self, X, y=None) -> ChannelStandardizer:
        """Compute the per-channel mean and standard deviation.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite training trials.
        y : array-like of shape (n_trials,), optional
            Only read for unlabelled markers (``-1``, see :mod:`skeegvid.labels`):
            when some trials are labelled, the statistics come from those
            alone, so unlabelled EEG given to Stage 1 (a test session's, say)
            never sets the normalisation.

        Returns
        -------
        self : ChannelStandardizer

        Raises
        ------
        ValueError
            If a channel's mean or standard deviation is not finite (values
            whose square overflows, such as 1e300): the message names the
            channel and the trial that reaches the largest amplitude on it.
        """
        if not isinstance(self.eps, Real) or not np.isfinite(self.eps) or self.eps < 0:
            raise ValueError(f"eps must be a non-negative number, got {self.eps!r}.")
        X, kept = _labeled_trials(X, y)
        trials = self._validate(X, fitted=False)
        values = trials.data if trials.ragged else [trials.data]
        # Two passes (mean, then squared deviations) for numerical accuracy.
        n = sum(v.shape[-1] * (v.shape[0] if v.ndim == 3 else 1) for v in values)
        axes = lambda v: (0, 2) if v.ndim == 3 else 1  # noqa: E731
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is checked below
            mean = sum(v.sum(axis=axes(v)) for v in values) / n
            var = sum(((v - mean[:, None]) ** 2).sum(axis=axes(v)) for v in values) / n
        scale = np.maximum(np.sqrt(var), float(self.eps))
        check_finite_statistics(
            mean,
            scale,
            trials.data,
            ids=kept,
            ch_names=trials.info.ch_names,
            prefix=f"{type(self).__name__}: ",
        )
        self.mean_ = mean
        self.scale_ = scale
        self.n_chans_ = trials.n_chans
        self.n_samples_seen_ = int(n)
        return self

    def transform(self, X):
        """Standardise ``X`` per channel: ``(X - mean_) / scale_``.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite trials with the channels seen in ``fit``.

        Returns
        -------
        X_standardized : ndarray or list of ndarrays
            New float64 trials of the same shapes (Epochs give a 3-D array).
        """
        trials = self._validate(X, fitted=True)
        mean, scale = self.mean_[:, None], self.scale_[:, None]
        return trials.wrap(trials.map(lambda x: (x - mean) / scale))


def _labeled_trials(X, y):
    """The labelled trials of ``X`` when ``y`` marks some as unlabelled, else ``X``;
    and the indices of the trials kept (None when all are)."""
    if y is None:
        return X, None
    from ..labels import unlabeled_mask

    unlabeled = unlabeled_mask(np.ravel(np.asarray(y)))
    if not unlabeled.any() or unlabeled.all() or len(unlabeled) != len(X):
        return X, None  # length mismatches are left to the estimators' own checks
    keep = np.flatnonzero(~unlabeled)
    if isinstance(X, list | tuple):
        return [X[i] for i in keep], keep
    return X[keep], keep

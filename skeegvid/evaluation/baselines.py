"""Classical anchors measured beside the networks: tangent space + LR and CSP + LDA.

Both are trial-level pipelines: a band-pass (8–30 Hz by default, the usual
motor-imagery band) and per-channel standardisation from
:func:`~skeegvid.preprocessing.make_preprocessing` (fitted on the training
trials only), then pyRiemann's ``Covariances("oas")`` + ``TangentSpace`` +
``LogisticRegression``, or ``CSP`` + ``LinearDiscriminantAnalysis``.

With ``window_size`` they are also available at window level: the
band-pass runs on whole trials (no edge effects inside a trial), then
:class:`WindowedClassifier` treats each 1-s window as an independent trial
(each carrying its trial's label) for fitting and prediction, and a trial's
decision is the mean of its windows' log-probabilities (the same rule as
``EEGVIDClassifier(decision="trial")``). That is how the anchors are put next
to the study's window-level numbers (method §11).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.utils.validation import check_is_fitted

from ..decisions import WindowDecisionMixin
from ..pipeline import WindowPipeline
from ..preprocessing import make_preprocessing
from ..validation import check_trials
from ..windows import to_windows, trial_index

__all__ = ["WindowedClassifier", "make_csp_lda", "make_ts_lr"]


class WindowedClassifier(WindowDecisionMixin, ClassifierMixin, BaseEstimator):
    """Fit and predict a trial-level classifier on 1-s windows.

    Each trial ``(n_chans, n_times)`` is cut into ``n_times // window_size``
    non-overlapping windows (the remainder is dropped); every window is a
    sample for ``estimator`` with its trial's label. The window scores are
    the estimator's log-probabilities (clipped at ``1e-12``); the window and
    trial decisions, ``score``, ``score_windows`` and ``top_k_score`` come
    from :class:`~skeegvid.decisions.WindowDecisionMixin` (a trial's
    decision is the mean of its windows' log-probabilities).

    Parameters
    ----------
    estimator : classifier on ``(n, n_chans, window_size)`` arrays
        Cloned in ``fit``; needs ``predict_proba``.
    window_size : int, default=250
        Samples per window (1 s at 250 Hz).

    Attributes
    ----------
    estimator_ : the fitted clone
    classes_ : ndarray
    window_size_ : int
    """

    def __init__(self, estimator, window_size: int = 250):
        self.estimator = estimator
        self.window_size = window_size

    def _bank(self, X) -> tuple[np.ndarray, np.ndarray]:
        X, _ = check_trials(X, window_size=int(self.window_size))
        bank, counts = to_windows(X, int(self.window_size))
        return np.asarray(bank, dtype=np.float64), counts

    def fit(self, X, y):
        """Fit on every window of every trial.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials.
        y : array-like of shape (n_trials,)
            Labels; every window carries its trial's.

        Returns
        -------
        self
        """
        bank, counts = self._bank(X)
        y = np.asarray(y)
        if len(y) != len(counts):
            raise ValueError(f"X has {len(counts)} trials but y has {len(y)} labels.")
        self.window_size_ = int(self.window_size)
        self.estimator_ = clone(self.estimator).fit(bank, np.repeat(y, counts))
        self.classes_ = self.estimator_.classes_
        return self

    def _window_scores(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Clipped log-probabilities of every window, and the windows per trial."""
        check_is_fitted(self, "estimator_")
        bank, counts = self._bank(X)
        proba = self.estimator_.predict_proba(bank)
        return np.log(np.clip(proba, 1e-12, None)), counts

    def window_trial_index(self, X) -> np.ndarray:
        """Trial index of each window of :meth:`predict_windows`.

        Parameters
        ----------
        X : array of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials, as in ``fit``.

        Returns
        -------
        ndarray of shape (n_windows_total,)
        """
        _, counts = self._bank(X)
        return trial_index(counts)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.three_d_array = True
        tags.input_tags.two_d_array = False
        return tags


def _anchor_preprocessing(sfreq: float, l_freq: float, h_freq: float) -> Pipeline:
    # No smoothing: the 8-30 Hz band is well below the smoother's roll-off anyway.
    pipe = make_preprocessing(sfreq, l_freq=l_freq, h_freq=h_freq, smoothing=None)
    # Drop the "passthrough" step: MOABB 1.7's evaluations mark every step of a
    # fitted Pipeline and fail on a string step.
    return Pipeline([(name, step) for name, step in pipe.steps if step != "passthrough"])


def _finish(preprocessing, clf, window_size):
    if window_size is not None:
        clf = WindowedClassifier(clf, window_size=int(window_size))
    return WindowPipeline([("preprocessing", preprocessing), ("classifier", clf)])


def make_ts_lr(
    sfreq: float = 250.0,
    *,
    l_freq: float = 8.0,
    h_freq: float = 30.0,
    window_size: int | None = None,
    C: float = 1.0,
) -> Pipeline:
    """Band-pass + OAS covariances + tangent space + logistic regression.

    Parameters
    ----------
    sfreq : float, default=250.0
    l_freq, h_freq : float, default=8.0, 30.0
        Pass band of the band-pass filter in Hz.
    window_size : int, optional
        If given, fit and decide per window (see :class:`WindowedClassifier`).
    C : float, default=1.0
        Inverse regularisation of the logistic regression.

    Returns
    -------
    Pipeline
        Steps ``"preprocessing"`` and ``"classifier"``.
    """
    from pyriemann.estimation import Covariances
    from pyriemann.tangentspace import TangentSpace
    from sklearn.linear_model import LogisticRegression

    clf = make_pipeline(
        Covariances("oas"), TangentSpace(metric="riemann"), LogisticRegression(C=C, max_iter=1000)
    )
    return _finish(_anchor_preprocessing(sfreq, l_freq, h_freq), clf, window_size)


def make_csp_lda(
    sfreq: float = 250.0,
    *,
    l_freq: float = 8.0,
    h_freq: float = 30.0,
    window_size: int | None = None,
    n_components: int | None = None,
) -> Pipeline:
    """Band-pass + CSP (log-variance features) + LDA.

    Uses pyRiemann's ``CSP`` on OAS covariances (``nfilter`` = all channels
    for 3-channel data, at most 6 by default).

    Parameters
    ----------
    sfreq : float, default=250.0
    l_freq, h_freq : float, default=8.0, 30.0
    window_size : int, optional
        If given, fit and decide per window.
    n_components : int, optional
        CSP filters kept; default ``min(6, n_chans)`` at fit time.

    Returns
    -------
    Pipeline
    """
    from pyriemann.estimation import Covariances
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

    clf = make_pipeline(
        Covariances("oas"), _CSP(n_components=n_components), LinearDiscriminantAnalysis()
    )
    return _finish(_anchor_preprocessing(sfreq, l_freq, h_freq), clf, window_size)


class _CSP(BaseEstimator):
    """pyRiemann's CSP with the filter count resolved from the data."""

    def __init__(self, n_components: int | None = None):
        self.n_components = n_components

    def fit(self, X, y):
        from pyriemann.spatialfilters import CSP

        n = self.n_components or min(6, X.shape[1])
        self.csp_ = CSP(nfilter=int(n), log=True).fit(X, y)
        return self

    def transform(self, X):
        return self.csp_.transform(X)

    def fit_transform(self, X, y):
        return self.fit(X, y).transform(X)

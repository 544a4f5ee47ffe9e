"""Steps 1 and 2 of the study's preprocessing (method §3): non-finite values and outliers.

Both steps work on each trial and channel on its own, so nothing leaks between
trials and ``fit`` learns nothing. Both can hand :class:`mne.Epochs` on as
Epochs (``keep_epochs=True``), so that a later band-pass can read the sampling
frequency.
"""

from __future__ import annotations

import warnings
from numbers import Real

import numpy as np

from ._trials import _Trials, _TrialTransformer

__all__ = ["NonFiniteRepair", "NonFiniteWarning", "RobustClipper"]

# Scale that turns a median absolute deviation into a Gaussian standard deviation.
_MAD_TO_STD = 1.4826
# Same for the mean absolute deviation (sqrt(pi / 2)), the fallback when MAD is 0.
_MEANAD_TO_STD = 1.2533


class NonFiniteWarning(UserWarning):
    """Warning issued when :class:`NonFiniteRepair` repaired NaN or inf values."""


# --------------------------------------------------------------------------------------
# 1. Non-finite values


def _repair_rows(x: np.ndarray) -> tuple[np.ndarray, int]:
    """Interpolate the non-finite samples of each row of ``x`` (..., n_times)."""
    finite = np.isfinite(x)
    n_bad = int(finite.size - np.count_nonzero(finite))
    if n_bad == 0:
        return x, 0
    out = x.reshape(-1, x.shape[-1]).copy()
    fin = finite.reshape(out.shape)
    t = np.arange(out.shape[1])
    for row in np.flatnonzero(~fin.all(axis=1)):
        ok = fin[row]
        if not ok.any():
            out[row] = 0.0  # nothing to interpolate from
        else:
            # np.interp extrapolates with the first/last finite value (constant edges).
            out[row, ~ok] = np.interp(t[~ok], t[ok], out[row, ok])
    return out.reshape(x.shape), n_bad


class NonFiniteRepair(_TrialTransformer):
    """Repair NaN and ±inf values and count them (method §3, step 1).

    Per trial and channel, each non-finite sample is replaced by linear
    interpolation over time between its nearest finite neighbours; leading and
    trailing runs take the first / last finite value (constant extrapolation),
    and a channel with no finite sample at all becomes 0. Each trial is repaired
    on its own, so nothing leaks between trials and ``fit`` learns nothing.

    Parameters
    ----------
    keep_epochs : bool, default=False
        If True, an :class:`mne.Epochs` input gives an :class:`mne.EpochsArray`
        back (same info, events, metadata), so that a later band-pass can read
        its sampling frequency; otherwise Epochs become a 3-D array.

    Attributes
    ----------
    n_repaired_ : int
        Number of values repaired in the data given to ``fit``.
    last_n_repaired_ : int
        Number of values repaired by the last call of ``transform`` (or
        ``fit_transform``). A :class:`NonFiniteWarning` stating this count is
        issued whenever it is positive.
    n_chans_ : int
        Number of channels seen in ``fit``.

    Examples
    --------
    >>> import numpy as np, warnings
    >>> X = np.array([[[0.0, np.nan, 2.0, np.inf]]])
    >>> rep = NonFiniteRepair()
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore", NonFiniteWarning)
    ...     Xr = rep.fit_transform(X)
    >>> Xr.tolist(), rep.last_n_repaired_
    ([[[0.0, 1.0, 2.0, 2.0]]], 2)
    """

    _allow_nonfinite = True

    def __init__(self, keep_epochs: bool = False):
        self.keep_epochs = keep_epochs

    def fit(self, X, y=None) -> NonFiniteRepair:
        """Count the non-finite values of ``X``.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials; they may hold NaN and inf.
        y : None
            Ignored.

        Returns
        -------
        self : NonFiniteRepair
        """
        trials = self._validate(X, fitted=False)
        self.n_chans_ = trials.n_chans
        values = trials.data if trials.ragged else [trials.data]
        self.n_repaired_ = int(sum(v.size - np.count_nonzero(np.isfinite(v)) for v in values))
        return self

    def transform(self, X):
        """Repair the non-finite values of ``X``.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials with the channels seen in ``fit``.

        Returns
        -------
        X_repaired : ndarray, list of ndarrays, or mne.EpochsArray
            Float64 trials without NaN or inf, in the container ``X`` came in
            (Epochs only with ``keep_epochs=True``); ``X`` itself is left unchanged.
        """
        trials = self._validate(X, fitted=True)
        return self._repair(trials)

    def fit_transform(self, X, y=None):
        """Fit and repair in one pass (one warning, not two).

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials; they may hold NaN and inf.
        y : None
            Ignored.

        Returns
        -------
        X_repaired : ndarray, list of ndarrays, or mne.EpochsArray
            As :meth:`transform`.
        """
        trials = self._validate(X, fitted=False)
        self.n_chans_ = trials.n_chans
        out = self._repair(trials)
        self.n_repaired_ = self.last_n_repaired_
        return out

    def _repair(self, trials: _Trials):
        counts: list[int] = []

        def repair(x):
            out, n = _repair_rows(x)
            counts.append(n)
            return out

        data = trials.map(repair)
        self.last_n_repaired_ = int(sum(counts))
        if self.last_n_repaired_:
            n_values = sum(np.size(v) for v in (data if trials.ragged else [data]))
            warnings.warn(
                f"NonFiniteRepair repaired {self.last_n_repaired_} non-finite value(s) "
                f"(NaN or inf) out of {n_values} by linear interpolation over time.",
                NonFiniteWarning,
                stacklevel=3,
            )
        return trials.wrap(data, keep_epochs=self.keep_epochs)


# --------------------------------------------------------------------------------------
# 2. Outliers


def _robust_clip(x: np.ndarray, z: float) -> np.ndarray:
    med = np.median(x, axis=-1, keepdims=True)
    dev = np.abs(x - med)
    sigma = _MAD_TO_STD * np.median(dev, axis=-1, keepdims=True)
    # MAD is 0 when over half the samples are equal (e.g. a flat channel with a spike):
    # fall back to the mean absolute deviation, which is 0 only for a constant channel.
    fallback = _MEANAD_TO_STD * dev.mean(axis=-1, keepdims=True)
    sigma = np.where(sigma > 0, sigma, fallback)
    return np.clip(x, med - z * sigma, med + z * sigma)


class RobustClipper(_TrialTransformer):
    """Clip outliers at a robust z-score, per trial and channel (method §3, step 2).

    Each channel of each trial is clipped to ``median ± z * 1.4826 * MAD`` of
    its own samples (MAD: median absolute deviation from the median; 1.4826
    makes it a standard deviation for Gaussian data). Only the trial's own
    samples are used, so nothing leaks between trials and ``fit`` learns
    nothing. Where MAD is 0 (more than half the samples equal), the scale is
    ``1.2533 *`` the mean absolute deviation instead; a constant channel is
    left as it is.

    Parameters
    ----------
    z : float, default=5.0
        Robust z-score at which to clip; must be positive. ``np.inf`` disables
        clipping.
    keep_epochs : bool, default=False
        If True, an :class:`mne.Epochs` input gives an :class:`mne.EpochsArray`
        back (see :class:`NonFiniteRepair`); otherwise a 3-D array.

    Attributes
    ----------
    n_chans_ : int
        Number of channels seen in ``fit``.
    """

    def __init__(self, z: float = 5.0, keep_epochs: bool = False):
        self.z = z
        self.keep_epochs = keep_epochs

    def fit(self, X, y=None) -> RobustClipper:
        """Check the parameters and ``X`` (nothing is learned).

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite trials.
        y : None
            Ignored.

        Returns
        -------
        self : RobustClipper
        """
        if (
            not isinstance(self.z, Real)
            or isinstance(self.z, bool)
            or np.isnan(self.z)
            or self.z <= 0
        ):
            raise ValueError(f"z must be a positive number (np.inf: no clipping), got {self.z!r}.")
        trials = self._validate(X, fitted=False)
        self.n_chans_ = trials.n_chans
        return self

    def transform(self, X):
        """Clip ``X`` per trial and channel.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite trials with the channels seen in ``fit``.

        Returns
        -------
        X_clipped : ndarray, list of ndarrays, or mne.EpochsArray
            New float64 trials, in the container ``X`` came in (Epochs only with
            ``keep_epochs=True``).
        """
        trials = self._validate(X, fitted=True)
        z = float(self.z)
        if np.isinf(z):
            data = trials.map(np.array)
        else:
            data = trials.map(lambda x: _robust_clip(x, z))
        return trials.wrap(data, keep_epochs=self.keep_epochs)

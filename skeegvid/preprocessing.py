"""The study's fixed preprocessing pipeline as scikit-learn transformers (SPEC §3).

Each transformer does ONE step:

1. :class:`NonFiniteRepair` -- NaN / inf repaired by linear interpolation, counted;
2. :class:`RobustClipper` -- outliers clipped at a robust z-score;
3. :class:`BandPassFilter` -- 4th-order Butterworth band-pass 0.5-45 Hz, zero-phase;
4. :class:`Smoother` -- light centred moving-average smoothing;
5. :class:`ChannelStandardizer` -- per-channel mean / std fitted on training data only.

:func:`make_preprocessing` chains them into a :class:`sklearn.pipeline.Pipeline`.

Input containers
----------------
Every transformer accepts trials as

- a 3-D array ``(n_trials, n_chans, n_times)`` -> a 3-D float64 array;
- a ragged list (or tuple) of 2-D arrays ``(n_chans, n_times_i)``, e.g. VIG-48 cues of
  3-6 s -> a list of 2-D float64 arrays of the same lengths (a 1-D object array of
  2-D arrays gives a 1-D object array back);
- an :class:`mne.Epochs` -> its ``get_data()`` (Volts, like MOABB arrays; all its
  channels, so pick the EEG channels beforehand) as a 3-D float64 array, and its
  sampling frequency is read from ``epochs.info["sfreq"]``.

Only steps 1-2 can hand Epochs on as Epochs (``keep_epochs=True``, which
:func:`make_preprocessing` sets): they do not need the sampling frequency, and this is
how ``epochs.info["sfreq"]`` reaches the band-pass inside a pipeline. The band-pass is
the step that consumes the Epochs; its output and everything after it are arrays.

No step ever reshapes its input: a trial keeps its channels and samples.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.signal import butter, sosfiltfilt
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.pipeline import Pipeline
from sklearn.utils.validation import check_is_fitted

__all__ = [
    "BandPassFilter",
    "ChannelStandardizer",
    "NonFiniteRepair",
    "NonFiniteWarning",
    "RobustClipper",
    "ShortTrialWarning",
    "Smoother",
    "make_preprocessing",
]

# Scale that turns a median absolute deviation into a Gaussian standard deviation.
_MAD_TO_STD = 1.4826
# Same for the mean absolute deviation (sqrt(pi / 2)), the fallback when MAD is 0.
_MEANAD_TO_STD = 1.2533


class NonFiniteWarning(UserWarning):
    """Warning issued when :class:`NonFiniteRepair` repaired NaN or inf values."""


class ShortTrialWarning(UserWarning):
    """Warning issued when trials are too short for the band-pass's default padding."""


# --------------------------------------------------------------------------------------
# Input handling shared by all steps


@dataclass
class _Trials:
    """Validated trials: a 3-D float64 array or a list of 2-D float64 arrays."""

    data: np.ndarray | list[np.ndarray]
    kind: str  # "array", "list", "object" or "epochs"
    n_chans: int
    sfreq: float | None = None
    epochs: Any = None  # the input Epochs, to rebuild Epochs with keep_epochs=True

    @property
    def ragged(self) -> bool:
        return isinstance(self.data, list)

    def map(self, func: Callable[[np.ndarray], np.ndarray]) -> np.ndarray | list[np.ndarray]:
        """Apply ``func`` (which works along the last axis) to the trials."""
        if self.ragged:
            return [func(trial) for trial in self.data]
        return func(self.data)

    def wrap(self, data: np.ndarray | list[np.ndarray], keep_epochs: bool = False):
        """Return ``data`` in the container the trials came in."""
        if self.kind == "list":
            return list(data)
        if self.kind == "object":
            out = np.empty(len(data), dtype=object)
            out[:] = list(data)
            return out
        if self.kind == "epochs" and keep_epochs:
            import mne

            ep = self.epochs
            return mne.EpochsArray(
                data,
                ep.info,
                events=ep.events,
                tmin=ep.tmin,
                event_id=ep.event_id,
                metadata=ep.metadata,
                verbose=False,
            )
        return data


def _is_epochs(X) -> bool:
    # mne is only imported if the caller already did so: an Epochs cannot exist otherwise.
    if "mne" not in sys.modules:
        return False
    import mne

    return isinstance(X, mne.BaseEpochs)


def _check_float(arr: np.ndarray, what: str) -> np.ndarray:
    if arr.dtype == object:
        raise TypeError(
            f"{what} has dtype object; expected real numbers. Pass a 3-D numeric array or a "
            "list of 2-D numeric arrays."
        )
    if np.issubdtype(arr.dtype, np.complexfloating):
        raise TypeError(f"{what} is complex ({arr.dtype}); EEG trials must be real-valued.")
    if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.number):
        raise TypeError(f"{what} has non-numeric dtype {arr.dtype}; expected real numbers.")
    return arr.astype(np.float64, copy=False)


def _check_trials(X, *, allow_nonfinite: bool = False, estimator: str = "") -> _Trials:
    """Validate trials and convert them to float64 (never in place, never reshaped)."""
    prefix = f"{estimator}: " if estimator else ""
    sfreq, epochs = None, None
    if _is_epochs(X):
        epochs = X
        sfreq = float(X.info["sfreq"])
        arr = np.asarray(X.get_data())
        kind = "epochs"
    elif isinstance(X, (list, tuple)) or (isinstance(X, np.ndarray) and X.dtype == object):
        kind = "object" if isinstance(X, np.ndarray) else "list"
        if isinstance(X, np.ndarray) and X.ndim != 1:
            raise ValueError(
                f"{prefix}an object array of trials must be 1-D (one 2-D array per trial), "
                f"got shape {X.shape}."
            )
        if len(X) == 0:
            raise ValueError(f"{prefix}got an empty list of trials.")
        trials = []
        for i, trial in enumerate(X):
            trial = _check_float(np.asarray(trial), f"{prefix}trial {i}")
            if trial.ndim != 2:
                raise ValueError(
                    f"{prefix}each trial of a list must be 2-D (n_chans, n_times); trial {i} "
                    f"has {trial.ndim} dimension(s) and shape {trial.shape}."
                )
            if trial.shape[1] == 0:
                raise ValueError(f"{prefix}trial {i} has no samples (shape {trial.shape}).")
            if trials and trial.shape[0] != trials[0].shape[0]:
                raise ValueError(
                    f"{prefix}all trials must have the same channels; trial 0 has "
                    f"{trials[0].shape[0]} channels, trial {i} has {trial.shape[0]}."
                )
            trials.append(trial)
        if trials[0].shape[0] == 0:
            raise ValueError(f"{prefix}trials have no channels.")
        if not allow_nonfinite:
            for i, trial in enumerate(trials):
                _check_finite(trial, f"{prefix}trial {i}", estimator)
        return _Trials(trials, kind, trials[0].shape[0])
    else:
        arr = np.asarray(X)
        kind = "array"
    arr = _check_float(arr, f"{prefix}X")
    if arr.ndim != 3:
        raise ValueError(
            f"{prefix}expected trials of shape (n_trials, n_chans, n_times) or a list of 2-D "
            f"(n_chans, n_times) arrays, got an array with {arr.ndim} dimension(s) and shape "
            f"{arr.shape}."
        )
    if 0 in arr.shape:
        raise ValueError(f"{prefix}got an empty array of trials, shape {arr.shape}.")
    if not allow_nonfinite:
        _check_finite(arr, f"{prefix}X", estimator)
    return _Trials(arr, kind, arr.shape[1], sfreq=sfreq, epochs=epochs)


def _check_finite(arr: np.ndarray, what: str, estimator: str) -> None:
    if not np.all(np.isfinite(arr)):
        n_bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(
            f"{what} contains {n_bad} NaN or infinite value(s); {estimator or 'this step'} "
            "needs finite data. Repair them first with NonFiniteRepair (the first step of "
            "make_preprocessing)."
        )


def _check_n_chans(est, trials: _Trials) -> None:
    if trials.n_chans != est.n_chans_:
        raise ValueError(
            f"{type(est).__name__} was fitted on trials with {est.n_chans_} channels, but "
            f"transform got {trials.n_chans} channels."
        )


class _TrialTransformer(TransformerMixin, BaseEstimator):
    """Base of the steps: 3-D tags and the fitted channel count."""

    _allow_nonfinite = False

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.three_d_array = True
        tags.input_tags.allow_nan = self._allow_nonfinite
        return tags

    def _validate(self, X, *, fitted: bool) -> _Trials:
        trials = _check_trials(
            X, allow_nonfinite=self._allow_nonfinite, estimator=type(self).__name__
        )
        if fitted:
            check_is_fitted(self, "n_chans_")
            _check_n_chans(self, trials)
        return trials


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
    """Repair NaN and ±inf values and count them (SPEC §3, step 1).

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

    def fit(self, X, y=None):
        """Count the non-finite values of ``X``; returns self."""
        trials = self._validate(X, fitted=False)
        self.n_chans_ = trials.n_chans
        values = trials.data if trials.ragged else [trials.data]
        self.n_repaired_ = int(sum(v.size - np.count_nonzero(np.isfinite(v)) for v in values))
        return self

    def transform(self, X):
        """Return ``X`` with its non-finite values repaired (a new array)."""
        trials = self._validate(X, fitted=True)
        return self._repair(trials)

    def fit_transform(self, X, y=None):
        """Fit and repair in one pass (one warning, not two)."""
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
    """Clip outliers at a robust z-score, per trial and channel (SPEC §3, step 2).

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

    def fit(self, X, y=None):
        """Check the parameters and ``X``; returns self (nothing is learned)."""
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
        """Return ``X`` clipped per trial and channel (a new array)."""
        trials = self._validate(X, fitted=True)
        z = float(self.z)
        if np.isinf(z):
            data = trials.map(np.array)
        else:
            data = trials.map(lambda x: _robust_clip(x, z))
        return trials.wrap(data, keep_epochs=self.keep_epochs)


# --------------------------------------------------------------------------------------
# 3. Band-pass


class BandPassFilter(_TrialTransformer):
    """Zero-phase Butterworth band-pass along time (SPEC §3, step 3).

    The filter is designed with ``scipy.signal.butter(order, [l_freq, h_freq],
    btype="bandpass", fs=sfreq, output="sos")`` and applied forward and
    backward with :func:`scipy.signal.sosfiltfilt` (the same as MNE's
    ``filter_data(method="iir", iir_params=dict(order=4, ftype="butter"))``,
    whose default phase is also forward-backward, without MNE's import cost).

    Effective order: ``order`` is the order of the Butterworth prototype, as
    in SciPy and MNE; the band-pass transfer function therefore has ``2 *
    order`` poles (``order`` per edge). Filtering forward and backward squares
    the magnitude response: the phase is exactly zero, the roll-off per edge
    is that of a ``2 * order``-th order filter (48 dB/octave for order 4),
    and the gain at ``l_freq`` and ``h_freq`` is -6 dB instead of -3 dB. SPEC
    §3's "4th-order Butterworth, zero-phase" is read as ``order=4`` in this
    convention.

    Parameters
    ----------
    sfreq : float or None, default=None
        Sampling frequency in Hz. None: taken from the :class:`mne.Epochs`
        given to ``fit`` (an error otherwise). When both are given they must
        agree.
    l_freq : float or None, default=0.5
        Lower pass-band edge in Hz; None gives a low-pass filter.
    h_freq : float or None, default=45.0
        Upper pass-band edge in Hz; None gives a high-pass filter. Must be
        below the Nyquist frequency ``sfreq / 2``: an ``h_freq`` at or above
        it raises a ValueError rather than being clamped, since clamping would
        silently change the pipeline between datasets.
    order : int, default=4
        Order of the Butterworth prototype (see above).

    Attributes
    ----------
    sfreq_ : float
        Sampling frequency used.
    sos_ : ndarray of shape (n_sections, 6)
        Second-order sections of the filter (one pass).
    padlen_ : int
        Odd-extension length used by ``sosfiltfilt`` for trials long enough.
    n_chans_ : int
        Number of channels seen in ``fit``.

    Notes
    -----
    ``sosfiltfilt`` pads each trial at both ends by an odd extension of
    ``padlen_`` samples. A trial of at most ``padlen_`` samples is filtered
    with the padding shortened to ``n_times - 1`` and a
    :class:`ShortTrialWarning`; a trial of a single sample cannot be filtered
    (ValueError). Either way a high-pass at 0.5 Hz has transients of a few
    seconds at the trial edges: filter long trials, then cut windows.
    Transforming :class:`mne.Epochs` whose sampling frequency differs from
    ``sfreq_`` raises a ValueError.
    """

    def __init__(
        self,
        sfreq: float | None = None,
        l_freq: float | None = 0.5,
        h_freq: float | None = 45.0,
        order: int = 4,
    ):
        self.sfreq = sfreq
        self.l_freq = l_freq
        self.h_freq = h_freq
        self.order = order

    def _resolve_sfreq(self, trials: _Trials) -> float:
        if self.sfreq is not None:
            if (
                not isinstance(self.sfreq, Real)
                or isinstance(self.sfreq, bool)
                or not np.isfinite(self.sfreq)
                or self.sfreq <= 0
            ):
                raise ValueError(f"sfreq must be a positive number in Hz, got {self.sfreq!r}.")
            sfreq = float(self.sfreq)
            if trials.sfreq is not None and not np.isclose(sfreq, trials.sfreq):
                raise ValueError(
                    f"BandPassFilter was given sfreq={sfreq:g} Hz but the Epochs have "
                    f"info['sfreq']={trials.sfreq:g} Hz; pass sfreq=None or the Epochs' value."
                )
            return sfreq
        if trials.sfreq is None:
            raise ValueError(
                "BandPassFilter needs the sampling frequency: pass sfreq=... (Hz), e.g. "
                "BandPassFilter(sfreq=250) or make_preprocessing(sfreq=250), or give "
                "mne.Epochs, whose info['sfreq'] is used."
            )
        return trials.sfreq

    def fit(self, X, y=None):
        """Design the filter for the sampling frequency; returns self."""
        trials = self._validate(X, fitted=False)
        sfreq = self._resolve_sfreq(trials)
        nyq = sfreq / 2.0
        if not isinstance(self.order, Integral) or isinstance(self.order, bool) or self.order < 1:
            raise ValueError(f"order must be a positive integer, got {self.order!r}.")
        for name, f in (("l_freq", self.l_freq), ("h_freq", self.h_freq)):
            if f is not None and (not isinstance(f, Real) or not np.isfinite(f) or f <= 0):
                raise ValueError(f"{name} must be a positive frequency in Hz or None, got {f!r}.")
        if self.h_freq is not None and self.h_freq >= nyq:
            raise ValueError(
                f"h_freq={self.h_freq:g} Hz must be below the Nyquist frequency "
                f"{nyq:g} Hz (sfreq={sfreq:g} Hz); lower h_freq or pass h_freq=None "
                "for a high-pass filter."
            )
        if self.l_freq is not None and self.l_freq >= nyq:
            raise ValueError(
                f"l_freq={self.l_freq:g} Hz must be below the Nyquist frequency {nyq:g} Hz."
            )
        if self.l_freq is not None and self.h_freq is not None:
            if self.l_freq >= self.h_freq:
                raise ValueError(
                    f"l_freq ({self.l_freq:g} Hz) must be below h_freq ({self.h_freq:g} Hz)."
                )
            sos = butter(self.order, [self.l_freq, self.h_freq], "bandpass", fs=sfreq, output="sos")
        elif self.l_freq is not None:
            sos = butter(self.order, self.l_freq, "highpass", fs=sfreq, output="sos")
        elif self.h_freq is not None:
            sos = butter(self.order, self.h_freq, "lowpass", fs=sfreq, output="sos")
        else:
            sos = np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])  # all-pass: nothing to filter
        self.sfreq_ = sfreq
        self.sos_ = sos
        # sosfiltfilt's own default padding length.
        n_zeros = min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
        self.padlen_ = 3 * (2 * len(sos) + 1 - n_zeros)
        self.n_chans_ = trials.n_chans
        return self

    def transform(self, X):
        """Return the band-passed trials as float64 arrays."""
        trials = self._validate(X, fitted=True)
        if trials.sfreq is not None and not np.isclose(trials.sfreq, self.sfreq_):
            raise ValueError(
                f"BandPassFilter was fitted for {self.sfreq_:g} Hz but the Epochs have "
                f"info['sfreq']={trials.sfreq:g} Hz."
            )
        lengths = [t.shape[-1] for t in trials.data] if trials.ragged else [trials.data.shape[-1]]
        if min(lengths) < 2:
            raise ValueError(
                "BandPassFilter cannot filter trials of a single sample; trials need at least "
                f"2 samples (ideally well over {self.padlen_})."
            )
        if min(lengths) <= self.padlen_:
            warnings.warn(
                f"Trials of {min(lengths)} samples are too short for the default padding of "
                f"{self.padlen_} samples; the padding is shortened to n_times - 1. Expect edge "
                "transients: filter longer trials, then cut windows.",
                ShortTrialWarning,
                stacklevel=2,
            )

        def filt(x):
            padlen = min(self.padlen_, x.shape[-1] - 1)
            return sosfiltfilt(self.sos_, x, axis=-1, padlen=padlen)

        return trials.wrap(trials.map(filt))


# --------------------------------------------------------------------------------------
# 4. Smoothing


class Smoother(_TrialTransformer):
    """Light zero-phase moving-average smoothing along time (SPEC §3, step 4).

    A centred boxcar of ``kernel_size`` samples
    (:func:`scipy.ndimage.uniform_filter1d`); the kernel is symmetric, so the
    phase is zero. At the edges the first / last sample is repeated
    (``mode="nearest"``), so the trial keeps its length and its edge level.

    Parameters
    ----------
    kernel_size : int, default=3
        Odd number of samples averaged; 1 leaves the data unchanged. (An even
        size has no centre sample and would shift the signal by half a sample.)

    Attributes
    ----------
    n_chans_ : int
        Number of channels seen in ``fit``.
    """

    def __init__(self, kernel_size: int = 3):
        self.kernel_size = kernel_size

    def fit(self, X, y=None):
        """Check the parameters and ``X``; returns self (nothing is learned)."""
        k = self.kernel_size
        if not isinstance(k, Integral) or isinstance(k, bool) or k < 1 or k % 2 == 0:
            raise ValueError(f"kernel_size must be a positive odd integer, got {k!r}.")
        trials = self._validate(X, fitted=False)
        self.n_chans_ = trials.n_chans
        return self

    def transform(self, X):
        """Return the smoothed trials (float64 arrays of the same shapes)."""
        trials = self._validate(X, fitted=True)
        k = int(self.kernel_size)
        if k == 1:
            data = trials.map(np.array)
        else:
            data = trials.map(lambda x: uniform_filter1d(x, size=k, axis=-1, mode="nearest"))
        return trials.wrap(data)


# --------------------------------------------------------------------------------------
# 5. Per-channel standardisation


class ChannelStandardizer(_TrialTransformer):
    """Standardise each channel with statistics of the training trials.

    ``fit`` computes each channel's mean and standard deviation over all trials
    and samples (ragged trials weigh by their length); ``transform`` applies
    ``(x - mean_) / scale_`` unchanged, so validation and test data never feed
    the statistics (SPEC §2).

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

    def fit(self, X, y=None):
        """Compute per-channel mean and standard deviation; returns self."""
        if not isinstance(self.eps, Real) or not np.isfinite(self.eps) or self.eps < 0:
            raise ValueError(f"eps must be a non-negative number, got {self.eps!r}.")
        trials = self._validate(X, fitted=False)
        values = trials.data if trials.ragged else [trials.data]
        # Two passes (mean, then squared deviations) for numerical accuracy.
        n = sum(v.shape[-1] * (v.shape[0] if v.ndim == 3 else 1) for v in values)
        axes = lambda v: (0, 2) if v.ndim == 3 else 1  # noqa: E731
        mean = sum(v.sum(axis=axes(v)) for v in values) / n
        var = sum(((v - mean[:, None]) ** 2).sum(axis=axes(v)) for v in values) / n
        self.mean_ = mean
        self.scale_ = np.maximum(np.sqrt(var), float(self.eps))
        self.n_chans_ = trials.n_chans
        self.n_samples_seen_ = int(n)
        return self

    def transform(self, X):
        """Return ``(X - mean_) / scale_`` per channel."""
        trials = self._validate(X, fitted=True)
        mean, scale = self.mean_[:, None], self.scale_[:, None]
        return trials.wrap(trials.map(lambda x: (x - mean) / scale))


# --------------------------------------------------------------------------------------
# 6. The study's pipeline


def make_preprocessing(
    sfreq: float | None = None,
    *,
    l_freq: float | None = 0.5,
    h_freq: float | None = 45.0,
    order: int = 4,
    clip_z: float | None = 5.0,
    smoothing: int | None = 3,
    standardize: bool = True,
) -> Pipeline:
    """The study's fixed preprocessing (SPEC §3) as a scikit-learn Pipeline.

    Steps: ``"repair"`` (:class:`NonFiniteRepair`), ``"clip"``
    (:class:`RobustClipper`), ``"bandpass"`` (:class:`BandPassFilter`),
    ``"smooth"`` (:class:`Smoother`) and ``"standardize"``
    (:class:`ChannelStandardizer`, fitted on the training data only). A step
    switched off is an identity ``FunctionTransformer`` (not the string
    ``"passthrough"``, which MOABB 1.7's evaluations cannot handle), so the
    step names never change.

    Parameters
    ----------
    sfreq : float or None, default=None
        Sampling frequency in Hz. May be None only if the pipeline is given
        :class:`mne.Epochs`: the repair and clip steps hand Epochs on as
        Epochs (``keep_epochs=True``) and the band-pass reads
        ``info["sfreq"]``; from the band-pass on, the data are arrays. With
        arrays or lists, ``sfreq=None`` makes ``fit`` raise a ValueError that
        asks for ``sfreq``.
    l_freq, h_freq : float or None, default=0.5, 45.0
        Pass band in Hz (see :class:`BandPassFilter`).
    order : int, default=4
        Butterworth order (see :class:`BandPassFilter`).
    clip_z : float or None, default=5.0
        Robust z-score of :class:`RobustClipper`; None skips clipping.
    smoothing : int or None, default=3
        Kernel size of :class:`Smoother`; None or 1 means no smoothing.
    standardize : bool, default=True
        Whether to end with :class:`ChannelStandardizer`.

    Returns
    -------
    sklearn.pipeline.Pipeline
        Unfitted; it clones and pickles. Output: a 3-D float64 array (a list
        of 2-D arrays for ragged input).

    Examples
    --------
    >>> import numpy as np
    >>> X = np.random.default_rng(0).standard_normal((4, 3, 500))
    >>> pipe = make_preprocessing(250.0)
    >>> [name for name, _ in pipe.steps]
    ['repair', 'clip', 'bandpass', 'smooth', 'standardize']
    >>> pipe.fit_transform(X).shape
    (4, 3, 500)
    """
    return Pipeline(
        [
            ("repair", NonFiniteRepair(keep_epochs=True)),
            ("clip", _identity() if clip_z is None else RobustClipper(clip_z, keep_epochs=True)),
            ("bandpass", BandPassFilter(sfreq, l_freq=l_freq, h_freq=h_freq, order=order)),
            ("smooth", _identity() if smoothing in (None, 1) else Smoother(smoothing)),
            ("standardize", ChannelStandardizer() if standardize else _identity()),
        ]
    )


def _identity():
    """A do-nothing step that accepts 3-D arrays, lists and Epochs."""
    from sklearn.preprocessing import FunctionTransformer

    return FunctionTransformer(None, validate=False)

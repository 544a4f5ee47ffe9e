"""Steps 3 and 4 of the study's preprocessing (method §3): band-pass and smoothing.

Both are zero-phase filters along time. The band-pass is the step that consumes
:class:`mne.Epochs` (it reads their sampling frequency); its output and
everything after it are arrays.
"""

from __future__ import annotations

import warnings
from numbers import Integral, Real

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.signal import butter, sosfiltfilt

from ._trials import _Trials, _TrialTransformer

__all__ = ["BandPassFilter", "ShortTrialWarning", "Smoother"]


class ShortTrialWarning(UserWarning):
    """Warning issued when trials are too short for the band-pass's default padding."""


# --------------------------------------------------------------------------------------
# 3. Band-pass


class BandPassFilter(_TrialTransformer):
    """Zero-phase Butterworth band-pass along time (method §3, step 3).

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
    and the gain at ``l_freq`` and ``h_freq`` is -6 dB instead of -3 dB. Method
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

    def fit(self, X, y=None) -> BandPassFilter:
        """Design the filter for the sampling frequency.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite trials (Epochs give their sampling frequency).
        y : None
            Ignored.

        Returns
        -------
        self : BandPassFilter
        """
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
        """Band-pass ``X`` along time.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite trials with the channels seen in ``fit``.

        Returns
        -------
        X_filtered : ndarray or list of ndarrays
            Float64 trials of the same shapes (Epochs give a 3-D array).
        """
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
    """Light zero-phase moving-average smoothing along time (method §3, step 4).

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

    def fit(self, X, y=None) -> Smoother:
        """Check the parameters and ``X`` (nothing is learned).

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite trials.
        y : None
            Ignored.

        Returns
        -------
        self : Smoother
        """
        k = self.kernel_size
        if not isinstance(k, Integral) or isinstance(k, bool) or k < 1 or k % 2 == 0:
            raise ValueError(f"kernel_size must be a positive odd integer, got {k!r}.")
        trials = self._validate(X, fitted=False)
        self.n_chans_ = trials.n_chans
        return self

    def transform(self, X):
        """Smooth ``X`` along time.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Finite trials with the channels seen in ``fit``.

        Returns
        -------
        X_smoothed : ndarray or list of ndarrays
            New float64 trials of the same shapes (Epochs give a 3-D array).
        """
        trials = self._validate(X, fitted=True)
        k = int(self.kernel_size)
        if k == 1:
            data = trials.map(np.array)
        else:
            data = trials.map(lambda x: uniform_filter1d(x, size=k, axis=-1, mode="nearest"))
        return trials.wrap(data)

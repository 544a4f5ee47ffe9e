"""Train as deployed: the online decoder's causal chain as a scikit-learn step.

A model fitted behind :func:`~skeegvid.preprocessing.make_preprocessing`'s
zero-phase filters sees other signals online, where
:class:`~skeegvid.online.CausalPreprocessor` runs causal ones (the online
benchmark lost 8-13 points of accuracy to it). ``make_preprocessing(sfreq,
causal=True)`` puts :class:`CausalBandPass` in the pipeline instead: each
trial goes through exactly the chain the decoder runs (hold-last repair,
clipping on the previous block, ``sosfilt`` from a steady state at the first
sample, trailing boxcar), from a fresh state, as at the start of a
recording. :meth:`CausalPreprocessor.from_pipeline` reads its parameters back.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..preprocessing.filtering import BandPassFilter
from .causal import CausalPreprocessor, _flatten
from .results import OnlineWarning

__all__ = ["CausalBandPass", "warn_if_zero_phase"]


class CausalBandPass(BandPassFilter):
    """Repair, clip, band-pass and smooth each trial causally, as online.

    Parameters
    ----------
    sfreq : float or None, default=None
        Sampling frequency in Hz (None: from :class:`mne.Epochs`).
    l_freq, h_freq : float or None, default=0.5, 45.0
        Pass band in Hz.
    order : int, default=4
        Butterworth order.
    clip_z : float or None, default=5.0
        Robust z-score of the clipping; None: none.
    smoothing : int or None, default=3
        Trailing boxcar size; None or 1: none.
    passes : {1, 2}, default=1
        Causal band-pass passes (see :class:`~skeegvid.online.CausalPreprocessor`).
    block_size : int or None, default=None
        Clipping block in samples; None: one second (``round(sfreq)``, the
        1-s window the decoder uses).

    Attributes
    ----------
    sos_ : ndarray of shape (n_sections, 6)
        The Butterworth sections.
    sfreq_ : float
    block_size_ : int
    n_chans_ : int
    """

    _allow_nonfinite = True  # the chain repairs, as online

    def __init__(
        self,
        sfreq: float | None = None,
        *,
        l_freq: float | None = 0.5,
        h_freq: float | None = 45.0,
        order: int = 4,
        clip_z: float | None = 5.0,
        smoothing: int | None = 3,
        passes: int = 1,
        block_size: int | None = None,
    ):
        super().__init__(sfreq, l_freq=l_freq, h_freq=h_freq, order=order)
        self.clip_z = clip_z
        self.smoothing = smoothing
        self.passes = passes
        self.block_size = block_size

    def fit(self, X, y=None) -> CausalBandPass:
        """Design the band-pass for the sampling frequency.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Training trials (only their sampling frequency and channels are used).
        y : None
            Ignored.

        Returns
        -------
        self : CausalBandPass
        """
        super().fit(X, y)
        self.block_size_ = (
            int(round(self.sfreq_)) if self.block_size is None else int(self.block_size)
        )
        self.chain().reset()  # checks the parameters now
        return self

    def chain(self) -> CausalPreprocessor:
        """The fitted chain, as :class:`~skeegvid.online.OnlineDecoder` runs it.

        Returns
        -------
        CausalPreprocessor
            Without standardisation (the pipeline's next step).
        """
        return CausalPreprocessor(
            self.n_chans_,
            sos=self.sos_,
            passes=self.passes,
            clip_z=self.clip_z,
            block_size=self.block_size_,
            smoothing=self.smoothing,
        )

    def transform(self, X):
        """Run the causal chain on each trial, from a fresh state.

        Parameters
        ----------
        X : ndarray of shape (n_trials, n_chans, n_times), list of 2-D arrays, or mne.Epochs
            Trials at the fitted sampling frequency, with the fitted channels.

        Returns
        -------
        X_filtered : ndarray or list of ndarrays
            Float64 trials of the same shapes.
        """
        trials = self._validate(X, fitted=True)
        chain = self.chain()

        def run(x):  # a 3-D block of trials, or one trial; each from a fresh state
            return np.stack([chain.transform(t) for t in x]) if x.ndim == 3 else chain.transform(x)

        return trials.wrap(trials.map(run))


def warn_if_zero_phase(steps, stacklevel: int = 3) -> bool:
    """Warn when a model was trained behind the zero-phase band-pass.

    Parameters
    ----------
    steps : Pipeline, list of (name, transformer) or None
        The fitted preprocessing before the model.
    stacklevel : int, default=3

    Returns
    -------
    bool
        Whether it warned.
    """
    zero_phase = [
        name
        for name, step in _flatten(steps)
        if isinstance(step, BandPassFilter) and not isinstance(step, CausalBandPass)
    ]
    if zero_phase:
        warnings.warn(
            f"The model was trained behind the zero-phase band-pass (step {zero_phase[0]!r}); "
            "online, the filters are causal, so it sees other signals than in training "
            "(the online benchmark lost 8-13 points of accuracy). Train as deployed: "
            "make_preprocessing(sfreq, causal=True).",
            OnlineWarning,
            stacklevel=stacklevel,
        )
    return bool(zero_phase)

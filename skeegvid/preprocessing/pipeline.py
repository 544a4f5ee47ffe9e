"""The study's fixed preprocessing (method §3) as one scikit-learn Pipeline."""

from __future__ import annotations

from sklearn.pipeline import Pipeline
from sklearn.preprocessing import FunctionTransformer

from ..validation import check_sfreq
from .cleaning import NonFiniteRepair, RobustClipper
from .filtering import BandPassFilter, Smoother
from .standardization import ChannelStandardizer

__all__ = ["make_preprocessing"]


def make_preprocessing(
    sfreq: float | None = None,
    *,
    l_freq: float | None = 0.5,
    h_freq: float | None = 45.0,
    order: int = 4,
    clip_z: float | None = 5.0,
    smoothing: int | None = 3,
    standardize: bool = True,
    causal: bool = False,
) -> Pipeline:
    """The study's fixed preprocessing (method §3) as a scikit-learn Pipeline.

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
    causal : bool, default=False
        Train as deployed online: the ``"bandpass"`` step is
        :class:`~skeegvid.online.training.CausalBandPass`, which repairs,
        clips, band-passes and smooths each trial causally, exactly as
        :class:`~skeegvid.online.OnlineDecoder` does (``"repair"``, ``"clip"``
        and ``"smooth"`` become identities, so the step names stay).

    Returns
    -------
    sklearn.pipeline.Pipeline
        Unfitted; it clones and pickles. Output: a 3-D float64 array (a list
        of 2-D arrays for ragged input).

    References
    ----------
    .. [1] Task-guided latent predictive pretraining for EEG decoding and assistive
       target selection (the EEG-VID study); restated on the method page of the
       documentation, method §3.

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
    check_sfreq(sfreq)  # raise now, not at fit
    if causal:
        from ..online.training import CausalBandPass

        step = CausalBandPass(
            sfreq, l_freq=l_freq, h_freq=h_freq, order=order, clip_z=clip_z, smoothing=smoothing
        )
        return Pipeline(
            [
                ("repair", _identity()),
                ("clip", _identity()),
                ("bandpass", step),
                ("smooth", _identity()),
                ("standardize", ChannelStandardizer() if standardize else _identity()),
            ]
        )
    return Pipeline(
        [
            ("repair", NonFiniteRepair(keep_epochs=True)),
            ("clip", _identity() if clip_z is None else RobustClipper(clip_z, keep_epochs=True)),
            ("bandpass", BandPassFilter(sfreq, l_freq=l_freq, h_freq=h_freq, order=order)),
            ("smooth", _identity() if smoothing in (None, 1) else Smoother(smoothing)),
            ("standardize", ChannelStandardizer() if standardize else _identity()),
        ]
    )


def _identity() -> FunctionTransformer:
    """A do-nothing step that accepts 3-D arrays, lists and Epochs."""
    return FunctionTransformer(None, validate=False)

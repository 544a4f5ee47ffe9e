"""The study's fixed preprocessing pipeline as scikit-learn transformers (method §3).

Each transformer does ONE step:

1. :class:`NonFiniteRepair` -- NaN / inf repaired by linear interpolation, counted;
2. :class:`RobustClipper` -- outliers clipped at a robust z-score;
3. :class:`BandPassFilter` -- 4th-order Butterworth band-pass 0.5-45 Hz, zero-phase;
4. :class:`Smoother` -- light centred moving-average smoothing;
5. :class:`ChannelStandardizer` -- per-channel mean / std fitted on training data only.

:func:`make_preprocessing` chains them into a :class:`sklearn.pipeline.Pipeline`.

Modules: ``cleaning`` (steps 1-2), ``filtering`` (steps 3-4), ``standardization``
(step 5), ``pipeline`` (:func:`make_preprocessing`) and ``_trials`` (the steps'
common base: input validation with :func:`skeegvid.validation.check_trials`, and
the output given back in the input's container).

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

from .cleaning import NonFiniteRepair, NonFiniteWarning, RobustClipper
from .filtering import BandPassFilter, ShortTrialWarning, Smoother
from .pipeline import make_preprocessing
from .standardization import ChannelStandardizer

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

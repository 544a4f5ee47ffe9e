"""The trials as every preprocessing step sees them, and the steps' common base.

:func:`skeegvid.validation.check_trials` validates the input (as float64, lists
kept as lists); :class:`_Trials` applies a step to it and gives the result back
in the container the trials came in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from ..validation import TrialInfo, check_trials


@dataclass
class _Trials:
    """Validated trials: a 3-D float64 array or a list of 2-D float64 arrays."""

    data: np.ndarray | list[np.ndarray]
    info: TrialInfo

    @property
    def n_chans(self) -> int:
        return self.info.n_chans

    @property
    def sfreq(self) -> float | None:
        """Sampling frequency of an :class:`mne.Epochs` input; None otherwise."""
        return self.info.sfreq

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
        kind = self.info.container
        if kind == "list":
            return list(data)
        if kind == "object":
            out = np.empty(len(data), dtype=object)
            out[:] = list(data)
            return out
        if kind == "epochs" and keep_epochs:
            import mne

            ep = self.info.epochs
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


class _TrialTransformer(TransformerMixin, BaseEstimator):
    """Base of the steps: 3-D tags, input validation and the fitted channel count."""

    _allow_nonfinite = False

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.three_d_array = True
        tags.input_tags.allow_nan = self._allow_nonfinite
        return tags

    def _validate(self, X, *, fitted: bool) -> _Trials:
        """Validate ``X`` as float64 trials (never in place, never reshaped)."""
        data, info = check_trials(
            X,
            dtype=np.float64,
            allow_nan=self._allow_nonfinite,
            allow_bool=False,
            min_times=1,
            keep_container=True,
            estimator=type(self).__name__,
        )
        trials = _Trials(data, info)
        if fitted:
            check_is_fitted(self, "n_chans_")
            if trials.n_chans != self.n_chans_:
                raise ValueError(
                    f"{type(self).__name__} was fitted on trials with {self.n_chans_} "
                    f"channels, but transform got {trials.n_chans} channels."
                )
        return trials

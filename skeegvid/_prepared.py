"""The trials of one fit, prepared once: what the classifier hands to Stage 1.

:class:`PreparedTrials` holds everything derived from the training data
before any network is trained: the windows (cut and scaled), the encoded
labels, the split into training and validation events, the fitted input
scaling, and the seed the networks are initialised from. An
``EEGVIDClassifier`` builds it once and gives the same object to Stage 1
(``TLPPretrainer._fit_prepared``) and to Stage 2, so the two stages cannot
disagree on the split or the scaling; a ``TLPPretrainer`` fitted on its own
builds its own.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
from sklearn.utils import check_random_state

from .scaling import InputScaling
from .validation import TrialInfo

__all__ = ["PreparedTrials", "resolve_seed"]


@dataclass(frozen=True)
class PreparedTrials:
    """Training trials validated, cut, labelled, split and scaled once.

    Attributes
    ----------
    bank : ndarray of shape (n_windows_total, n_chans, window_size)
        Every window of every trial, in trial order, after ``scaling``.
    counts : ndarray of shape (n_trials,)
        Windows per trial.
    y_enc : ndarray of shape (n_trials,)
        Encoded labels, ``-1`` for an unlabelled trial.
    classes : ndarray
        The labels ``y_enc`` indexes (empty without labels).
    train_events, val_events : ndarray of int
        The split of the trials (sorted, disjoint); unlabelled trials are
        always training trials.
    scaling : InputScaling
        Fitted on the labelled training trials' windows (all training trials
        when none is labelled); zeros and ones with ``scaling=None``.
    input_level : float
        :func:`~skeegvid.scaling.amplitude_level` of those windows after
        ``scaling``: what predict-time input is compared with.
    info : TrialInfo
        What input validation learnt (channels, sampling rate, lengths).
    seed : int, RandomState or None
        What the networks' initialisation and shuffling are seeded from.
    """

    bank: np.ndarray
    counts: np.ndarray
    y_enc: np.ndarray
    classes: np.ndarray
    train_events: np.ndarray
    val_events: np.ndarray
    scaling: InputScaling
    input_level: float
    info: TrialInfo
    seed: int | np.random.RandomState | None


def resolve_seed(random_state) -> int:
    """One integer seed for a whole fit: an integer as is, else one drawn now.

    ``None`` (numpy's global generator) and a ``RandomState`` give a fresh
    integer on every call, so a fit that seeds several steps (the split,
    Stage 1, Stage 2) from one resolved seed draws once, and every step
    sees the same randomness, as with an integer ``random_state``.

    Parameters
    ----------
    random_state : int, RandomState or None

    Returns
    -------
    int
    """
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool):
        return random_state
    return int(check_random_state(random_state).randint(np.iinfo(np.int32).max))

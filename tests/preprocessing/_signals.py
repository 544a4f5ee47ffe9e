"""Planted signals shared by the preprocessing tests."""

from __future__ import annotations

import numpy as np
import pytest

SFREQ = 250.0


def sine(freq: float, n_times: int = 1000, sfreq: float = SFREQ, amp: float = 1.0) -> np.ndarray:
    """A sine of ``freq`` Hz."""
    t = np.arange(n_times) / sfreq
    return amp * np.sin(2 * np.pi * freq * t)


def rms(x) -> float:
    """Root mean square of ``x``."""
    return float(np.sqrt(np.mean(np.square(x))))


def centre(x, margin: int = 250):
    """Steady state: leave out one second at each edge (filter transients)."""
    return x[..., margin:-margin]


def make_epochs(X, sfreq: float = SFREQ):
    """``X`` as an :class:`mne.EpochsArray` of EEG channels."""
    mne = pytest.importorskip("mne")
    info = mne.create_info([f"EEG{i}" for i in range(X.shape[1])], sfreq, ch_types="eeg")
    return mne.EpochsArray(X, info, verbose=False)

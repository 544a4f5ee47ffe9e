"""Small synthetic trials with a planted signal, shared by the learning tests."""

from __future__ import annotations

import numpy as np


def planted_trials(
    n_trials: int = 64,
    n_chans: int = 3,
    n_windows: int = 4,
    window: int = 64,
    n_classes: int = 2,
    strength: float = 1.0,
    seed: int = 0,
):
    """Trials whose class sets the frequency of an oscillation on channel 0.

    The signal is present in every window, so window-level decoding works.
    Returns X (n_trials, n_chans, n_windows * window) float32 and y.
    """
    rng = np.random.default_rng(seed)
    y = np.arange(n_trials) % n_classes
    rng.shuffle(y)
    n_times = n_windows * window
    t = np.arange(n_times) / window
    X = rng.standard_normal((n_trials, n_chans, n_times))
    freqs = 4.0 + 6.0 * np.arange(n_classes)
    phase = rng.uniform(0, 2 * np.pi, n_trials)
    X[:, 0] += strength * 2 * np.sin(2 * np.pi * freqs[y][:, None] * t[None] + phase[:, None])
    return X.astype(np.float32), y

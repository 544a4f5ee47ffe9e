"""Small fitted models and recordings shared by the online tests (64 Hz, 1-s windows)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _data import planted_trials

from skeegvid._runtime import TorchThreads

SFREQ = 64.0
WINDOW = 64


def _fit(module: str, pretrain: bool = False, causal: bool = True):
    from skeegvid import EEGVIDClassifier, make_pipeline, make_preprocessing

    X, y = planted_trials(24, 3, 2, WINDOW, seed=1)
    X = X.astype(np.float64) * 20.0  # µV-like amplitudes
    kwargs = dict(module_kwargs=dict(emb_dim=16, n_layers=1, pool=8)) if module == "eegvid" else {}
    clf = EEGVIDClassifier(
        module,
        sfreq=SFREQ,
        max_epochs=1,
        verbose=0,
        random_state=0,
        pretrain=pretrain,
        latent_dim=16,
        **kwargs,
    )
    # causal=True: trained as deployed, so OnlineDecoder gives no zero-phase warning
    pipe = make_pipeline(make_preprocessing(SFREQ, h_freq=25.0, causal=causal), clf)
    # TorchThreads restores the count: a global change here made later tests
    # compare fits run at different thread counts.
    with warnings.catch_warnings(), TorchThreads(1):
        warnings.simplefilter("ignore")
        pipe.fit(X, y)
    return pipe, X, y


@pytest.fixture(scope="session")
def eegvid():
    """A fitted Pipeline (causal preprocessing + EEG-VID), its trials and labels."""
    return _fit("eegvid")


@pytest.fixture(scope="session")
def eegnet():
    """A fitted Pipeline (causal preprocessing + EEGNet under its own head)."""
    return _fit("EEGNetv4")


@pytest.fixture(scope="session")
def eegnet_zero_phase():
    """EEGNet trained behind the zero-phase pipeline: for the tests about that case."""
    return _fit("EEGNetv4", causal=False)


def continuous(n_seconds: float, seed: int = 0, n_chans: int = 3) -> np.ndarray:
    """A continuous 'recording': noise, a 7 Hz rhythm and a DC offset, µV-like."""
    rng = np.random.default_rng(seed)
    n = int(n_seconds * SFREQ)
    t = np.arange(n) / SFREQ
    x = 10 * rng.standard_normal((n_chans, n)) + 15 * np.sin(2 * np.pi * 7 * t)
    return x + 50.0


def lsl_or_skip():
    """Skip when liblsl cannot run here (mne-lsl missing or its library unusable)."""
    try:
        from mne_lsl.lsl import library_version

        library_version()
    except Exception as err:  # pragma: no cover - depends on the machine
        pytest.skip(f"liblsl cannot run on this machine: {type(err).__name__}: {err}")

"""Datasets: the VIG-48 simulator, offline MOABB datasets and file readers.

``simulate_vig48`` needs only numpy/scipy/pandas; the MOABB datasets and the
Muse reader import MOABB/MNE on first use.
"""

from __future__ import annotations

from importlib import import_module

from .._runtime import known_warnings_hidden
from .simulated import VIG48_CHANNELS, simulate_vig48

__all__ = [
    "BCIIV2B_CHANNELS",
    "BCIIV2B_SESSIONS",
    "BCIIV2bLocal",
    "MUSE_CHANNELS",
    "SimulatedVIG48Dataset",
    "TrialsFile",
    "VIG48_CHANNELS",
    "bciciv2b_file",
    "cell_event_names",
    "load_bciciv2b",
    "load_trials",
    "make_moabb_paradigm",
    "muse_epochs",
    "read_muse_csv",
    "save_trials",
    "simulate_vig48",
]

# Public name -> submodule, imported lazily (MOABB and MNE are slow to import).
_LAZY = {
    "BCIIV2B_CHANNELS": "bciciv2b",
    "BCIIV2B_SESSIONS": "bciciv2b",
    "BCIIV2bLocal": "bciciv2b",
    "bciciv2b_file": "bciciv2b",
    "load_bciciv2b": "bciciv2b",
    "SimulatedVIG48Dataset": "moabb_sim",
    "cell_event_names": "moabb_sim",
    "make_moabb_paradigm": "moabb_sim",
    "MUSE_CHANNELS": "muse",
    "muse_epochs": "muse",
    "read_muse_csv": "muse",
    "TrialsFile": "trialfile",
    "load_trials": "trialfile",
    "save_trials": "trialfile",
}


def __getattr__(name: str):
    if name in _LAZY:
        with known_warnings_hidden():  # MOABB, MNE and wfdb warn while importing
            return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))

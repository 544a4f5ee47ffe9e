"""Muse headband CSV recordings (muse-lsl / eeg-notebooks format).

Columns: ``timestamps, TP9, AF7, AF8, TP10, Right AUX`` and a marker column
(``Marker`` or ``Marker0``; 0 = no event, a non-zero value marks a stimulus
onset at that sample). EEG is in µV. The LSL timestamps jitter (steps
backwards of up to 40 ms), so samples are taken as uniform at 256 Hz and
event onsets come from the sample index.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from ..validation import check_sfreq

__all__ = ["MUSE_CHANNELS", "MUSE_SFREQ", "muse_epochs", "read_muse_csv"]

#: EEG columns of a Muse CSV, in file order.
MUSE_CHANNELS = ("TP9", "AF7", "AF8", "TP10")
MUSE_SFREQ = 256.0


def _marker_name(value: float, mapping: Mapping | None) -> str:
    key = int(value) if float(value).is_integer() else float(value)
    if mapping is not None and key in mapping:
        return str(mapping[key])
    return str(key)


def read_muse_csv(
    path: str | os.PathLike,
    mapping: Mapping | None = None,
    channels: Sequence[str] | None = None,
    sfreq: float = MUSE_SFREQ,
):
    """Read a Muse CSV file into an :class:`mne.io.RawArray`.

    Parameters
    ----------
    path : path-like
        The CSV file.
    mapping : dict, optional
        Marker value -> annotation description, e.g. ``{1: "left", 2: "right"}``.
        Values not in it (or all, when None) are described by the value itself
        (``"1"``, ``"2"``).
    channels : sequence of str, optional
        EEG channels to keep, in this order (default: TP9, AF7, AF8, TP10, the
        file order). Pass ``("AF7", "AF8", "TP9", "TP10")`` for the order of
        :func:`~skeegvid.datasets.simulate_vig48`. ``Right AUX`` is always dropped.
    sfreq : float, default=256.0
        Sampling rate assumed uniform.

    Returns
    -------
    raw : mne.io.RawArray
        EEG in V, with one zero-duration annotation per non-zero marker, at
        ``sample_index / sfreq`` seconds.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If an EEG channel is missing, a value is not numeric, or there is
        more than one marker column.
    """
    import mne
    import pandas as pd

    check_sfreq(sfreq, allow_none=False)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"Muse CSV file not found: {path}")
    channels = list(MUSE_CHANNELS if channels is None else channels)
    df = pd.read_csv(path)
    missing = [c for c in channels if c not in df.columns]
    if missing:
        raise ValueError(
            f"{path}: EEG column(s) {missing} missing; the file has {list(df.columns)}."
        )
    markers = [c for c in df.columns if str(c).startswith("Marker")]
    if len(markers) > 1:
        raise ValueError(f"{path}: several marker columns {markers}; expected at most one.")
    try:
        data = df[channels].to_numpy(dtype=np.float64).T * 1e-6  # µV -> V
    except ValueError as err:
        raise ValueError(f"{path}: non-numeric EEG values ({err}).") from err
    # Non-finite samples are kept: skeegvid's preprocessing repairs and counts them (method §3).
    info = mne.create_info(channels, float(sfreq), "eeg")
    raw = mne.io.RawArray(data, info, verbose=False)
    if markers:
        values = pd.to_numeric(df[markers[0]], errors="coerce").fillna(0).to_numpy()
        idx = np.flatnonzero(values != 0)
        raw.set_annotations(
            mne.Annotations(
                onset=idx / float(sfreq),
                duration=np.zeros(len(idx)),
                description=[_marker_name(values[i], mapping) for i in idx],
            )
        )
    return raw


def muse_epochs(
    raw,
    tmin: float = 0.0,
    tmax: float = 1.0 - 1.0 / MUSE_SFREQ,
    event_id: Mapping[str, int] | None = None,
    baseline=None,
    **kwargs,
):
    """Epochs around the markers of a :func:`read_muse_csv` recording.

    A thin wrapper over :func:`mne.events_from_annotations` and
    :class:`mne.Epochs`; the default window ``[0, 1 - 1/256]`` s is exactly
    one 1-s window of 256 samples (MNE epochs include their last sample).

    Parameters
    ----------
    raw : mne.io.Raw
        With marker annotations.
    tmin, tmax : float
        Epoch start and end in seconds relative to each marker.
    event_id : dict, optional
        Description -> integer code to keep (default: every description,
        numbered in sorted order).
    baseline : None or tuple, default=None
        Passed to :class:`mne.Epochs` (default: no baseline correction).
    **kwargs
        Passed to :class:`mne.Epochs` (e.g. ``reject``, ``preload``).

    Returns
    -------
    epochs : mne.Epochs
        Preloaded unless ``preload=False`` is passed. ``epochs.get_data()``
        is ``(n_epochs, n_chans, n_times)`` in V; ``epochs.events[:, 2]``
        holds the codes of ``epochs.event_id``.
    """
    import mne

    if event_id is None:
        event_id = {d: i + 1 for i, d in enumerate(sorted(set(raw.annotations.description)))}
    if not event_id:
        raise ValueError("The recording has no marker annotations to epoch around.")
    events, event_id = mne.events_from_annotations(raw, event_id=dict(event_id), verbose=False)
    kwargs.setdefault("preload", True)
    kwargs.setdefault("verbose", False)
    return mne.Epochs(
        raw, events, event_id=event_id, tmin=tmin, tmax=tmax, baseline=baseline, **kwargs
    )

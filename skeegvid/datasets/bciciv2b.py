"""BCI Competition IV 2b (BNCI2014_004) from the local per-session export.

The export (``<data>/bciciv2b``, see its PROVENANCE.md) holds one MATLAB
file per subject and session, ``B0{subject}0{session}{T|E}.mat``, with
``data`` (1000 samples x 3 channels x 120 trials, µV, 4 s from cue onset at
250 Hz, band-passed 4–40 Hz) and ``label`` (1 = left hand, 2 = right hand).
Sessions keep their competition codes (``"01T"`` ... ``"05E"``) so that the
pooled cross-session protocol (method §9: 01T, 02T, 03T -> 04E, 05E) can
select them by name.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
from moabb.datasets.base import BaseDataset

from ..config import data_dir

__all__ = [
    "BCIIV2B_CHANNELS",
    "BCIIV2B_SESSIONS",
    "BCIIV2B_SFREQ",
    "BCIIV2bLocal",
    "bciciv2b_file",
    "load_bciciv2b",
]

BCIIV2B_CHANNELS = ("C3", "Cz", "C4")
BCIIV2B_SESSIONS = ("01T", "02T", "03T", "04E", "05E")
BCIIV2B_SFREQ = 250.0
_SUBJECTS = tuple(range(1, 10))
_LABELS = {1: "left_hand", 2: "right_hand"}
_N_TIMES = 1000


def _check_selection(subjects, sessions) -> tuple[list[int], list[str]]:
    subjects = list(_SUBJECTS) if subjects is None else [int(s) for s in np.atleast_1d(subjects)]
    bad = [s for s in subjects if s not in _SUBJECTS]
    if bad:
        raise ValueError(f"BCI IV-2b subjects are 1..9, got {bad}.")
    if sessions is None:
        sessions = list(BCIIV2B_SESSIONS)
    else:
        sessions = [str(s) for s in np.atleast_1d(sessions)]
    bad = [s for s in sessions if s not in BCIIV2B_SESSIONS]
    if bad:
        raise ValueError(f"BCI IV-2b sessions are {list(BCIIV2B_SESSIONS)}, got {bad}.")
    return subjects, sessions


def bciciv2b_file(subject: int, session: str, path: str | os.PathLike | None = None) -> Path:
    """Path of one session file, e.g. ``B0104E.mat`` for subject 1, session ``"04E"``.

    Parameters
    ----------
    subject : int
        1 to 9.
    session : str
        One of ``"01T", "02T", "03T", "04E", "05E"``.
    path : path-like, optional
        The ``bciciv2b`` folder or the data folder that holds it (default:
        :func:`skeegvid.config.data_dir`).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If the folder or the file is missing, naming where it looked.
    """
    (subject,), (session,) = _check_selection([subject], [session])
    folder = _folder(path)
    file = folder / f"B0{subject}{session}.mat"
    if not file.is_file():
        raise FileNotFoundError(
            f"BCI IV-2b file {file.name} (subject {subject}, session {session}) not found in "
            f"{folder}."
        )
    return file


def _folder(path) -> Path:
    """The export folder: ``path`` itself if it holds the files, else ``<path>/bciciv2b``."""
    if path is not None and Path(path).is_dir() and any(Path(path).glob("B0*.mat")):
        return Path(path)
    return data_dir(path, subfolder="bciciv2b")


def _read_session(file: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read one session: X (120, 3, 1000) in µV as stored, labels in {1, 2}."""
    from scipy.io import loadmat

    try:
        mat = loadmat(file, variable_names=["data", "label"])
    except Exception as err:  # scipy raises several types on a broken file
        raise ValueError(f"Could not read {file} as a MATLAB file: {err}") from err
    if "data" not in mat or "label" not in mat:
        raise ValueError(f"{file} lacks the 'data' and/or 'label' variables of the 2b export.")
    data, label = np.asarray(mat["data"]), np.asarray(mat["label"]).ravel()
    if data.ndim != 3 or data.shape[:2] != (_N_TIMES, len(BCIIV2B_CHANNELS)):
        raise ValueError(
            f"{file}: 'data' should be (1000 samples, 3 channels, n_trials), got {data.shape}."
        )
    if label.shape[0] != data.shape[2] or not np.isin(label, list(_LABELS)).all():
        raise ValueError(
            f"{file}: 'label' should hold one value in {{1, 2}} per trial "
            f"({data.shape[2]} trials), got shape {label.shape} with values {np.unique(label)}."
        )
    return np.ascontiguousarray(data.transpose(2, 1, 0), dtype=np.float64), label.astype(int)


def load_bciciv2b(
    subjects=None, sessions=None, path: str | os.PathLike | None = None
) -> tuple[np.ndarray, np.ndarray, pd.DataFrame]:
    """Load trials of the local BCI IV-2b export as arrays.

    Parameters
    ----------
    subjects : int or list of int, optional
        Subjects 1..9 (default: all).
    sessions : str or list of str, optional
        Any of ``"01T", "02T", "03T", "04E", "05E"`` (default: all).
    path : path-like, optional
        The ``bciciv2b`` folder or the data folder that holds it; default
        :func:`skeegvid.config.data_dir` (``SKEEGVID_DATA`` or ``../shared/data``).

    Returns
    -------
    X : ndarray of shape (n_trials, 3, 1000)
        float64, in V (the export stores µV), channels C3, Cz, C4, 250 Hz.
    y : ndarray of str
        ``"left_hand"`` or ``"right_hand"`` (MOABB's event names).
    metadata : DataFrame
        Columns ``subject`` (int), ``session`` (str), ``run`` (str, always
        ``"0"``: the export keeps no run boundaries) and ``trial`` (position
        in the file, 0..119; the export's trials are shuffled).

    Raises
    ------
    FileNotFoundError
        If the folder or a file is missing.
    ValueError
        If a file is not a readable 2b export file.
    """
    subjects, sessions = _check_selection(subjects, sessions)
    Xs, ys, metas = [], [], []
    for subject in subjects:
        for session in sessions:
            X, label = _read_session(bciciv2b_file(subject, session, path))
            Xs.append(X * 1e-6)
            ys.append(np.array([_LABELS[v] for v in label]))
            metas.append(
                pd.DataFrame(
                    {
                        "subject": subject,
                        "session": session,
                        "run": "0",
                        "trial": np.arange(len(label)),
                    }
                )
            )
    return np.concatenate(Xs), np.concatenate(ys), pd.concat(metas, ignore_index=True)


class BCIIV2bLocal(BaseDataset):
    """The local BCI IV-2b export as an offline MOABB dataset.

    Each session becomes one :class:`mne.io.RawArray` (C3, Cz, C4 in V plus a
    ``STI`` stim channel): its 120 epochs are laid end to end, in file order,
    with ``gap`` seconds of zeros before each of them, and the stim channel holds the class code
    (1 = left_hand, 2 = right_hand) at each epoch's first sample. The gap
    keeps a filter's ringing and the next trial out of each epoch.

    Sessions are named by their competition codes ``"01T"`` ... ``"05E"``,
    which MOABB accepts unchanged (index ``01``..``05`` plus a description);
    each has one run ``"0"``. MOABB's ``sessions=`` filters match the full
    name or the index (``"01T"`` or ``"01"``).

    The interval is ``[0, 3.996]`` s (1000 samples at 250 Hz: MNE epochs
    include their last sample), so :class:`moabb.paradigms.MotorImagery`
    ``(fmin=None, fmax=None)`` returns exactly the exported trials (times
    ``unit_factor`` = 1e6, i.e. in µV, as MOABB 1.7 does for every dataset).
    :class:`~moabb.paradigms.LeftRightImagery` (8–32 Hz) also works: the
    export is already band-passed 4–40 Hz.

    Parameters
    ----------
    path : path-like, optional
        As in :func:`load_bciciv2b`.
    gap : float, default=1.0
        Seconds of zeros between consecutive epochs.
    """

    def __init__(self, path: str | os.PathLike | None = None, gap: float = 1.0):
        if gap < 0:
            raise ValueError(f"gap must be non-negative seconds, got {gap}.")
        self.path = path
        self.gap = float(gap)
        super().__init__(
            subjects=list(_SUBJECTS),
            sessions_per_subject=len(BCIIV2B_SESSIONS),
            events={"left_hand": 1, "right_hand": 2},
            code="BCIIV2b-Local",
            interval=[0.0, (_N_TIMES - 1) / BCIIV2B_SFREQ],
            paradigm="imagery",
            doi="10.1109/TNSRE.2007.906956",
        )

    def _get_single_subject_data(self, subject):
        import mne

        info = mne.create_info([*BCIIV2B_CHANNELS, "STI"], BCIIV2B_SFREQ, ["eeg"] * 3 + ["stim"])
        n_gap = int(round(self.gap * BCIIV2B_SFREQ))
        sessions = {}
        for session in BCIIV2B_SESSIONS:
            X, label = _read_session(bciciv2b_file(subject, session, self.path))
            n_trials, n_chans, n_times = X.shape
            step = n_times + n_gap
            # A leading gap too: mne.find_events ignores an event at sample 0.
            lead = max(n_gap, 1)
            data = np.zeros((n_chans + 1, lead + n_trials * step))
            for i in range(n_trials):
                start = lead + i * step
                data[:n_chans, start : start + n_times] = X[i] * 1e-6
                data[n_chans, start] = label[i]
            raw = mne.io.RawArray(data, info.copy(), verbose=False)
            sessions[session] = {"0": raw}
        return sessions

    def data_path(self, subject, path=None, force_update=False, update_path=None, verbose=None):
        """Local files of ``subject`` (nothing is downloaded).

        Parameters
        ----------
        subject : int
            The subject.
        path, force_update, update_path, verbose
            MOABB's arguments; nothing is downloaded.

        Returns
        -------
        list of pathlib.Path
            The subject's five session files.
        """
        return [bciciv2b_file(subject, s, path or self.path) for s in BCIIV2B_SESSIONS]

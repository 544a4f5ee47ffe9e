"""The VIG-48 simulator as an offline MOABB dataset."""

from __future__ import annotations

import numpy as np
from moabb.datasets.base import BaseDataset

from .simulated import VIG48_CHANNELS, _check_grid, simulate_vig48

__all__ = ["SimulatedVIG48Dataset", "cell_event_names", "make_moabb_paradigm"]


def cell_event_names(grid_shape: tuple[int, int]) -> list[str]:
    """Event names of the cells of a grid: ``"cell_00"``, ``"cell_01"``, ...

    Cell ``i`` (row ``i // M``, column ``i % M``) is named ``cell_{i}`` with
    at least two digits, so names sort in cell order.

    Parameters
    ----------
    grid_shape : (int, int)
        ``(N, M)``.

    Returns
    -------
    list of str
        ``N * M`` names, in cell order.
    """
    n_rows, n_cols = _check_grid(grid_shape)
    n_cells = n_rows * n_cols
    width = max(2, len(str(n_cells - 1)))
    return [f"cell_{i:0{width}d}" for i in range(n_cells)]


class SimulatedVIG48Dataset(BaseDataset):
    """Simulated VIG-48 recordings (:func:`simulate_vig48`) served by MOABB.

    Each subject is an independent simulation; each recording day is a MOABB
    session (named ``"0"``, ``"1"``, ...) with one run ``"0"``, a continuous
    :class:`mne.io.RawArray` (AF7, AF8, TP9, TP10 in V plus a ``STI`` stim
    channel that holds ``cell + 1`` at each cue onset). Nothing is
    downloaded.

    Every cue lasts ``trial_duration`` seconds, and the dataset interval is
    ``[0, trial_duration - 1 / sfreq]`` so that MOABB epochs hold exactly
    ``trial_duration * sfreq`` samples (MNE epochs include their last
    sample), i.e. whole 1-s windows.

    Parameters
    ----------
    n_subjects : int, default=2
        Number of simulated subjects (numbered from 1).
    n_days : int, default=2
        Sessions per subject.
    n_trials_per_day : int, default=96
        Cues per session.
    grid_shape : (int, int), default=(6, 8)
        Grid of cells; events are named ``cell_00`` ... (see :func:`cell_event_names`).
    signal_strength : float, default=1.0
        Strength of the planted gaze signal.
    trial_duration : float, default=4.0
        Cue length in seconds.
    random_state : int or None, default=0
        Seed; subject ``s`` is simulated with the seed sequence ``(random_state, s)``.

    Notes
    -----
    MOABB's :meth:`~moabb.paradigms.base.BaseParadigm.get_data` multiplies the
    epochs by ``unit_factor`` (1e6, MOABB's default): its arrays are in µV,
    like those of MOABB's own datasets in moabb 1.7.
    """

    def __init__(
        self,
        n_subjects: int = 2,
        n_days: int = 2,
        n_trials_per_day: int = 96,
        grid_shape: tuple[int, int] = (6, 8),
        signal_strength: float = 1.0,
        trial_duration: float = 4.0,
        random_state: int | None = 0,
    ):
        if int(n_subjects) < 1:
            raise ValueError(f"n_subjects must be positive, got {n_subjects}.")
        if not trial_duration >= 1.0:
            raise ValueError(
                f"trial_duration must be at least one 1-s window, got {trial_duration}."
            )
        self.n_subjects = int(n_subjects)
        self.n_days = int(n_days)
        self.n_trials_per_day = int(n_trials_per_day)
        self.grid_shape = _check_grid(grid_shape)
        self.signal_strength = float(signal_strength)
        self.trial_duration = float(trial_duration)
        self.random_state = random_state
        self.sfreq = 256.0
        events = {name: i + 1 for i, name in enumerate(cell_event_names(self.grid_shape))}
        n_rows, n_cols = self.grid_shape
        # The code names the configuration: MOABB caches results per code.
        code = (
            f"SimulatedVIG48Dataset-{n_rows}x{n_cols}-{self.n_subjects}s{self.n_days}d"
            f"{self.n_trials_per_day}t-{int(round(100 * self.signal_strength))}ss"
            f"-{int(round(1000 * self.trial_duration))}ms-rs{random_state}".lower()
        )
        code = "SimulatedVIG48Dataset" + code[len("SimulatedVIG48Dataset") :]
        super().__init__(
            subjects=list(range(1, self.n_subjects + 1)),
            sessions_per_subject=self.n_days,
            events=events,
            code=code,
            interval=[0.0, self.trial_duration - 1.0 / self.sfreq],
            paradigm="imagery",
            doi=None,
        )

    def _subject_seed(self, subject: int) -> int | None:
        if self.random_state is None:
            return None
        seq = np.random.SeedSequence([int(self.random_state), int(subject)])
        return int(seq.generate_state(1)[0] % np.iinfo(np.int32).max)

    def _get_single_subject_data(self, subject):
        import mne

        sim = simulate_vig48(
            n_days=self.n_days,
            n_trials_per_day=self.n_trials_per_day,
            grid_shape=self.grid_shape,
            sfreq=self.sfreq,
            signal_strength=self.signal_strength,
            fixed_duration=self.trial_duration,
            random_state=self._subject_seed(subject),
            return_continuous=True,
        )
        ch_names = [*VIG48_CHANNELS, "STI"]
        info = mne.create_info(ch_names, self.sfreq, ["eeg"] * len(VIG48_CHANNELS) + ["stim"])
        sessions = {}
        for day, rec in enumerate(sim.continuous):
            stim = np.zeros((1, rec["data"].shape[1]))
            stim[0, rec["events"]["onset"].to_numpy()] = rec["events"]["label"].to_numpy() + 1
            raw = mne.io.RawArray(np.vstack([rec["data"], stim]), info.copy(), verbose=False)
            sessions[str(day)] = {"0": raw}
        return sessions

    def data_path(self, subject, path=None, force_update=False, update_path=None, verbose=None):
        """Nothing to download: the data are simulated on demand.

        Parameters
        ----------
        subject : int
            The subject.
        path, force_update, update_path, verbose
            MOABB's arguments; nothing is downloaded.

        Returns
        -------
        list of str
            Always empty: the data are simulated.
        """
        return []


def make_moabb_paradigm(dataset, fmin: float | None = None, fmax: float | None = None, **kwargs):
    """A MOABB paradigm that serves every event of ``dataset``.

    Returns :class:`moabb.paradigms.MotorImagery` with ``events`` and
    ``n_classes`` set from ``dataset.event_id`` (MOABB's ``"imagery"``
    paradigm is the generic N-class epoching paradigm). By default no
    band-pass filter is applied (``fmin = fmax = None``): skeegvid's own
    preprocessing filters (method §3), and the simulated gaze offsets live
    below MOABB's default 8 Hz high-pass.

    Parameters
    ----------
    dataset : moabb BaseDataset
        E.g. :class:`SimulatedVIG48Dataset` or :class:`BCIIV2bLocal`.
    fmin, fmax : float or None
        Band-pass edges given to MOABB (both None: no filter).
    **kwargs
        Passed to :class:`~moabb.paradigms.MotorImagery` (``tmin``, ``tmax``,
        ``resample``, ``channels``, ``scorer``...).

    Returns
    -------
    moabb.paradigms.MotorImagery

    Examples
    --------
    >>> ds = SimulatedVIG48Dataset(n_subjects=1, n_trials_per_day=8, grid_shape=(1, 2))
    >>> X, y, meta = make_moabb_paradigm(ds).get_data(ds, subjects=[1])  # doctest: +SKIP
    """
    from moabb.paradigms import MotorImagery

    events = list(dataset.event_id)
    return MotorImagery(events=events, n_classes=len(events), fmin=fmin, fmax=fmax, **kwargs)

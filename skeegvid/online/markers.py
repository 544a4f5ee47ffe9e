"""Event markers on a live stream: matched to sample indices, and the label each window falls in.

A marker can arrive before the samples it points at (the marker stream runs
ahead of the EEG stream), so :class:`MarkerTrack` keeps it pending until the
ring buffer holds its timestamp.
"""

from __future__ import annotations

__all__ = ["MarkerTrack"]


class MarkerTrack:
    """The markers of one stream: pending ones, and resolved ``(onset, label)`` pairs.

    Parameters
    ----------
    labels : dict
        Marker text → class label; texts not in it are markers without a label.
    sfreq : float
        The stream's sampling rate, in Hz.
    tmin : float, default=0.0
        Start of a trial relative to its marker, in seconds.
    trial_samples : int, optional
        A trial's length in samples; None: a trial lasts until the next marker.
    """

    def __init__(
        self, labels: dict, sfreq: float, tmin: float = 0.0, trial_samples: int | None = None
    ) -> None:
        self.labels = labels
        self.sfreq = sfreq
        self.offset = int(round(tmin * sfreq))
        self.trial_samples = trial_samples
        self.pending: list[tuple[str, float]] = []
        self.resolved: list[tuple[int, object]] = []

    def add(self, description, timestamp: float) -> None:
        """Queue a marker; :meth:`resolve` matches it once its samples arrived."""
        self.pending.append((str(description), float(timestamp)))

    def resolve(self, ring) -> list[tuple[str, float, int, object]]:
        """Match the pending markers whose samples ``ring`` now holds.

        Parameters
        ----------
        ring : SampleRing
            The buffer of received samples and their timestamps.

        Returns
        -------
        list of tuple
            ``(description, timestamp, onset index, label or None)`` of each
            marker matched by this call, in arrival order.
        """
        last = ring.last_timestamp
        if not self.pending or last is None:
            return []
        matched, still = [], []
        for description, ts in self.pending:
            onset = None if ts - 0.5 / self.sfreq > last else ring.index_at(ts, self.sfreq)
            if onset is None:
                still.append((description, ts))  # its samples have not arrived yet
                continue
            label = self.labels.get(description)
            self.resolved.append((onset, label))
            matched.append((description, ts, onset, label))
        self.pending = still
        return matched

    def label_at(self, centre: int):
        """The label of the latest marker whose trial holds sample ``centre``.

        Parameters
        ----------
        centre : int
            A sample index (a window's centre).

        Returns
        -------
        object or None
            The class label, or None outside every labelled trial.
        """
        for onset, label in reversed(self.resolved):
            start = onset + self.offset
            if start <= centre:
                if self.trial_samples is not None and centre >= start + self.trial_samples:
                    return None
                return label
        return None

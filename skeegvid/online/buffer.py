"""A ring buffer of preprocessed samples that cuts windows as samples arrive.

Samples are addressed by their absolute index in the stream (0 = the first
sample received), so windows can be cut on any grid: back to back from the
start of the stream, or from each event marker's onset. The buffer keeps the
last ``capacity`` samples with their timestamps and a flag for samples that
were filled in for data the stream dropped.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SampleRing", "WindowSchedule"]


class SampleRing:
    """The last ``capacity`` samples of a multichannel stream.

    Parameters
    ----------
    n_chans : int
    capacity : int
        Samples kept (at least one window; a few seconds is plenty).
    """

    def __init__(self, n_chans: int, capacity: int):
        self.n_chans = int(n_chans)
        self.capacity = int(capacity)
        self._data = np.zeros((self.n_chans, self.capacity))
        self._ts = np.zeros(self.capacity)
        self._filled = np.zeros(self.capacity, dtype=bool)
        self._repaired = np.zeros(self.capacity, dtype=np.int32)
        self.n_total = 0  # samples appended since the start

    @property
    def oldest(self) -> int:
        """Absolute index of the oldest sample still held."""
        return max(0, self.n_total - self.capacity)

    @property
    def last_timestamp(self) -> float | None:
        """Timestamp of the newest sample (None before the first)."""
        return None if self.n_total == 0 else float(self._ts[(self.n_total - 1) % self.capacity])

    def append(
        self,
        x: np.ndarray,
        timestamps: np.ndarray,
        filled: np.ndarray | None = None,
        repaired: np.ndarray | None = None,
    ):
        """Add samples ``x`` (n_chans, n) with their timestamps (n,).

        Parameters
        ----------
        x : ndarray of shape (n_chans, n)
        timestamps : ndarray of shape (n,)
        filled : ndarray of shape (n,) of bool, optional
            Which samples were filled in for a gap.
        repaired : ndarray of shape (n,) of int, optional
            How many values of each sample were repaired (non-finite input).
        """
        n = x.shape[1]
        if n > self.capacity:  # only the newest fit (the decoder pushes less at a time)
            drop = n - self.capacity
            self.n_total += drop
            x, timestamps = x[:, drop:], timestamps[drop:]
            filled = None if filled is None else filled[drop:]
            repaired = None if repaired is None else repaired[drop:]
            n = self.capacity
        idx = (self.n_total + np.arange(n)) % self.capacity
        self._data[:, idx] = x
        self._ts[idx] = timestamps
        self._filled[idx] = False if filled is None else filled
        self._repaired[idx] = 0 if repaired is None else repaired
        self.n_total += n

    def _index(self, start: int, stop: int) -> np.ndarray:
        if start < self.oldest or stop > self.n_total or start > stop:
            raise IndexError(
                f"samples {start}:{stop} are not in the buffer (it holds "
                f"{self.oldest}:{self.n_total})."
            )
        return np.arange(start, stop) % self.capacity

    def get(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Samples ``start:stop`` (absolute), their timestamps, and how many were filled.

        Parameters
        ----------
        start, stop : int
            Absolute sample indices.

        Returns
        -------
        x : ndarray of shape (n_chans, stop - start)
        timestamps : ndarray of shape (stop - start,)
        n_filled : int
        """
        idx = self._index(start, stop)
        return self._data[:, idx], self._ts[idx], int(self._filled[idx].sum())

    def n_repaired(self, start: int, stop: int) -> int:
        """Values repaired (non-finite input) in samples ``start:stop`` (absolute).

        Parameters
        ----------
        start, stop : int

        Returns
        -------
        int
        """
        return int(self._repaired[self._index(start, stop)].sum())

    def index_at(self, timestamp: float, sfreq: float) -> int | None:
        """Absolute index of the first sample at or after ``timestamp`` (half a sample slack).

        None when the timestamp is newer than every sample held; an index
        below :attr:`oldest` (possibly negative) when it is older than the buffer.

        Parameters
        ----------
        timestamp : float
        sfreq : float

        Returns
        -------
        int or None
        """
        if self.n_total == 0:
            return None
        start = self.oldest
        idx = self._index(start, self.n_total)
        ts = self._ts[idx]
        target = timestamp - 0.5 / sfreq
        if target > ts[-1]:
            return None
        hit = np.flatnonzero(ts >= target)
        if hit.size == 0 or (hit[0] == 0 and target < ts[0]):
            return start - int(round((ts[0] - timestamp) * sfreq))
        return start + int(hit[0])


class WindowSchedule:
    """Where the windows of the current segment start, and how many it has.

    Parameters
    ----------
    window_size : int
    start : int
        Absolute index of the segment's first sample.
    n_windows : int or None
        Windows in the segment; None: until :meth:`close` (the stream, or an
        open-ended trial).
    """

    def __init__(self, window_size: int, start: int, n_windows: int | None = None):
        self.window_size = int(window_size)
        self.start = int(start)
        self.n_windows = n_windows
        self.stop: int | None = None  # absolute end set by close()
        self.n_cut = 0

    def close(self, stop: int) -> None:
        """No window of this segment may end after ``stop``.

        Parameters
        ----------
        stop : int
            Absolute sample index.
        """
        self.stop = int(stop)

    def next_window(self) -> tuple[int, int] | None:
        """``(start, stop)`` of the next window, None when the segment is over.

        Returns
        -------
        tuple of (int, int) or None
        """
        if self.n_windows is not None and self.n_cut >= self.n_windows:
            return None
        start = self.start + self.n_cut * self.window_size
        stop = start + self.window_size
        if self.stop is not None and stop > self.stop:
            return None
        return start, stop

    @property
    def done(self) -> bool:
        """True when no further window will be cut."""
        return self.next_window() is None

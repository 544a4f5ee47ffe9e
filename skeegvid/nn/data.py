"""Event-batched contexts: each window is encoded once per batch.

A dataset item is a whole event (a trial): the view of its windows in the
window bank and its label. The collate function concatenates the windows
of the batch's events and builds the contexts with
:func:`skeegvid.windows.make_contexts`, so histories and targets are integer
indices into the batch's windows. The encoders then run once over the
windows that are needed and the latents are gathered by index, instead of
running K + 1 encoder passes per context.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch.utils.data import Dataset

from ..windows import event_offsets, make_contexts

__all__ = ["ContextBatch", "EventCollator", "EventDataset"]


class EventDataset(Dataset):
    """Events as dataset items over one flat bank of windows.

    Parameters
    ----------
    windows : ndarray of shape (n_windows_total, n_chans, window_size)
        The window bank, event by event. It is shared, not copied (a float32
        C-contiguous array becomes a tensor over the same memory).
    n_windows : array-like of shape (n_events,)
        Number of windows of each event.
    labels : array-like of shape (n_events,), optional
        Integer label of each event; ``-1`` (or None for all) means unlabelled.
    events : array-like of int, optional
        The events this dataset exposes (e.g. the training events of a
        split); all events by default. The bank itself is not copied.
    """

    def __init__(self, windows: np.ndarray, n_windows, labels=None, events=None):
        self.windows = torch.from_numpy(np.ascontiguousarray(windows, dtype=np.float32))
        self.n_windows = np.asarray(n_windows, dtype=np.int64)
        self.offsets = event_offsets(self.n_windows)
        if self.offsets[-1] != len(self.windows):
            raise ValueError(
                f"n_windows sums to {self.offsets[-1]} but the bank holds {len(self.windows)} "
                "windows."
            )
        if labels is None:
            labels = np.full(len(self.n_windows), -1)
        self.labels = np.asarray(labels, dtype=np.int64)
        if len(self.labels) != len(self.n_windows):
            raise ValueError("labels and n_windows differ in length.")
        self.events = (
            np.arange(len(self.n_windows)) if events is None else np.asarray(events, np.int64)
        )

    def __len__(self) -> int:
        return len(self.events)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, int]:
        event = self.events[i]
        start, stop = self.offsets[event], self.offsets[event + 1]
        return self.windows[start:stop], int(self.labels[event])


@dataclass
class ContextBatch:
    """The windows of a batch of events and the contexts built over them.

    Attributes
    ----------
    windows : Tensor of shape (n_batch_windows, n_chans, window_size)
    history : LongTensor of shape (n_samples, n_history)
        Indices into ``windows``; the last column is the current window.
    current : LongTensor of shape (n_samples,)
    target : LongTensor of shape (n_samples,)
        Index of the next window of the same event, ``-1`` if none.
    event : LongTensor of shape (n_samples,)
        Batch-local event index of each sample.
    """

    windows: torch.Tensor
    history: torch.Tensor
    current: torch.Tensor
    target: torch.Tensor
    event: torch.Tensor

    def __len__(self) -> int:
        # skorch weighs batch losses by this length: the number of samples.
        return len(self.current)

    def to(self, device) -> ContextBatch:
        """Move every tensor to ``device``."""
        return ContextBatch(
            self.windows.to(device),
            self.history.to(device),
            self.current.to(device),
            self.target.to(device),
            self.event.to(device),
        )


class EventCollator:
    """Collate function turning a list of events into a :class:`ContextBatch`.

    Parameters
    ----------
    n_history : int, default=4
        History length K.
    include_last : bool, default=False
        False for Stage 1 (one sample per window that has a next window);
        True for decoding (one sample per window).
    history_dropout : float, default=0.0
        Probability that a context's history is replaced by its current
        window repeated (the padding a trial's first window always has), drawn
        per context from torch's generator. Training batches only; ``0.0``
        keeps every history, as in the paper.

    Notes
    -----
    It holds no data, so it pickles cheaply as a skorch parameter.
    """

    def __init__(self, n_history: int = 4, include_last: bool = False,
                 history_dropout: float = 0.0):  # fmt: skip
        self.n_history = n_history
        self.include_last = include_last
        self.history_dropout = history_dropout

    def __call__(self, items) -> tuple[ContextBatch, torch.Tensor]:
        windows = torch.cat([w for w, _ in items]) if len(items) > 1 else items[0][0]
        counts = [len(w) for w, _ in items]
        labels = torch.as_tensor([label for _, label in items], dtype=torch.long)
        ctx = make_contexts(counts, self.n_history, include_last=self.include_last)
        event = torch.from_numpy(ctx.event)
        history = torch.from_numpy(ctx.history)
        if self.history_dropout > 0:
            alone = torch.rand(len(history)) < self.history_dropout
            history[alone] = torch.from_numpy(ctx.current)[alone, None]
        batch = ContextBatch(
            windows=windows,
            history=history,
            current=torch.from_numpy(ctx.current),
            target=torch.from_numpy(ctx.target),
            event=event,
        )
        return batch, labels[event]

    def __repr__(self) -> str:
        return (
            f"EventCollator(n_history={self.n_history}, include_last={self.include_last}, "
            f"history_dropout={self.history_dropout})"
        )

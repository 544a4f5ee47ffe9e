"""What online decoding hands back: decisions, their timing, running accuracy.

Every decision carries the LSL timestamps of its window's first and last
samples and two delays:

- ``latency``: from the moment the decoder received the chunk that
  completed the window to the decision (preprocessing of that chunk, the
  window cut and the network: what the decoder itself costs);
- ``lag``: from the window's last sample, as timestamped by the stream, to
  the decision, on the LSL clock (adds the transport, the chunking of the
  sender and the polling interval). None without a clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "OnlineWarning",
    "RunningAccuracy",
    "TrialDecision",
    "WindowDecision",
    "latency_summary",
    "trial_decision",
]


class OnlineWarning(UserWarning):
    """Something happened on the stream (a gap, a stall, a late marker, units)."""


@dataclass
class WindowDecision:
    """The decision on one window.

    Attributes
    ----------
    index : int
        Running number of the window (0, 1, ...).
    segment : int
        The trial (marker-aligned) or stream segment the window belongs to.
    position : int
        Position of the window in its segment (0 = first; its history is padded).
    start : int
        Index of the window's first sample in the stream (samples since start).
    t_start, t_end : float
        Stream timestamps of the window's first and last samples.
    label : object
        Predicted class (one of the estimator's ``classes_``); None for a
        flagged decision (see ``flags``).
    proba : ndarray of shape (n_classes,)
        Class probabilities (NaN when the network's output was not finite).
    true_label : object or None
        Label of the marker whose trial holds the window, if any.
    latency : float
        Seconds from receiving the completing chunk to the decision.
    lag : float or None
        Seconds from the last sample's timestamp to the decision (stream clock).
    n_filled : int
        Samples of the window that were missing from the stream and filled.
    n_repaired : int
        Values of the window (channels × samples) that were non-finite or out
        of range in the stream and repaired.
    flags : tuple of str
        Why the decision is not to be acted on: ``"nonfinite"`` (the input or
        the probabilities were not finite), ``"repaired"`` (more than the
        decoder's ``max_repaired`` of its values were repaired). Empty: a valid decision.
    kind : str
        ``"window"`` (a :class:`TrialDecision` has ``"trial"``).
    """

    index: int
    segment: int
    position: int
    start: int
    t_start: float
    t_end: float
    label: object
    proba: np.ndarray
    true_label: object = None
    latency: float = 0.0
    lag: float | None = None
    n_filled: int = 0
    n_repaired: int = 0
    flags: tuple = ()
    kind: str = field(default="window", repr=False)

    @property
    def valid(self) -> bool:
        """Whether the decision may be acted on (no flag)."""
        return not self.flags

    @property
    def correct(self) -> bool | None:
        """Whether ``label`` equals ``true_label`` (None without a true label)."""
        return None if self.true_label is None else bool(self.label == self.true_label)


@dataclass
class TrialDecision:
    """The decision on one marker-aligned trial, from its window decisions.

    Attributes
    ----------
    segment : int
        Trial number.
    label : object
        Predicted class (the estimator's ``decision``: mean log-probability,
        vote, or last window).
    proba : ndarray of shape (n_classes,)
    true_label : object or None
        The marker's label.
    n_windows : int
    t_start, t_end : float
        Timestamps of the first sample of the first window and of the last
        sample of the last window.
    windows : list of WindowDecision
    flags : tuple of str
        ``("no valid window",)`` when every window was flagged (then ``label``
        is None); flagged windows never count in the trial's decision.
    kind : str
        ``"trial"``.
    """

    segment: int
    label: object
    proba: np.ndarray
    true_label: object
    n_windows: int
    t_start: float
    t_end: float
    windows: list = field(default_factory=list, repr=False)
    flags: tuple = ()
    kind: str = field(default="trial", repr=False)

    @property
    def valid(self) -> bool:
        """Whether the decision may be acted on (no flag)."""
        return not self.flags

    @property
    def correct(self) -> bool | None:
        """Whether ``label`` equals ``true_label`` (None without a true label)."""
        return None if self.true_label is None else bool(self.label == self.true_label)


class RunningAccuracy:
    """Accuracy of the decisions that have a true label, as they arrive."""

    def __init__(self):
        self.n_correct = 0
        self.n_labelled = 0

    def update(self, decision) -> None:
        """Count one decision (ignored without a true label).

        Parameters
        ----------
        decision : WindowDecision or TrialDecision
        """
        if decision.correct is not None:
            self.n_labelled += 1
            self.n_correct += int(decision.correct)

    @property
    def value(self) -> float | None:
        """The accuracy so far, None before the first labelled decision."""
        return self.n_correct / self.n_labelled if self.n_labelled else None

    def __str__(self) -> str:
        if not self.n_labelled:
            return "n/a"
        return f"{100 * self.value:.1f}% ({self.n_correct}/{self.n_labelled})"


def latency_summary(decisions, attribute: str = "latency") -> dict:
    """Median, 95th percentile, mean and maximum of a delay, in milliseconds.

    Parameters
    ----------
    decisions : iterable of WindowDecision
    attribute : {"latency", "lag"}, default="latency"

    Returns
    -------
    dict
        ``n``, ``median_ms``, ``p95_ms``, ``mean_ms``, ``max_ms`` (None when
        there is nothing to summarise).
    """
    values = [getattr(d, attribute) for d in decisions if getattr(d, "kind", "") == "window"]
    values = np.array([v for v in values if v is not None], dtype=float) * 1e3
    if values.size == 0:
        return {"n": 0, "median_ms": None, "p95_ms": None, "mean_ms": None, "max_ms": None}
    return {
        "n": int(values.size),
        "median_ms": float(np.median(values)),
        "p95_ms": float(np.percentile(values, 95)),
        "mean_ms": float(values.mean()),
        "max_ms": float(values.max()),
    }


def trial_decision(segment, classes, decision: str) -> TrialDecision:
    """The decision on a finished trial from its windows' log-probabilities.

    Parameters
    ----------
    segment : WindowSchedule
        With ``id``, ``label``, ``logp`` (one row per window) and ``decisions``.
    classes : ndarray
    decision : {"trial", "vote", "last"}
        The estimator's rule (:func:`skeegvid.decisions.aggregate_windows`).
    """
    from scipy.special import softmax

    from ..decisions import aggregate_windows

    ok = [lp for lp, d in zip(segment.logp, segment.decisions) if d.valid]
    if not ok:  # nothing to decide on: flagged, no label
        label, proba, flags = None, np.full(len(classes), np.nan), ("no valid window",)
    else:
        logp = np.array(ok)
        scores = aggregate_windows(logp, np.array([len(logp)]), decision)[0]
        label, flags = classes[int(np.argmax(scores))], ()
        proba = scores if decision == "vote" else softmax(scores)
    return TrialDecision(
        segment=segment.id,
        label=label,
        proba=proba,
        true_label=segment.label,
        n_windows=len(segment.logp),
        t_start=segment.decisions[0].t_start,
        t_end=segment.decisions[-1].t_end,
        windows=list(segment.decisions),
        flags=flags,
    )

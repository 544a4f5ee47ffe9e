"""Decisions out as an LSL stream, for a speller, a game or a robot to read.

:class:`DecisionOutlet` publishes every decision of an
:class:`~skeegvid.online.OnlineDecoder` (``outlet="NAME"``, or ``skeegvid
online --outlet NAME``) as one sample of an irregular-rate, float64 LSL
stream of type ``"Decisions"``, the way BCI2000 or OpenViBE publish their
classifier output. A sample's channels:

- ``p_<class>``, one per class of ``classes_``: the class probabilities
  (NaN for a decision made on corrupt data);
- ``label``: the index of the predicted class in ``classes_``, -1 for a
  flagged decision (never act on it);
- ``trial``: 0 for a window decision, 1 for a trial decision;
- ``segment``: the trial (or stream segment) the decision belongs to.

Its timestamp is the source stream's timestamp of the last sample of the
decided window (of the trial's last window), so a reader can line decisions
up with the EEG and measure the delay.
"""

from __future__ import annotations

import uuid

import numpy as np

__all__ = ["DecisionOutlet"]

#: The channels after the class probabilities.
EXTRA_CHANNELS = ("label", "trial", "segment")


class DecisionOutlet:
    """An LSL outlet of decisions.

    Parameters
    ----------
    name : str
        The stream's LSL name.
    classes : array-like
        The decoder's ``classes_`` (their ``str`` names the probability channels).
    source_id : str, optional
        LSL source id (default: a new one); readers reconnect to a restarted
        outlet with the same id.

    Attributes
    ----------
    n_pushed_ : int
        Decisions published.
    """

    def __init__(self, name: str, classes, *, source_id: str | None = None):
        from .source import import_mne_lsl

        import_mne_lsl()
        from mne_lsl.lsl import StreamInfo, StreamOutlet

        self.classes = list(classes)
        self._index = {str(c): i for i, c in enumerate(self.classes)}
        names = [f"p_{c}" for c in self.classes] + list(EXTRA_CHANNELS)
        info = StreamInfo(
            str(name), "Decisions", len(names), 0.0, "float64", source_id or uuid.uuid4().hex
        )
        info.set_channel_names(names)
        self.name = str(name)
        self._outlet = StreamOutlet(info)
        self.n_pushed_ = 0

    def sample(self, decision) -> np.ndarray:
        """One decision as the stream's sample.

        Parameters
        ----------
        decision : WindowDecision or TrialDecision

        Returns
        -------
        ndarray of shape (n_classes + 3,)
        """
        label = -1 if decision.label is None else self._index[str(decision.label)]
        kind = 1.0 if decision.kind == "trial" else 0.0
        return np.r_[np.asarray(decision.proba, dtype=np.float64), label, kind, decision.segment]

    def push(self, decision) -> None:
        """Publish one decision, stamped with its window's last sample.

        Parameters
        ----------
        decision : WindowDecision or TrialDecision
        """
        self._outlet.push_sample(self.sample(decision), timestamp=float(decision.t_end))
        self.n_pushed_ += 1

    def wait_for_consumers(self, timeout: float) -> bool:
        """Wait until a reader is connected.

        Parameters
        ----------
        timeout : float
            Seconds.

        Returns
        -------
        bool
            Whether one is.
        """
        return bool(self._outlet.wait_for_consumers(timeout))

    def close(self) -> None:
        """Destroy the outlet (readers see the stream end)."""
        if self._outlet is not None:
            self._outlet._del()
            self._outlet = None

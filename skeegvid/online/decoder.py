"""``OnlineDecoder``: a fitted skeegvid model deciding on a live stream, window by window.

raw chunk → :class:`CausalPreprocessor` (state carried) → :class:`SampleRing` →
a window every ``window_size`` samples → :class:`IncrementalModel` (one
encoder run per window) → :class:`WindowDecision`, per trial a
:class:`TrialDecision`. :meth:`OnlineDecoder.push` runs it on one chunk;
:meth:`OnlineDecoder.decisions` pulls an LSL stream (:mod:`.source`).
"""

from __future__ import annotations

import time
from collections import Counter, deque

import numpy as np

from .._runtime import TorchThreads
from .buffer import SampleRing, WindowSchedule
from .causal import make_causal
from .decide import cut_windows, decide_window, preprocess, resolve_markers
from .health import check_chunk, check_gap, check_rate
from .markers import MarkerTrack
from .model import IncrementalModel, split_estimator
from .results import (
    WindowDecision,
    latency_summary,
)

__all__ = ["ALIGNMENTS", "OnlineDecoder"]

#: How windows are placed: back to back from the stream start, or from each marker.
ALIGNMENTS = ("stream", "markers")


class OnlineDecoder:
    """Decode a live EEG stream with a fitted skeegvid model.

    Parameters
    ----------
    estimator : estimator, Pipeline or path
        A fitted :class:`~skeegvid.EEGVIDClassifier` (any module), a fitted
        Pipeline of :func:`~skeegvid.preprocessing.make_preprocessing` steps and
        one, or the path of a :func:`skeegvid.save` of either.
    stream : mne_lsl.stream.StreamLSL or str, optional
        The stream, or its LSL name. None: feed samples with :meth:`push`.
    marker_stream : StreamLSL, str or None, default="auto"
        Event markers (a numeric one-hot annotation stream, as
        :class:`mne_lsl.player.PlayerLSL` publishes); ``"auto"`` looks for
        ``"<name>-annotations"``; None: no markers (add them with :meth:`add_marker`).
    align : {"stream", "markers"}, default="stream"
        ``"stream"``: windows back to back from the stream start, one history
        over the whole stream. ``"markers"``: windows from each marker's onset
        plus ``tmin`` (a trial, as offline: its history starts with it), and a
        trial decision when it ends.
    tmin : float, default=0.0
        Start of a trial relative to its marker, in seconds.
    trial_windows : int, optional
        Windows per trial (e.g. 4 for the 4-s trials of BCI IV-2b); None: until
        the next marker. In ``"stream"`` alignment it bounds how long a
        marker's label applies to the windows after it.
    trial_markers : list of str, optional
        Marker descriptions that start trials; default: those that name a class.
    preprocessing : "auto", CausalPreprocessor or None, default="auto"
        ``"auto"``: the causal counterpart of the Pipeline's steps
        (:meth:`CausalPreprocessor.from_pipeline`); None: only non-finite repair.
    passes : {1, 2}, default=1
        Causal band-pass passes (see :class:`CausalPreprocessor`).
    unit_scale : float, default=1.0
        Factor applied to the raw samples (e.g. ``1e6`` for a stream in V and a
        model trained in µV). A warning suggests one when the units look off.
    picks : list of str or int, optional
        Stream channels to use, in the model's order (default: the model's
        channel names when the stream has them, else every channel).
    cache, accelerate : bool, default=True
        See :class:`IncrementalModel`.
    callback : callable, optional
        Called with every :class:`WindowDecision` and :class:`TrialDecision`.
    outlet : str, optional
        Publish every decision as an LSL stream of this name
        (:class:`~skeegvid.online.outlet.DecisionOutlet`).
    gap_tolerance, max_fill : float, default=0.1, 1.0
        Missing timestamps tolerated before a gap is reported; gaps up to
        ``max_fill`` s are filled (see :mod:`.health`), longer ones restart.
    max_repaired : float, default=0.25
        Fraction of a window's values that may be repaired (NaN, inf, out of
        range) before its decision is flagged (``label=None``) with a warning.
    rate_tolerance, rate_span : float, default=0.05, 5.0
        Relative difference between the declared rate and the timestamps' rate,
        over the last ``rate_span`` seconds, past which a warning is given.
    stall_warning, timeout : float, default=1.0, 5.0
        Seconds without samples before a stall is reported, and before the
        stream counts as stopped (decoding ends with ``stop_reason``).
    bufsize : float, default=10.0
        Seconds of stream kept by the LSL buffer and the sample ring.
    threads : int, optional
        Torch intra-op threads, set when the decoder is created and given back
        by :meth:`close` (or leaving a ``with`` block); None: leave them.
    sfreq : float, optional
        Sampling rate for :meth:`push` when the model does not know it.
    record : bool, default=False
        Keep every raw sample received (see :meth:`recorded`), e.g. to decode
        the same samples offline (:func:`~skeegvid.online.offline_reference`).

    Attributes
    ----------
    classes_ : ndarray
    sfreq : float
    window_size, n_chans : int
    preprocessor : CausalPreprocessor
    model : IncrementalModel
    decision_outlet : DecisionOutlet or None
        The LSL outlet of the decisions (``outlet=``).
    history : list
        Every decision so far.
    stop_reason : str or None
        Why :meth:`decisions` stopped.
    n_dropped_ : int
        Samples missing from the stream (gaps in its timestamps, or lost
        before the first read).
    n_skipped_ : int
        Windows that left the buffer before they could be decided.
    faults_ : collections.Counter
        Health flags: ``"bad_timestamps"`` (chunks dropped), ``"nonfinite"``
        and ``"repaired"`` (flagged decisions), ``"filter_reset"``,
        ``"out_of_range"`` (values beyond the chain's ``max_abs``), ``"rate"``
        (drift episodes), ``"late_marker"`` (trials skipped), ``"reconnect"``
        (a restarted outlet reconnected).
    measured_sfreq_ : float or None
        The rate the timestamps show over the last ``rate_span`` seconds.
    compute_s_ : float
        Seconds spent in :meth:`push` (preprocessing, windows, network).
    """

    def __init__(
        self,
        estimator,
        stream=None,
        *,
        marker_stream="auto",
        align: str = "stream",
        tmin: float = 0.0,
        trial_windows: int | None = None,
        trial_markers=None,
        preprocessing="auto",
        passes: int = 1,
        unit_scale: float = 1.0,
        picks=None,
        cache: bool = True,
        accelerate: bool = True,
        callback=None,
        outlet: str | None = None,
        gap_tolerance: float = 0.1,
        max_fill: float = 1.0,
        max_repaired: float = 0.25,
        rate_tolerance: float = 0.05,
        rate_span: float = 5.0,
        stall_warning: float = 1.0,
        timeout: float = 5.0,
        bufsize: float = 10.0,
        threads: int | None = None,
        sfreq: float | None = None,
        record: bool = False,
    ):
        if align not in ALIGNMENTS:
            raise ValueError(f"align must be one of {ALIGNMENTS}, got {align!r}.")
        self._threads = None if threads is None else TorchThreads(threads).__enter__()
        steps, decoder = split_estimator(estimator)
        self.estimator = decoder
        self.classes_ = decoder.classes_
        self.window_size = int(decoder.window_size_)
        self.n_chans = int(decoder.n_chans_)
        self.decision = getattr(decoder, "decision", "trial")
        self.align, self.tmin = align, float(tmin)
        self.trial_windows = None if trial_windows is None else int(trial_windows)
        self.trial_markers = None if trial_markers is None else {str(m) for m in trial_markers}
        self.unit_scale = float(unit_scale)
        self.callback = callback
        self.decision_outlet = None
        self.record = bool(record)
        self.gap_tolerance, self.max_fill = float(gap_tolerance), float(max_fill)
        self.max_repaired = float(max_repaired)
        self.rate_tolerance, self.rate_span = float(rate_tolerance), float(rate_span)
        self.stall_warning, self.timeout = float(stall_warning), float(timeout)
        self.preprocessor = make_causal(
            preprocessing, steps, self.n_chans, self.window_size, passes
        )
        if isinstance(preprocessing, str):  # "auto": the model's own steps, made causal
            from .training import warn_if_zero_phase

            warn_if_zero_phase(steps, stacklevel=3)
        self.model = IncrementalModel(decoder, cache=cache, accelerate=accelerate)
        self.source = None
        self._clock = None
        if stream is not None:
            from .source import LSLSource

            self.source = LSLSource(
                stream,
                marker_stream=marker_stream,
                n_chans=self.n_chans,
                ch_names=getattr(decoder, "ch_names_", None),
                sfreq=getattr(decoder, "sfreq_", None),
                picks=picks,
                bufsize=bufsize,
                timeout=timeout,
            )
            sfreq = self.source.sfreq
            self._clock = self.source.clock
        sfreq = sfreq if sfreq is not None else getattr(decoder, "sfreq_", None)
        if sfreq is None:
            raise ValueError("The model's sampling rate is unknown; pass sfreq= (Hz).")
        self.sfreq = float(sfreq)
        capacity = max(int(bufsize * self.sfreq), 4 * self.window_size)
        self.ring = SampleRing(self.n_chans, capacity)
        self._labels = {str(c): c for c in self.classes_}
        if outlet is not None:
            from .outlet import DecisionOutlet

            self.decision_outlet = DecisionOutlet(outlet, self.classes_)
        self.reset()

    # -- state --------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the stream: filters, history, windows, markers and decisions."""
        self.preprocessor.reset()
        self.model.reset()
        self.ring = SampleRing(self.n_chans, self.ring.capacity)
        self._segments: deque = deque()
        self._n_segments = 0
        if self.align == "stream":
            self._new_segment(0, None, None)
        trial = None if self.trial_windows is None else self.trial_windows * self.window_size
        self._markers = MarkerTrack(self._labels, self.sfreq, self.tmin, trial)
        self._last_ts = self._last_raw = None
        self._n_windows = 0
        self._units_checked = False
        self.history: list = []
        self.stop_reason = None
        self.n_dropped_ = self.n_skipped_ = 0
        self.faults_: Counter = Counter()
        self._alarms: set = set()
        self._rate_track: deque = deque()
        self.measured_sfreq_ = None
        self.compute_s_ = 0.0
        self._recorded: list = []

    def _new_segment(self, start: int, n_windows: int | None, label) -> None:
        seg = WindowSchedule(self.window_size, start, n_windows)
        seg.id, seg.label, seg.logp, seg.decisions = self._n_segments, label, [], []
        self._n_segments += 1
        self._segments.append(seg)

    def add_marker(self, description, timestamp: float) -> None:
        """Register an event marker (its onset is matched to the stream's timestamps).

        Parameters
        ----------
        description : object
            The marker's text; a class name (``str(c)`` for ``c`` in
            ``classes_``) gives the windows of its trial a true label.
        timestamp : float
            The marker's timestamp on the stream's clock.
        """
        self._markers.add(description, timestamp)
        self._resolve_markers()

    def push(self, data, timestamps=None) -> list:
        """Process the next chunk of the stream and return the decisions it completes.

        Parameters
        ----------
        data : array-like of shape (n_chans, n_samples)
            Raw samples in the model's channel order.
        timestamps : array-like of shape (n_samples,), optional
            Their timestamps; default: regular, continuing from the last chunk.

        Returns
        -------
        list of WindowDecision and TrialDecision
        """
        received = time.perf_counter()
        data = np.asarray(data, dtype=np.float64)
        most = self.ring.capacity // 2
        if data.ndim == 2 and data.shape[1] > most:  # cut before its windows leave the ring
            ts = None if timestamps is None else np.asarray(timestamps, dtype=np.float64)
            return [
                d
                for a in range(0, data.shape[1], most)
                for d in self.push(data[:, a : a + most], None if ts is None else ts[a : a + most])
            ]
        pieces = check_chunk(self, data, timestamps)
        if len(pieces) != 1:  # empty, or a gap inside the chunk: each piece alone
            return [d for piece in pieces for d in self.push(*piece)]
        data, timestamps, filled = check_gap(self, *pieces[0])
        check_rate(self, timestamps)
        self._last_ts, self._last_raw = float(timestamps[-1]), data[:, -1].copy()
        if self.record:
            self._recorded.append(data.copy())
        x = self._preprocess(data * self.unit_scale if self.unit_scale != 1 else data)
        out = self._cut(received)  # windows a marker made due, before older samples go
        self.ring.append(x, timestamps, filled, self.preprocessor.last_repaired_)
        self._resolve_markers()
        out += self._cut(received)
        self.compute_s_ += time.perf_counter() - received
        return self._emit(out)

    def _preprocess(self, raw: np.ndarray) -> np.ndarray:
        return preprocess(self, raw)

    def _emit(self, out: list) -> list:
        self.history.extend(out)
        for decision in out if self.decision_outlet is not None else ():
            self.decision_outlet.push(decision)
        for decision in out if self.callback is not None else ():
            self.callback(decision)
        return out

    def _restart(self) -> None:
        """After a long gap: new filter state, and a new segment from the next sample."""
        self.preprocessor.reset()
        self._rate_track.clear()
        start = self.ring.n_total
        for seg in self._segments:
            seg.close(start)
        if self.align == "stream":
            self._new_segment(start, None, None)

    def _resolve_markers(self) -> None:
        resolve_markers(self)

    def _cut(self, received: float) -> list:
        return cut_windows(self, received)

    def _decide(self, seg, start: int, stop: int, received: float) -> WindowDecision:
        return decide_window(self, seg, start, stop, received)

    # -- the stream loop --------------------------------------------------------------
    def decisions(self, duration: float | None = None, *, max_samples: int | None = None):
        """Pull the stream and yield decisions as they are made.

        Parameters
        ----------
        duration : float, optional
            Stop after this many seconds.
        max_samples : int, optional
            Stop once this many samples were received (a replay's length).

        Yields
        ------
        WindowDecision or TrialDecision
        """
        from .loop import poll_stream

        if self.source is None:
            raise RuntimeError("This decoder has no stream; feed it with push().")
        yield from poll_stream(self, duration=duration, max_samples=max_samples)

    __iter__ = decisions

    def run(self, duration: float | None = None, *, max_samples: int | None = None) -> list:
        """Decode until the stream stops (or ``duration``); return every decision.

        Parameters
        ----------
        duration, max_samples : float or int, optional
            As in :meth:`decisions`.

        Returns
        -------
        list of WindowDecision and TrialDecision
        """
        return list(self.decisions(duration, max_samples=max_samples))

    def flush(self) -> list:
        """End the open trials now (e.g. when the stream stopped).

        Returns
        -------
        list of WindowDecision and TrialDecision
            The decisions this completes.
        """
        out = []
        for seg in self._segments:
            seg.close(self.ring.n_total)
        out.extend(self._cut(time.perf_counter()))
        return self._emit(out)

    def recorded(self) -> np.ndarray:
        """The raw samples received so far (gaps filled); needs ``record=True``.

        Returns
        -------
        ndarray of shape (n_chans, n_samples)
        """
        if not self.record:
            raise RuntimeError("Create the decoder with record=True to keep the raw samples.")
        return (
            np.concatenate(self._recorded, axis=1)
            if self._recorded
            else np.zeros((self.n_chans, 0))
        )

    def latency_summary(self) -> dict:
        """Latency and lag of the window decisions so far.

        Returns
        -------
        dict
            ``{"latency": ..., "lag": ...}``, each a :func:`latency_summary`.
        """
        return {
            "latency": latency_summary(self.history, "latency"),
            "lag": latency_summary(self.history, "lag"),
        }

    def close(self) -> None:
        """Disconnect the streams this decoder opened; give back torch's thread count."""
        if self.source is not None:
            self.source.close()
        if self.decision_outlet is not None:
            self.decision_outlet.close()
        if self._threads is not None:
            self._threads.__exit__(None, None, None)
            self._threads = None

    def __enter__(self) -> OnlineDecoder:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

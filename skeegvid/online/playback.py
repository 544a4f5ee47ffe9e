"""Replay a recording through the online decoder, and the offline run to compare with.

:func:`replay` plays a :class:`mne.io.Raw` (its annotations are the event
markers) through :class:`mne_lsl.player.PlayerLSL` on localhost and decodes
it live, exactly as a device stream would be decoded (``realtime=True``), or
pushes it in-process as fast as the decoder goes (``realtime=False``: the
same code path minus the LSL transport, which measures how many times real
time the decoder keeps up with). :func:`offline_reference` decodes the same
windows offline with the same causal filter, in one batch, with the
estimator's own ``decision_function_windows``.
"""

from __future__ import annotations

import copy
import time
import uuid
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.special import softmax

from .results import OnlineWarning, RunningAccuracy, latency_summary

__all__ = ["ReplayResult", "offline_reference", "read_recording", "replay", "trials_to_raw"]


def trials_to_raw(X, y, sfreq: float, *, ch_names=None, gap: float = 1.0, lead_in: float = 3.0):
    """Lay trials end to end in a :class:`mne.io.RawArray`, one annotation per trial.

    Parameters
    ----------
    X : array (n_trials, n_chans, n_times) or list of (n_chans, n_times_i) arrays
    y : array-like of shape (n_trials,)
        Labels; each annotation's description is ``str(label)``.
    sfreq : float
    ch_names : list of str, optional
    gap : float, default=1.0
        Seconds of zeros between trials.
    lead_in : float, default=3.0
        Seconds of zeros before the first trial (time for a client to connect).

    Returns
    -------
    mne.io.RawArray
    """
    import mne

    n_chans = X[0].shape[0]
    ch_names = list(ch_names) if ch_names is not None else [f"EEG{i:02d}" for i in range(n_chans)]
    n_gap, n_lead = int(round(gap * sfreq)), int(round(lead_in * sfreq))
    pieces, onsets, durations = [np.zeros((n_chans, n_lead))], [], []
    pos = n_lead
    for trial in X:
        onsets.append(pos / sfreq)
        durations.append(trial.shape[1] / sfreq)
        pieces += [np.asarray(trial, dtype=np.float64), np.zeros((n_chans, n_gap))]
        pos += trial.shape[1] + n_gap
    info = mne.create_info(ch_names, float(sfreq), "eeg")
    raw = mne.io.RawArray(np.concatenate(pieces, axis=1), info, verbose=False)
    raw.set_annotations(mne.Annotations(onsets, durations, [str(v) for v in y]))
    return raw


def read_recording(path):
    """A recording to replay: any file :func:`mne.io.read_raw` reads, or a ``.npz``.

    A ``.npz`` holds trials (a 3-D ``X``, or ``X_concat`` plus ``lengths`` as
    :func:`skeegvid.datasets.save_trials` and ``skeegvid simulate --save``
    write), labels ``y`` and ``sfreq``; it is read without pickle
    (:func:`skeegvid.datasets.load_trials`: a file that needs pickle is refused
    with a ``ValueError`` saying how to convert it) and its trials are laid end
    to end by :func:`trials_to_raw`.
    """
    import mne

    path = str(path)
    if path.endswith(".npz"):
        from ..datasets.trialfile import load_trials

        trials = load_trials(path)
        return trials_to_raw(trials.X, trials.y, trials.sfreq)
    return mne.io.read_raw(path, preload=True, verbose=False)


@dataclass
class ReplayResult:
    """What a replay measured.

    Attributes
    ----------
    windows, trials : list
        The window and trial decisions.
    window_accuracy, trial_accuracy : float or None
        Against the markers' labels.
    latency, lag : dict
        :func:`~skeegvid.online.latency_summary` of the window decisions.
    duration_s : float
        Length of the recording in seconds.
    wall_s, compute_s : float
        Seconds the replay took, and seconds spent inside the decoder.
    realtime_factor : float
        ``duration_s / compute_s``: how many times real time the decoder keeps up with.
    n_dropped : int
        Samples the stream dropped (gaps in its timestamps).
    stop_reason : str or None
    n_trial_markers : int or None
        Trials the recording holds (markers naming a class), for a
        marker-aligned replay: ``len(trials)`` should equal it.
    decoder : OnlineDecoder
    """

    windows: list
    trials: list
    window_accuracy: float | None
    trial_accuracy: float | None
    latency: dict
    lag: dict
    duration_s: float
    wall_s: float
    compute_s: float
    realtime_factor: float
    n_dropped: int
    stop_reason: str | None = None
    n_trial_markers: int | None = None
    decoder: object = field(default=None, repr=False)

    def summary(self) -> dict:
        """The numbers, JSON-ready.

        Returns
        -------
        dict
        """
        return {
            k: getattr(self, k)
            for k in (
                "window_accuracy",
                "trial_accuracy",
                "latency",
                "lag",
                "duration_s",
                "wall_s",
                "compute_s",
                "realtime_factor",
                "n_dropped",
                "stop_reason",
                "n_trial_markers",
            )
        } | {"n_windows": len(self.windows), "n_trials": len(self.trials)}


def replay(
    estimator,
    raw,
    *,
    realtime: bool = True,
    chunk_size: int = 10,
    callback=None,
    name: str | None = None,
    player_process: bool = False,
    **decoder_params,
) -> ReplayResult:
    """Decode a recording as if it were live.

    Parameters
    ----------
    estimator : fitted estimator, Pipeline or path
    raw : mne.io.Raw or path
        The recording (see :func:`read_recording`); its annotations are the markers.
    realtime : bool, default=True
        True: play it through :class:`mne_lsl.player.PlayerLSL` on localhost
        at its own pace and decode the LSL stream. False: push it to the
        decoder in-process, ``chunk_size`` samples at a time, as fast as it goes.
    chunk_size : int, default=10
        Samples per chunk (the player's and the in-process pushes').
    callback : callable, optional
        Called with every decision.
    name : str, optional
        LSL name of the played stream (default: a unique one).
    player_process : bool, default=False
        Run the player in a child process (as a device would be) instead of a
        thread of this one, so that it does not compete with the decoder for
        the interpreter; costs a few seconds of start-up.
    **decoder_params
        Passed to :class:`~skeegvid.online.OnlineDecoder` (``align``,
        ``trial_windows``, ``unit_scale``, ...).

    Returns
    -------
    ReplayResult
    """
    from .decoder import OnlineDecoder

    if not hasattr(raw, "get_data"):
        raw = read_recording(raw)
    sfreq = float(raw.info["sfreq"])
    duration = raw.n_times / sfreq
    began = time.perf_counter()
    if realtime:
        decoder, stop_reason = _replay_lsl(
            estimator, raw, chunk_size, callback, name, decoder_params, player_process
        )
    else:
        params = {"record": True} | decoder_params
        decoder = OnlineDecoder(estimator, callback=callback, sfreq=sfreq, **params)
        data = raw.get_data(picks=_picks(raw, decoder))
        for description, onset in zip(raw.annotations.description, raw.annotations.onset):
            decoder.add_marker(description, float(onset) - raw.first_samp / sfreq)
        for start in range(0, data.shape[1], chunk_size):
            decoder.push(data[:, start : start + chunk_size])
        decoder.flush()
        stop_reason = "end of the recording"
    wall = time.perf_counter() - began
    result = _result(decoder, duration, wall, stop_reason)
    if decoder.align == "markers":
        result.n_trial_markers = sum(str(d) in decoder._labels for d in raw.annotations.description)
        if len(result.trials) < result.n_trial_markers:
            warnings.warn(
                f"{len(result.trials)} of the recording's {result.n_trial_markers} trials "
                f"were decided ({stop_reason}).",
                OnlineWarning,
                stacklevel=2,
            )
    return result


def _picks(raw, decoder) -> list[int]:
    from .source import _match_channels

    names = getattr(decoder.estimator, "ch_names_", None)
    return _match_channels(raw.ch_names, decoder.n_chans, names, None, "replay")


def _replay_lsl(estimator, raw, chunk_size, callback, name, params, player_process):
    from .decoder import OnlineDecoder
    from .source import import_mne_lsl

    import_mne_lsl()
    name = name or f"skeegvid-replay-{uuid.uuid4().hex[:8]}"
    has_markers = len(raw.annotations) > 0
    params = {"timeout": 1.5, "stall_warning": 1.5, "record": True} | params
    from .player import player

    with player(raw, chunk_size, name, has_markers, player_process) as played:
        decoder = OnlineDecoder(
            estimator,
            name,
            marker_stream=f"{name}-annotations" if has_markers else None,
            callback=callback,
            **params,
        )
        try:
            played.go()  # the decoder is connected: nothing is played before it listens
            decoder.run(max_samples=raw.n_times)
        finally:
            decoder.close()  # the inlets go first: the player's end is no broken stream
    return decoder, decoder.stop_reason


def _result(decoder, duration: float, wall: float, stop_reason) -> ReplayResult:
    windows = [d for d in decoder.history if d.kind == "window"]
    trials = [d for d in decoder.history if d.kind == "trial"]
    accs = []
    for items in (windows, trials):
        acc = RunningAccuracy()
        for d in items:
            acc.update(d)
        accs.append(acc.value)
    compute = float(decoder.compute_s_)
    return ReplayResult(
        windows=windows,
        trials=trials,
        window_accuracy=accs[0],
        trial_accuracy=accs[1],
        latency=latency_summary(windows, "latency"),
        lag=latency_summary(windows, "lag"),
        duration_s=float(duration),
        wall_s=float(wall),
        compute_s=compute,
        realtime_factor=float(duration / compute) if compute > 0 else float("inf"),
        n_dropped=int(decoder.n_dropped_),
        stop_reason=stop_reason,
        decoder=decoder,
    )


def offline_reference(decoder, windows, data: np.ndarray | None = None) -> np.ndarray:
    """Probabilities of the same windows, decoded offline with the same causal filter.

    The whole recording goes through a fresh copy of the decoder's
    :class:`~skeegvid.online.CausalPreprocessor` in one call; each segment's
    windows (as the online decoder cut them) become one trial, and the
    estimator's own ``decision_function_windows`` decodes every trial in one
    batch (the offline path: every window of a history re-encoded).

    Parameters
    ----------
    decoder : OnlineDecoder
        The decoder that produced ``windows``.
    windows : list of WindowDecision
    data : ndarray of shape (n_chans, n_samples), optional
        The raw samples it was given, from the first one; default: what it
        recorded (``record=True``).

    Returns
    -------
    ndarray of shape (n_windows, n_classes)
        In the order of ``windows``.
    """
    if data is None:
        data = decoder.recorded()
    pre = copy.deepcopy(decoder.preprocessor)
    x = pre.transform(np.asarray(data, dtype=np.float64) * decoder.unit_scale)
    size = decoder.window_size
    segments: dict[int, list] = {}
    for d in windows:
        segments.setdefault(d.segment, []).append(d)
    trials, order = [], []
    for seg in segments.values():
        seg = sorted(seg, key=lambda d: d.position)
        first = seg[0].start - seg[0].position * size
        if [d.position for d in seg] != list(range(len(seg))):
            raise ValueError("offline_reference needs every window of a segment from its first.")
        trials.append(x[:, first : first + len(seg) * size])
        order += [d.index for d in seg]
    logits = decoder.estimator.decision_function_windows(trials)
    proba = softmax(logits, axis=1)
    pos = {index: i for i, index in enumerate(order)}
    return proba[[pos[d.index] for d in windows]]

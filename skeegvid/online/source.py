"""LSL input for :class:`~skeegvid.online.OnlineDecoder`, through mne-lsl.

mne-lsl (``pip install "skeegvid[online]"``) is a maintained LSL client for
MNE that ships liblsl in its wheel. A stream given by name is opened with
:class:`mne_lsl.stream.StreamLSL` without a background thread: the decoder's
loop pulls the inlet itself, so a decision is never waiting on another
thread. A :class:`~mne_lsl.stream.StreamLSL` you connected yourself (with or
without its acquisition thread) is read as it is and left open.

New samples are counted (the stream's ``n_new_samples``), not found by their
timestamps, which a device may repeat or round; a stream with its own
acquisition thread is read under its lock, so a sample is neither read twice
nor missed. When the decoder fell so far behind that the buffer overflowed,
the loss is reported: counted as dropped on the first read, and afterwards
seen as a gap in the timestamps. The loop over a source is in :mod:`.loop`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ChannelMismatchError", "LSLSource", "import_mne_lsl", "quiet_liblsl"]

#: Processing flags of the inlets skeegvid opens: clock synchronisation only.
PROCESSING_FLAGS = ("clocksync",)


class ChannelMismatchError(ValueError):
    """The stream's channels cannot be matched to the model's."""


def import_mne_lsl():
    """Import mne-lsl, or say how to install it."""
    try:
        import mne_lsl
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError(
            'Online decoding needs mne-lsl: pip install "skeegvid[online]" (or pip install '
            "mne-lsl)."
        ) from err
    return mne_lsl


#: liblsl's configuration for skeegvid's own processes: warnings and errors only
#: (its default prints INFO lines on every start).
_LIBLSL_CONFIG = "[log]\nlevel = -1\n"


def quiet_liblsl() -> bool:
    """Keep liblsl to warnings and errors, unless the user configured it.

    Only for skeegvid's own processes (the command line, the replay player):
    it must run before liblsl's first use, and is skipped when an
    ``LSLAPICFG`` variable or an ``lsl_api.cfg`` file holds the user's settings.

    Returns
    -------
    bool
        Whether the level was set.
    """
    import os
    from pathlib import Path

    places = [Path("lsl_api.cfg"), Path.home() / "lsl_api" / "lsl_api.cfg"]
    places.append(Path("/etc/lsl_api/lsl_api.cfg"))
    if os.environ.get("LSLAPICFG") or any(p.is_file() for p in places):
        return False
    try:
        from mne_lsl.lsl import set_config_content

        set_config_content(_LIBLSL_CONFIG)
    except Exception:  # mne-lsl missing, or a liblsl older than 1.17.7
        return False
    return True


def _connect(stream, bufsize: float, timeout: float, what: str):
    """Return ``(StreamLSL, owned)`` for a stream object or an LSL name."""
    import_mne_lsl()
    from mne_lsl.stream import StreamLSL

    if isinstance(stream, str):
        obj = StreamLSL(bufsize, name=stream)
        try:
            obj.connect(
                acquisition_delay=None, processing_flags=list(PROCESSING_FLAGS), timeout=timeout
            )
        except RuntimeError as err:
            raise RuntimeError(
                f"Could not connect to the {what} LSL stream {stream!r} within {timeout:g} s "
                f"({err}). Is it running? List the streams with mne_lsl.lsl.resolve_streams()."
            ) from err
        return obj, True
    if not isinstance(stream, StreamLSL):
        raise TypeError(f"stream must be a mne_lsl.stream.StreamLSL or a name, got {stream!r}.")
    if not stream.connected:
        stream.connect(
            acquisition_delay=None, processing_flags=list(PROCESSING_FLAGS), timeout=timeout
        )
        return stream, True
    return stream, False


class _Reader:
    """Reads the samples a StreamLSL received since the last read, by count.

    New samples are the last ``n_new_samples`` of the stream's buffer: position
    is tracked by sample count, never by matching the last timestamp (constant
    or rounded timestamps repeat). ``n_lost`` says how many new samples the
    buffer could not hold (the decoder fell behind; 0 when none).
    """

    def __init__(self, stream, picks=None):
        self.stream = stream
        self.manual = getattr(stream, "_acquisition_delay", 0) is None
        self.picks = None if picks is None else list(int(p) for p in picks)
        self.n_lost = 0

    def _take(self) -> tuple[int, np.ndarray, np.ndarray]:
        stream = self.stream
        lock = getattr(stream, "_lock", None)
        if not self.manual and lock is not None and hasattr(stream, "_n_new_samples"):
            # The acquisition thread adds samples at any time: read the count and
            # the buffer under its lock, or samples arriving between the two are lost.
            with lock:
                n_new, stream._n_new_samples = stream._n_new_samples, 0
                buf, ts = stream._buffer, stream._timestamps
            data = buf.T if self.picks is None else buf[:, self.picks].T
            return n_new, data, ts
        if self.manual:
            stream.acquire()
        n_new = stream.n_new_samples
        if not n_new:
            return 0, None, None
        data, ts = stream.get_data(picks=self.picks, exclude=())
        return n_new, data, ts

    def read(self) -> tuple[np.ndarray, np.ndarray] | None:
        n_new, data, ts = self._take()
        self.n_lost = 0
        if not n_new:
            return None
        self.n_lost = max(0, n_new - ts.size)
        first = ts.size - min(n_new, ts.size)
        return np.array(data[:, first:]), np.array(ts[first:])


class LSLSource:
    """An EEG stream (and optionally its marker stream) matched to a model.

    Parameters
    ----------
    stream : StreamLSL or str
    marker_stream : StreamLSL, str, None or "auto"
    n_chans : int
        Channels the model takes.
    ch_names : list of str, optional
        The model's channel names (known when it was fitted on Epochs).
    sfreq : float, optional
        The model's sampling rate; the stream must match it.
    picks : list of str or int, optional
    bufsize, timeout : float

    Raises
    ------
    ChannelMismatchError
        If the stream's channels cannot be matched to the model's.
    ValueError
        If the sampling rates differ.
    """

    def __init__(
        self,
        stream,
        *,
        marker_stream="auto",
        n_chans: int,
        ch_names=None,
        sfreq=None,
        picks=None,
        bufsize: float = 10.0,
        timeout: float = 5.0,
    ):
        self.stream, self._owned = _connect(stream, bufsize, timeout, "EEG")
        self._bufsize, self._timeout = bufsize, timeout
        self._uid = _uid(self.stream)
        self.markers = None
        self._owned_markers = False
        try:
            self.sfreq = float(self.stream.info["sfreq"])
            if self.sfreq <= 0:
                raise ValueError(
                    f"Stream {self.stream.name!r} has an irregular rate; an EEG "
                    "stream needs a nominal sampling rate."
                )
            if sfreq is not None and not np.isclose(self.sfreq, sfreq):
                raise ValueError(
                    f"Stream {self.stream.name!r} runs at {self.sfreq:g} Hz but the model was "
                    f"fitted at {sfreq:g} Hz; resample the stream or fit at its rate."
                )
            self.picks = _match_channels(
                self.stream.ch_names, n_chans, ch_names, picks, self.stream.name
            )
            self.reader = _Reader(self.stream, self.picks)
            self._connect_markers(marker_stream, timeout)
        except Exception:
            self.close()
            raise
        from mne_lsl.lsl import local_clock

        self.clock = local_clock

    def _connect_markers(self, marker_stream, timeout: float) -> None:
        if marker_stream is None:
            return
        if marker_stream == "auto":
            from mne_lsl.lsl import resolve_streams

            name = f"{self.stream.name}-annotations"
            if not resolve_streams(timeout=min(timeout, 1.0), name=name):
                return
            marker_stream = name
        if isinstance(marker_stream, str):
            from mne_lsl.stream import StreamLSL

            obj = StreamLSL(1000, name=marker_stream)
            obj.connect(
                acquisition_delay=None, processing_flags=list(PROCESSING_FLAGS), timeout=timeout
            )
            self.markers, self._owned_markers = obj, True
        else:
            self.markers, self._owned_markers = _connect(marker_stream, 1000, timeout, "marker")
        self._marker_reader = _Reader(self.markers)

    def restarted(self) -> bool:
        """Whether the outlet was restarted: its name and source id now have another uid.

        liblsl's own recovery of a restarted outlet sometimes never comes (seen
        on a loaded machine); for a stream this source opened, the decoder's
        loop then reconnects (:meth:`reconnect`).
        """
        if not self._owned or self._uid is None:
            return False
        from mne_lsl.lsl import resolve_streams

        try:
            found = resolve_streams(
                timeout=0.3, name=self.stream.name, source_id=self.stream.source_id
            )
        except Exception:  # a half-torn-down stream: nothing to say
            return False
        new = [info.uid for info in found if info.uid != self._uid]
        if new and self.reader.manual:
            self.stream.acquire()  # liblsl recovered after all? then keep its inlet
            if self.stream.n_new_samples:
                self._uid = new[0]
                return False
        return bool(new)

    def reconnect(self) -> None:
        """Open a new inlet on the (restarted) stream of the same name and source id.

        Raises
        ------
        ChannelMismatchError
            If the restarted stream has other channels.
        """
        from mne_lsl.stream import StreamLSL

        name, source_id, names = self.stream.name, self.stream.source_id, self.stream.ch_names
        try:
            self.stream.disconnect()
        except Exception:  # already gone
            pass
        obj = StreamLSL(self._bufsize, name=name, source_id=source_id)
        obj.connect(
            acquisition_delay=None, processing_flags=list(PROCESSING_FLAGS), timeout=self._timeout
        )
        self.stream, self._uid = obj, _uid(obj)
        if list(obj.ch_names) != list(names):
            raise ChannelMismatchError(
                f"Stream {name!r} restarted with channels {obj.ch_names}, not {names}."
            )
        self.reader = _Reader(obj, self.picks)

    @property
    def connected(self) -> bool:
        """Whether the EEG stream is still connected."""
        try:
            return bool(self.stream.connected)
        except Exception:  # mne-lsl asserts on a half-torn-down stream
            return False

    def pull(self):
        """``(data, timestamps)`` of the new EEG samples (None if none) and the new markers."""
        markers = []
        if self.markers is not None:
            got = self._marker_reader.read()
            if got is not None:
                names = self.markers.ch_names
                for row, ts in zip(got[0].T, got[1]):
                    for j in np.flatnonzero(row):
                        markers.append((names[j], float(ts)))
        return self.reader.read(), markers

    def close(self) -> None:
        """Disconnect the streams this source connected."""
        for stream, owned in (
            (self.stream, self._owned),
            (self.markers, getattr(self, "_owned_markers", False)),
        ):
            if stream is not None and owned:
                _destroy_inlet(stream)
                try:
                    stream.disconnect()
                except Exception:  # already gone
                    pass
        self._owned = self._owned_markers = False


def _destroy_inlet(stream) -> None:
    """Destroy a StreamLSL's inlet without ``close_stream`` first.

    mne-lsl closes the stream, then destroys the inlet: liblsl's receiver
    thread can see the closed socket first and log "ERR| Stream transmission
    broke off ... re-connecting" at a normal end. Destroyed directly, the
    inlet shuts its receiver down first (the later ``disconnect`` skips it).
    """
    try:
        from mne_lsl.lsl.load_liblsl import lib

        inlet = stream._inlet
        with inlet._lock:
            obj, inlet._obj = inlet._obj, None
        lib.lsl_destroy_inlet(obj)
    except Exception:  # another mne-lsl layout: its own disconnect does it
        pass


def _uid(stream) -> str | None:
    try:
        return stream.sinfo.uid
    except Exception:  # no stream info (a stream object of another kind)
        return None


def _match_channels(stream_names, n_chans: int, ch_names, picks, name) -> list[int]:
    names = list(stream_names)
    if picks is not None:
        idx = [names.index(p) if isinstance(p, str) and p in names else p for p in picks]
        bad = [p for p in idx if not isinstance(p, int | np.integer) or not 0 <= p < len(names)]
        if bad:
            raise ChannelMismatchError(
                f"picks {bad} are not channels of stream {name!r} ({names})."
            )
        if len(idx) != n_chans:
            raise ChannelMismatchError(
                f"picks select {len(idx)} channels; the model takes {n_chans}."
            )
        return [int(i) for i in idx]
    if ch_names is not None and all(c in names for c in ch_names):
        return [names.index(c) for c in ch_names]
    if len(names) == n_chans:
        return list(range(n_chans))
    known = f" ({', '.join(ch_names)})" if ch_names is not None else ""
    raise ChannelMismatchError(
        f"Stream {name!r} has {len(names)} channels ({', '.join(names)}) but the model was "
        f"fitted on {n_chans}{known}. Pass picks=[...] (CLI: --picks) with the stream's "
        "channels in the model's order."
    )

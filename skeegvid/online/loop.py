"""The decoder's loop over its LSL source: pull, push, and the stream's stalls and stops.

Used by :meth:`~skeegvid.online.OnlineDecoder.decisions`. A stall is
reported, then its end; a stream silent for ``timeout`` seconds, or
disconnected, ends the loop (``stop_reason``); an outlet restarted under the
same name and source id is reconnected when liblsl's own recovery does not
come; open trials are decided at the end.
"""

from __future__ import annotations

import time
import warnings

from .results import OnlineWarning
from .source import ChannelMismatchError

__all__ = ["poll_stream"]


def poll_stream(decoder, *, duration=None, max_samples=None, poll_interval: float = 0.001):
    """The decoder's loop over its LSL source (see :meth:`OnlineDecoder.decisions`)."""
    source = decoder.source
    began = last_data = time.monotonic()
    stalled = False
    n_received, checked = 0, began
    decoder.stop_reason = None
    while True:
        now = time.monotonic()
        if duration is not None and now - began >= duration:
            decoder.stop_reason = f"duration of {duration:g} s reached"
            break
        if max_samples is not None and n_received >= max_samples:
            decoder.stop_reason = f"all {max_samples} samples received"
            break
        if not source.connected:
            decoder.stop_reason = "the stream was disconnected"
            warnings.warn(
                f"Stream {source.stream!r}: disconnected; decoding stops.",
                OnlineWarning,
                stacklevel=3,
            )
            break
        if decoder.stop_reason is not None:  # set by a failed reconnection
            break
        chunk, markers = source.pull()
        for description, ts in markers:
            decoder.add_marker(description, ts)
        if chunk is None:
            idle = now - last_data
            if idle >= decoder.timeout:
                decoder.stop_reason = f"no samples for {decoder.timeout:g} s: the stream stopped"
                warnings.warn(
                    f"Stream {source.stream.name!r} sent no samples for "
                    f"{decoder.timeout:g} s; decoding stops after {n_received} samples.",
                    OnlineWarning,
                    stacklevel=3,
                )
                break
            if idle >= decoder.stall_warning and now - checked >= 1.0:
                checked = now
                if _reconnect(decoder, source):
                    continue
            if idle >= decoder.stall_warning and not stalled:
                stalled = True
                warnings.warn(
                    f"Stream {source.stream.name!r} sent no samples for {idle:.1f} s "
                    f"(delayed?); waiting up to timeout={decoder.timeout:g} s.",
                    OnlineWarning,
                    stacklevel=3,
                )
            time.sleep(poll_interval)
            continue
        if stalled:
            warnings.warn(
                f"Stream {source.stream.name!r} resumed after {now - last_data:.1f} s; "
                "the late windows are decided now (see their lag).",
                OnlineWarning,
                stacklevel=3,
            )
            stalled = False
        last_data = now
        data, ts = chunk
        lost = source.reader.n_lost
        if lost:
            first = decoder._last_ts is None
            if first:  # no earlier timestamp: the gap check cannot count them
                decoder.n_dropped_ += lost
            warnings.warn(
                f"Stream {source.stream.name!r}: {lost + data.shape[1]} new samples but its "
                f"buffer held {data.shape[1]}: {lost} were lost "
                + ("before the first read" if first else "(the decoder fell behind)")
                + "; raise bufsize, or start decoding sooner.",
                OnlineWarning,
                stacklevel=3,
            )
        n_received += data.shape[1]
        yield from decoder.push(data, ts)
    yield from decoder.flush()


def _reconnect(decoder, source) -> bool:
    """Reconnect to a restarted outlet (see :meth:`LSLSource.restarted`); True if done."""
    if not source.restarted():
        return False
    decoder.faults_["reconnect"] += 1
    warnings.warn(
        f"Stream {source.stream.name!r} was restarted (a new outlet with the same source "
        "id): reconnecting; the hole in its timestamps restarts the filters.",
        OnlineWarning,
        stacklevel=4,
    )
    try:
        source.reconnect()
    except (RuntimeError, ChannelMismatchError) as err:
        decoder.stop_reason = f"the restarted stream could not be used: {err}"
        warnings.warn(f"{decoder.stop_reason}; decoding stops.", OnlineWarning, stacklevel=4)
    return True

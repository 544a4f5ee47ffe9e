"""The replay player: :class:`mne_lsl.player.PlayerLSL` on localhost, started when heard.

Used by :func:`~skeegvid.online.replay`, in a thread of this process or in a
child process (``python -m skeegvid.online.player FILE NAME CHUNK``).
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager

__all__ = ["player", "player_class"]


def player_class():
    """:class:`mne_lsl.player.PlayerLSL` that waits for its listeners and ends cleanly.

    PlayerLSL streams from ``start()`` and deletes its outlets with the last
    chunk: a decoder still connecting misses the first trials, and one still
    reading loses the last chunks (liblsl logs "Stream transmission broke
    off"). This one opens its outlets at ``start()``, streams from ``go()``
    once every outlet has a consumer, and keeps the outlets until ``close()``.
    """
    from mne_lsl.lsl import StreamOutlet, local_clock
    from mne_lsl.player import PlayerLSL

    class _Player(PlayerLSL):
        def start(self):
            super(PlayerLSL, self).start()  # the executor only
            self._outlet = StreamOutlet(self._sinfo, self._chunk_size)
            self._outlet_annotations = (
                StreamOutlet(self._sinfo_annotations, 1) if self._annotations else None
            )
            self._kept = [o for o in (self._outlet, self._outlet_annotations) if o is not None]
            self._streaming_delay = self.chunk_size / self.info["sfreq"]
            return self

        def go(self, timeout: float = 60.0):
            for outlet in self._kept:
                outlet.wait_for_consumers(timeout)
            self._target_timestamp = local_clock()
            self._executor.submit(self._stream)
            return self

        def _del_outlets(self):
            pass  # kept until close(), so that the last chunks reach the listeners

        def close(self):
            if self.running:
                self.stop()
            for outlet in getattr(self, "_kept", []):
                outlet._del()
            self._kept = []

    return _Player


@contextmanager
def player(raw, chunk_size: int, name: str, annotations: bool, child: bool):
    """A player on localhost, in this process (a thread) or in a child process.

    Yields an object whose ``go()`` starts the stream (call it once the decoder
    is connected); leaving the block ends the player after the decoder.
    """
    if not child:
        with warnings.catch_warnings():
            # mne-lsl warns when the last chunk is empty; harmless for a replay.
            warnings.filterwarnings("ignore", message=".*End of file", category=RuntimeWarning)
            player = player_class()(
                raw, chunk_size=chunk_size, n_repeat=1, name=name, annotations=annotations
            ).start()
            try:
                yield player
            finally:
                player.close()
        return
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory(prefix="skeegvid-replay-") as tmp:
        fname = str(Path(tmp) / "replay_raw.fif")
        raw.save(fname, verbose=False)
        args = [sys.executable, "-m", "skeegvid.online.player", fname, name, str(chunk_size)]
        proc = subprocess.Popen(
            args + (["annotations"] if annotations else []),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        try:
            for line in proc.stdout:  # the child prints "ready" once its outlets exist
                if line.strip() == "ready":
                    break
            else:
                raise RuntimeError("The replay player process did not start.")
            yield _ChildPlayer(proc)
        finally:
            try:
                proc.stdin.close()  # end of the replay: the child closes its outlets
                proc.wait(timeout=5)
            except (subprocess.TimeoutExpired, OSError):
                proc.kill()
                proc.wait()


class _ChildPlayer:
    """The parent's handle on a player process: ``go()`` starts its stream."""

    def __init__(self, proc):
        self.proc = proc

    def go(self) -> None:
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()


def _player_main(argv) -> None:  # pragma: no cover - runs in the child process
    """``python -m skeegvid.online.player FILE NAME CHUNK [annotations]``: play FILE once.

    Prints "ready" once its outlets exist, streams on a "go" line on stdin,
    and closes its outlets when stdin closes (after the decoder disconnected).
    """
    from .source import quiet_liblsl

    quiet_liblsl()
    warnings.filterwarnings("ignore", message=".*End of file", category=RuntimeWarning)
    import sys

    import mne

    mne.set_log_level("WARNING")
    fname, name, chunk = argv[0], argv[1], int(argv[2])
    player = player_class()(
        fname, chunk_size=chunk, n_repeat=1, name=name, annotations="annotations" in argv[3:]
    ).start()
    print("ready", flush=True)
    try:
        for line in sys.stdin:
            if line.strip() == "go":
                player.go()
        # stdin closed: the parent is done
    finally:
        player.close()


if __name__ == "__main__":  # pragma: no cover
    import sys

    _player_main(sys.argv[1:])

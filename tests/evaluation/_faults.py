"""Faults injected into benchmark fits running in worker processes (importable there)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from skorch.callbacks import Callback


class KillOnce(Callback):
    """Kill the process that runs the fit at epoch ``epoch``, once: while ``marker`` exists.

    The first fit to reach the epoch removes the marker and dies (SIGKILL: no
    clean-up, as when a machine is pre-empted); every later fit trains on.
    """

    def __init__(self, marker: str, epoch: int = 2):
        self.marker = marker
        self.epoch = epoch

    def on_epoch_end(self, net, **kwargs):  # noqa: D102
        if len(net.history) != self.epoch:
            return
        try:
            Path(self.marker).unlink()
        except FileNotFoundError:
            return
        os.kill(os.getpid(), signal.SIGKILL)


class CtrlCOnce(KillOnce):
    """Send Ctrl-C (SIGINT) to this process at epoch ``epoch``, once (while ``marker`` exists)."""

    def on_epoch_end(self, net, **kwargs):  # noqa: D102
        if len(net.history) != self.epoch or not Path(self.marker).exists():
            return
        Path(self.marker).unlink()
        os.kill(os.getpid(), signal.SIGINT)

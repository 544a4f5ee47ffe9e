"""Progress a user can follow: one line per epoch with elapsed time and an estimate.

:class:`EpochProgress` is a skorch callback; pass it through the
``callbacks=`` parameter of :class:`~skeegvid.TLPPretrainer` or
:class:`~skeegvid.EEGVIDClassifier`::

    TLPPretrainer("EEGNet", callbacks=[EpochProgress("Stage 1")])

It prints, for example::

    Stage 1  up to 40 epochs (early stopping may end it sooner: patience 10)
    Stage 1  epoch  7/40  train 0.512  valid 0.498  12.3 s elapsed, ~41 s left

:class:`EpochTable` is the table an estimator prints with ``verbose=1``:
skorch's :class:`~skorch.callbacks.PrintLog` cut down to the columns a reader
follows (the losses, the score that selects the epoch, the accuracy and the
epoch time), coloured only on a terminal.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from typing import TextIO

from skorch.callbacks import Callback, EarlyStopping, PrintLog

__all__ = ["EpochProgress", "EpochTable", "format_seconds"]

#: The columns :class:`EpochTable` prints, in this order, when the history has them.
TABLE_COLUMNS: tuple[str, ...] = (
    "epoch",
    "train_loss",
    "valid_loss",
    "valid_selection",
    "valid_acc",
    "dur",
)


def format_seconds(seconds: float) -> str:
    """Format a duration for a progress line (``"12.3 s"``, ``"2 min 05 s"``).

    Parameters
    ----------
    seconds : float

    Returns
    -------
    str
    """
    seconds = max(float(seconds), 0.0)
    if seconds < 59.95:
        return f"{seconds:.1f} s"
    minutes, rest = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {rest:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def _label(key: str) -> str:
    """``"train_loss"`` -> ``"train"``, ``"valid_acc"`` -> ``"valid acc"``."""
    prefix, _, term = key.partition("_")
    return prefix if term == "loss" else key.replace("_", " ")


class EpochProgress(Callback):
    """Print one line per epoch: scores, elapsed time and the time left.

    The estimate is the mean epoch time so far times the epochs left before
    ``max_epochs``; when the net has an early-stopping callback, training may
    end sooner, which the first line says.

    Parameters
    ----------
    name : str, default="training"
        Label at the start of each line, e.g. ``"Stage 1"``.
    keys : sequence of str, default=("train_loss", "valid_loss")
        History columns to print (missing ones are skipped); columns ending
        in ``acc`` are printed as percentages.
    stream : file-like, optional
        Where to write; ``None`` (default) means ``sys.stdout`` at the time of
        writing. Keep ``None`` for an estimator you want to clone or pickle:
        open files cannot be copied.
    verbose : int, default=1
        ``0`` prints nothing.

    Attributes
    ----------
    n_printed_ : int
        Epochs printed in the current fit.
    """

    def __init__(
        self,
        name: str = "training",
        keys: Sequence[str] = ("train_loss", "valid_loss"),
        stream: TextIO | None = None,
        verbose: int = 1,
    ):
        self.name = name
        self.keys = keys
        self.stream = stream
        self.verbose = verbose

    # -- helpers -------------------------------------------------------------------
    def _write(self, line: str) -> None:
        if not self.verbose:
            return
        stream = self.stream if self.stream is not None else sys.stdout
        stream.write(line + "\n")
        stream.flush()

    @staticmethod
    def _early_stopping(net) -> EarlyStopping | None:
        for _, callback in getattr(net, "callbacks_", []):
            if isinstance(callback, EarlyStopping):
                return callback
        return None

    def _epoch_line(self, net, row: dict) -> str:
        epoch = int(row.get("epoch", self.n_printed_ + 1))
        total = max(int(self.max_epochs_), epoch)
        width = len(str(total))
        parts = [f"{self.name}  epoch {epoch:>{width}}/{total}"]
        for key in self.keys:
            value = row.get(key)
            if isinstance(value, int | float) and not isinstance(value, bool):
                shown = f"{100 * value:.1f} %" if key.endswith("acc") else f"{value:.3f}"
                parts.append(f"{_label(key)} {shown}")
        elapsed = time.perf_counter() - self.t_start_
        done = epoch - self.first_epoch_ + 1
        left = (elapsed / max(done, 1)) * (total - epoch)
        timing = f"{format_seconds(elapsed)} elapsed"
        if total > epoch:
            timing += f", ~{format_seconds(left)} left"
        parts.append(timing)
        return "  ".join(parts)

    # -- skorch hooks ----------------------------------------------------------------
    def initialize(self):  # noqa: D102
        self.n_printed_ = 0
        return self

    def on_train_begin(self, net, X=None, y=None, **kwargs):  # noqa: D102
        self.t_start_ = time.perf_counter()
        self.n_printed_ = 0
        self.first_epoch_ = len(net.history) + 1
        self.max_epochs_ = len(net.history) + int(net.max_epochs)
        stopper = self._early_stopping(net)
        note = (
            f" (early stopping may end it sooner: patience {stopper.patience})"
            if stopper is not None
            else ""
        )
        self._write(f"{self.name}  up to {net.max_epochs} epochs{note}")

    def on_epoch_end(self, net, dataset_train=None, dataset_valid=None, **kwargs):  # noqa: D102
        self._write(self._epoch_line(net, net.history[-1]))
        self.n_printed_ += 1

    def on_train_end(self, net, X=None, y=None, **kwargs):  # noqa: D102
        n_epochs = len(net.history) - self.first_epoch_ + 1
        if n_epochs > self.n_printed_ and len(net.history):
            # Early stopping interrupts the epoch before this callback sees it.
            self._write(self._epoch_line(net, net.history[-1]))
            self.n_printed_ += 1
        elapsed = format_seconds(time.perf_counter() - self.t_start_)
        last = len(net.history)
        if last < self.max_epochs_:
            end = f"stopped early after epoch {last}/{self.max_epochs_}"
        else:
            end = f"done, {n_epochs} epochs"
        self._write(f"{self.name}  {end} in {elapsed}{self._best(net)}")

    def _best(self, net) -> str:
        """``"; best <monitor> at epoch N (restored)"``, or ``""`` without validation."""
        stopper = self._early_stopping(net)
        if stopper is not None and getattr(stopper, "best_epoch_", None) is not None:
            restored = " (restored)" if stopper.load_best else ""
            monitor = stopper.monitor.replace("_", " ")
            return f"; best {monitor} at epoch {stopper.best_epoch_}{restored}"
        try:
            rows = net.history[:, ("epoch", "valid_loss_best")]
        except (KeyError, IndexError):
            return ""
        best = [epoch for epoch, flag in rows if flag]
        return f"; best valid loss at epoch {best[-1]}" if best else ""


def _use_colour(stream) -> bool:
    """Colour only on a terminal, and never when ``NO_COLOR`` is set (no-color.org)."""
    if os.environ.get("NO_COLOR"):
        return False
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:  # a closed stream
        return False


class EpochTable(PrintLog):
    """Skorch's epoch table, narrowed to :data:`TABLE_COLUMNS` and coloured only on a terminal.

    Skorch's own table prints every history column: in Stage 1 that is 13 or
    more (each loss term for training and validation), over 250 characters
    wide, with ANSI colour codes even in a file. This one prints the epoch,
    the training and validation losses, the validation selection score
    (Stage 1: the score that chooses the restored epoch), the validation
    accuracy (Stage 2) and the epoch's duration. The best value so far of
    each column is coloured on a terminal and marked ``*`` elsewhere.

    Parameters
    ----------
    columns : sequence of str, default=TABLE_COLUMNS
        History columns to print, in order (missing ones are skipped).
    floatfmt : str, default=".4f"
        Number format of the values.
    """

    def __init__(self, columns: Sequence[str] = TABLE_COLUMNS, floatfmt: str = ".4f"):
        super().__init__(floatfmt=floatfmt)
        self.columns = columns

    def _sorted_keys(self, keys):
        return [key for key in self.columns if key in keys]

    def on_epoch_end(self, net, **kwargs):
        """Print the epoch's row (and the header, the first time).

        Parameters
        ----------
        net : skorch.NeuralNet
            The network being trained.
        **kwargs
            skorch's callback arguments (unused).
        """
        self._history = net.history  # private: not training state, never checkpointed
        self.colour_ = _use_colour(sys.stdout)
        super().on_epoch_end(net, **kwargs)

    def _is_best(self, row, key) -> bool:
        if f"{key}_best" in row:
            return bool(row[f"{key}_best"])
        if key in ("epoch", "dur") or not isinstance(row.get(key), int | float):
            return False
        values = [r[key] for r in self._history if isinstance(r.get(key), int | float)]
        best = max(values) if key.endswith("acc") else min(values)
        return row[key] == best

    def format_row(self, row, key, color):
        """Format one value: the number format, and the best-so-far mark.

        Parameters
        ----------
        row : dict
            The epoch's history row.
        key : str
            The column.
        color : str
            The ANSI colour skorch assigned to the column.

        Returns
        -------
        str
        """
        value = row[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            return super().format_row(row, key, color)
        text = f"{value}" if isinstance(value, int) else f"{value:{self.floatfmt}}"
        if key == "epoch":
            return text
        best = self._is_best(row, key)
        if getattr(self, "colour_", False):
            return f"{color}{text}\033[0m" if best else text
        return f"{text}*" if best else f"{text} "

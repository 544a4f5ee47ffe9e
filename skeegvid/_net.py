"""The skorch layer: one ``NeuralNet`` for event-batched contexts.

Training loops, early stopping, history, progress output and checkpoints
are skorch's; what is new here is only that a batch is a
:class:`~skeegvid.nn.data.ContextBatch` and that the criterion returns a
dict of loss terms, each of which is logged.
"""

from __future__ import annotations

from skorch import NeuralNet
from skorch.callbacks import EarlyStopping, PassthroughScoring

from .callbacks import EMAUpdate, SelectionScore
from .progress import EpochTable

__all__ = ["ContextNet", "make_callbacks"]


class ContextNet(NeuralNet):
    """``NeuralNet`` whose batches are ``ContextBatch`` objects.

    The criterion returns a dict; ``"loss"`` is optimised and the other
    entries are recorded per batch as ``train_<name>`` / ``valid_<name>``
    (averaged per epoch by :class:`skorch.callbacks.PassthroughScoring`).
    """

    def get_default_callbacks(self):
        """Skorch's defaults, with :class:`~skeegvid.progress.EpochTable` as the epoch table."""
        return [
            (name, EpochTable() if name == "print_log" else callback)
            for name, callback in super().get_default_callbacks()
        ]

    def infer(self, x, **fit_params):
        """Move the batch to the device and run the module."""
        return self.module_(x.to(self.device), **fit_params)

    def get_loss(self, y_pred, y_true, X=None, training=False):
        """Return the total loss and log every term of the criterion."""
        y_true = y_true.to(self.device)
        terms = self.criterion_(y_pred, y_true)
        prefix = "train" if training else "valid"
        for name, value in terms.items():
            if name != "loss":
                self.history.record_batch(f"{prefix}_{name}", float(value))
        return terms["loss"]


def make_callbacks(
    terms: list[str],
    *,
    patience: int,
    has_valid: bool,
    decay: float | None,
    extra=None,
    selection=None,
    monitor: str = "valid_loss",
) -> list:
    """Callbacks shared by both stages: EMA, per-term scores, early stopping.

    ``selection``: a ``score(terms) -> float`` (lower is better). When given,
    each epoch also records ``<prefix>_selection`` for the training and
    validation events. ``monitor`` is what early stopping watches
    (``"valid_selection"`` to select by that score).
    """
    callbacks: list = []
    if decay is not None:
        callbacks.append(("ema", EMAUpdate(decay)))
    prefixes = ["train", "valid"] if has_valid else ["train"]
    for prefix in prefixes:
        for term in terms:
            name = f"{prefix}_{term}"
            callbacks.append(
                (
                    name,
                    PassthroughScoring(
                        name, on_train=(prefix == "train"), lower_is_better=not term.endswith("acc")
                    ),
                )
            )
    if selection is not None:
        for prefix in prefixes:
            callbacks.append((f"{prefix}_selection", SelectionScore(selection, terms, prefix)))
    elif monitor.endswith("_selection"):
        raise ValueError(f"monitor={monitor!r} needs a selection score.")
    if has_valid and patience is not None:
        callbacks.append(
            (
                "early_stopping",
                EarlyStopping(monitor=monitor, patience=patience, load_best=True),
            )
        )
    return callbacks + list(extra or [])

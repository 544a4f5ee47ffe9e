"""Training-curve figures mark the epoch each fit restored (issue 37, demo.png)."""

from __future__ import annotations

import numpy as np
from skorch.history import History

from skeegvid.plotting import plot_history


def _history(values: dict[str, list[float]]) -> History:
    history = History()
    for epoch in range(len(next(iter(values.values())))):
        history.new_epoch()
        history.record("epoch", epoch + 1)
        for key, column in values.items():
            history.record(key, column[epoch])
    return history


def _vlines(ax) -> dict[str, float]:
    """Legend label -> x of every vertical line in ``ax``."""
    out = {}
    for line in ax.get_lines():
        x = np.asarray(line.get_xdata(), dtype=float)
        if len(x) == 2 and x[0] == x[1]:
            out[line.get_label()] = float(x[0])
    return out


def test_restored_epoch_is_marked_for_each_fit():
    a = _history({"valid_loss": [3.0, 2.0, 2.5, 2.7], "train_loss": [3.0, 2.5, 2.0, 1.5]})
    b = _history({"valid_loss": [3.0, 2.8, 2.6], "train_loss": [3.0, 2.0, 1.0]})
    fig = plot_history({"A": a, "B": b}, selected={"A": 2, "B": 3})
    ax = fig.axes[0]
    assert _vlines(ax) == {"A: restored epoch 2": 2.0, "B: restored epoch 3": 3.0}
    # a dot on each curve at the kept epoch, at that epoch's value
    dots = [
        (float(line.get_xdata()[0]), float(line.get_ydata()[0]))
        for line in ax.get_lines()
        if line.get_marker() == "o"
    ]
    assert sorted(dots) == [(2.0, 2.0), (2.0, 2.5), (3.0, 1.0), (3.0, 2.6)]
    labels = ax.get_legend_handles_labels()[1]
    assert "A: restored epoch 2" in labels and "B: restored epoch 3" in labels


def test_no_marks_without_selected():
    fig = plot_history({"A": _history({"valid_loss": [1.0, 0.5]})})
    assert _vlines(fig.axes[0]) == {}

"""Figures: training curves and grid posteriors.

Built on :class:`matplotlib.figure.Figure` directly: nothing here imports
pyplot or changes the matplotlib backend of the calling process, so the
functions work in scripts, notebooks and on headless machines alike.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_grid_posterior", "plot_history"]


def _new_axes(figsize):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def plot_history(
    histories: dict,
    keys=("train_loss", "valid_loss"),
    ax=None,
    *,
    chance: float | None = None,
    chance_label: str = "chance",
    ylabel: str = "loss",
    selected: dict | None = None,
):
    """Plot per-epoch curves of one or more skorch histories.

    Parameters
    ----------
    histories : dict
        Label -> ``skorch.History`` (e.g. ``{"Stage 1": ..., "Stage 2": ...}``).
    keys : sequence of str
        History columns to draw (missing ones are skipped).
    ax : matplotlib Axes, optional
        Axes to draw into; a new Figure is made when omitted.
    chance : float, optional
        Draw a dashed horizontal line at this value (e.g. ``ln K`` for a
        cross-entropy, ``1 / K`` for an accuracy over ``K`` classes).
    chance_label : str, default="chance"
        Legend entry of the chance line.
    ylabel : str, default="loss"
        Label of the y axis.
    selected : dict, optional
        Label -> the epoch whose weights the fit kept (e.g. an estimator's
        ``selected_epoch_``): a dotted vertical line in the colour of that
        label's first curve, and a dot on each of its curves at that epoch.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig, ax = _new_axes((6, 4))
    else:
        fig = ax.figure
    selected = selected or {}
    for label, history in histories.items():
        colour = None
        for key in keys:
            try:
                values = np.asarray(history[:, key], dtype=float)
            except KeyError:
                continue
            epochs = np.arange(1, len(values) + 1)
            (line,) = ax.plot(epochs, values, label=f"{label}: {key}")
            colour = colour or line.get_color()
            epoch = selected.get(label)
            if epoch is not None and 1 <= epoch <= len(values):
                ax.plot(epoch, values[epoch - 1], "o", color=line.get_color(), ms=5)
        epoch = selected.get(label)
        if epoch is not None and colour is not None:
            ax.axvline(
                epoch, color=colour, ls=":", lw=1.5, label=f"{label}: restored epoch {epoch}"
            )
    if chance is not None:
        ax.axhline(float(chance), color="0.35", ls="--", lw=1.2, label=chance_label)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("epoch")
    ax.set_ylabel(ylabel)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return fig


def plot_grid_posterior(posterior, grid_shape=(6, 8), *, true=None, ax=None, title=None):
    """Draw a posterior over grid cells as a heatmap (row ``i // M``, column ``i % M``).

    Parameters
    ----------
    posterior : array-like of shape (N * M,)
    grid_shape : (int, int)
    true : int, optional
        The true cell, outlined.
    ax : matplotlib Axes, optional
        Axes to draw into; a new Figure is made when omitted.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        The star marks the predicted cell (the argmax), the red box the true
        cell; a legend names both.
    """
    from matplotlib.patches import Rectangle

    n_rows, n_cols = grid_shape
    posterior = np.asarray(posterior, dtype=float)
    if posterior.shape != (n_rows * n_cols,):
        raise ValueError(
            f"posterior must have {n_rows * n_cols} values for a {n_rows}x{n_cols} grid; "
            f"got shape {posterior.shape}."
        )
    if ax is None:
        fig, ax = _new_axes((5.5, 4.5))
    else:
        fig = ax.figure
    image = ax.imshow(posterior.reshape(n_rows, n_cols), cmap="viridis")
    fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="p(cell)")
    best = int(np.argmax(posterior))
    ax.plot(
        best % n_cols,
        best // n_cols,
        marker="*",
        color="white",
        mec="black",
        mew=0.8,
        ms=14,
        ls="none",
        label="predicted cell (argmax)",
    )
    if true is not None:
        row, col = divmod(int(true), n_cols)
        ax.add_patch(
            Rectangle((col - 0.5, row - 0.5), 1, 1, fill=False, ec="red", lw=2.5, label="true cell")
        )
    ax.legend(
        loc="upper center",
        bbox_to_anchor=(0.5, -0.16),
        ncol=2,
        fontsize=8,
        frameon=False,
        handlelength=1.2,
    )
    ax.set_xticks(range(n_cols))
    ax.set_yticks(range(n_rows))
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    if title:
        ax.set_title(title)
    return fig

"""Figures: training curves and grid posteriors (matplotlib, no display needed)."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_grid_posterior", "plot_history"]


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in {"agg", "pdf", "svg", "ps"}:
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - a backend is already active
            pass
    import matplotlib.pyplot as plt

    return plt


def plot_history(histories: dict, keys=("train_loss", "valid_loss"), ax=None):
    """Plot per-epoch curves of one or more skorch histories.

    Parameters
    ----------
    histories : dict
        Label -> ``skorch.History`` (e.g. ``{"Stage 1": ..., "Stage 2": ...}``).
    keys : sequence of str
        History columns to draw.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 4))
    else:
        fig = ax.figure
    for label, history in histories.items():
        for key in keys:
            try:
                values = history[:, key]
            except KeyError:
                continue
            ax.plot(np.arange(1, len(values) + 1), values, label=f"{label}: {key}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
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
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    n_rows, n_cols = grid_shape
    posterior = np.asarray(posterior, dtype=float)
    if posterior.shape != (n_rows * n_cols,):
        raise ValueError(
            f"posterior must have {n_rows * n_cols} values for a {n_rows}x{n_cols} grid; "
            f"got shape {posterior.shape}."
        )
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 4))
    else:
        fig = ax.figure
    image = ax.imshow(posterior.reshape(n_rows, n_cols), cmap="viridis")
    fig.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="p(cell)")
    if true is not None:
        row, col = divmod(int(true), n_cols)
        ax.add_patch(plt.Rectangle((col - 0.5, row - 0.5), 1, 1, fill=False, ec="red", lw=2))
    best = int(np.argmax(posterior))
    ax.plot(best % n_cols, best // n_cols, "w*", ms=12)
    ax.set_xticks(range(n_cols))
    ax.set_yticks(range(n_rows))
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    if title:
        ax.set_title(title)
    return fig

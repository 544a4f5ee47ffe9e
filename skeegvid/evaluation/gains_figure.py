"""The report's figure: the paired Stage 1 change per backbone (``gains.png``).

:func:`gain_bars` gathers what is drawn, so that what the figure shows can be
tested without reading pixels; :func:`plot_gains` draws it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .results import full_seeds
from .study import study_gain

__all__ = ["gain_bars", "plot_gains"]


def gain_bars(pairs: pd.DataFrame) -> list[tuple[str, list[dict]]]:
    """Gather what :func:`plot_gains` draws: one panel per (dataset, protocol, budget).

    Parameters
    ----------
    pairs : DataFrame
        The seed-level pairs of :func:`~skeegvid.evaluation.report._paired`.

    Returns
    -------
    list of (str, list of dict)
        Per panel its title (``"dataset protocol"``) and one entry per
        backbone: ``model``, ``window`` and ``trial`` (the per-seed changes in
        points, complete seeds only; their mean is the bar) and ``study`` (the
        study's gain or None).
    """
    panels = []
    groups = pairs.groupby(["dataset", "protocol", "budget"], sort=False) if len(pairs) else []
    for (dataset, protocol, _), g in groups:
        default = (g["lambda_cls"] == "0.1") & (g["predictor"] == "rope")
        g = g[default] if default.any() else g
        n_folds = g["n_subjects"].max() if "n_subjects" in g else None
        bars = []
        for model in dict.fromkeys(g["model"]):
            m = g[g["model"] == model]
            m = m[full_seeds(m, n_folds)]  # a seed with missing folds averages other folds
            entry = {"model": model, "study": study_gain(dataset, protocol, model)}
            for level in ("window", "trial"):
                vals = m[f"delta_{level}"].to_numpy(dtype=float) * 100
                entry[level] = vals[np.isfinite(vals)]
            bars.append(entry)
        panels.append((f"{dataset} {protocol}", bars))
    return panels


def plot_gains(pairs: pd.DataFrame, path: Path) -> None:
    """Draw the per-seed paired Stage 1 changes per backbone into ``path`` (PNG).

    A :class:`matplotlib.figure.Figure` is used directly (no pyplot), so the
    backend of the calling process is not touched.

    Parameters
    ----------
    pairs : DataFrame
        The seed-level pairs of :func:`~skeegvid.evaluation.report._paired`.
    path : Path
        Where to save the figure.
    """
    from matplotlib.figure import Figure

    panels = gain_bars(pairs)
    fig = Figure(figsize=(4.5 * max(1, len(panels)), 3.6))
    axes = fig.subplots(1, max(1, len(panels)), squeeze=False)
    if not panels:
        axes[0, 0].text(0.5, 0.5, "no paired runs yet", ha="center", va="center")
        axes[0, 0].set_axis_off()
    for ax, (title, bars) in zip(axes[0], panels, strict=False):
        for i, entry in enumerate(bars):
            for offset, level, color in [
                (-0.15, "window", "tab:blue"),
                (0.15, "trial", "tab:orange"),
            ]:
                vals = entry[level]
                if len(vals):
                    ax.bar(i + offset, vals.mean(), width=0.28, color=color, alpha=0.35)
                    ax.scatter(np.full(len(vals), i + offset), vals, color=color, s=14, zorder=3)
            if entry["study"] is not None:
                ax.scatter([i], [entry["study"]], marker="D", color="black", s=24, zorder=4)
        ax.axhline(0, color="grey", lw=0.8)
        ax.set_xticks(range(len(bars)), [entry["model"] for entry in bars], rotation=30)
        ax.set_ylabel("Stage 1 change (points)")
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)

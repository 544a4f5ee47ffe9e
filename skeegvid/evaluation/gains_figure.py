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


#: Marker of each seed (cycled): a change of 0 still shows, on the zero line.
SEED_MARKERS = ("o", "s", "^", "v", "P", "X", "*", "h")  # no "D": the study's gain
#: Colour of each level.
LEVEL_COLORS = {"window": "tab:blue", "trial": "tab:orange"}


def gain_bars(pairs: pd.DataFrame) -> list[tuple[str, list[dict]]]:
    """Gather what :func:`plot_gains` draws: one panel per (dataset, protocol, budget).

    Parameters
    ----------
    pairs : DataFrame
        The seed-level pairs of :func:`~skeegvid.evaluation.report_tables.paired_runs`.

    Returns
    -------
    list of (str, list of dict)
        Per panel its title (``"dataset protocol, budget"``) and one entry per
        backbone: ``model``, ``window`` and ``trial`` (the per-seed changes in
        points, complete seeds only; their mean is the bar), ``window_seeds``
        and ``trial_seeds`` (the seed of each change) and ``study`` (the
        study's gain or None).
    """
    panels = []
    groups = pairs.groupby(["dataset", "protocol", "budget"], sort=False) if len(pairs) else []
    for (dataset, protocol, budget), g in groups:
        default = (g["lambda_cls"] == "0.1") & (g["predictor"] == "rope")
        if "objective" in g:
            default &= g["objective"].isin(["full", "-"])
        g = g[default] if default.any() else g
        n_folds = g["n_subjects"].max() if "n_subjects" in g else None
        bars = []
        for model in dict.fromkeys(g["model"]):
            m = g[g["model"] == model]
            m = m[full_seeds(m, n_folds)]  # a seed with missing folds averages other folds
            entry = {"model": model, "study": study_gain(dataset, protocol, model)}
            for level in ("window", "trial"):
                vals = m[f"delta_{level}"].to_numpy(dtype=float) * 100
                keep = np.isfinite(vals)
                entry[level] = vals[keep]
                entry[f"{level}_seeds"] = m["seed"].to_numpy()[keep].astype(int)
            bars.append(entry)
        title = f"{dataset} {protocol}" + (f", {budget}" if budget else "")
        panels.append((title, bars))
    return panels


def _legend_handles(seeds: list[int], with_study: bool) -> list:
    """Legend entries: the two levels (bars), each seed's marker, the study's diamond."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(color=color, alpha=0.35, label=f"{level} (mean)")
        for level, color in LEVEL_COLORS.items()
    ]
    handles += [
        Line2D([], [], ls="", marker=SEED_MARKERS[s % len(SEED_MARKERS)], color="grey",
               label=f"seed {s}")
        for s in seeds
    ]  # fmt: skip
    if with_study:
        handles.append(Line2D([], [], ls="", marker="D", color="black", label="study's gain"))
    return handles


def plot_gains(pairs: pd.DataFrame, path: Path):
    """Draw the per-seed paired Stage 1 changes per backbone into ``path`` (PNG).

    A :class:`matplotlib.figure.Figure` is used directly (no pyplot), so the
    backend of the calling process is not touched. Each panel has a legend
    (levels, seeds, the study's gain) and a dashed line at 0; each seed has its
    own marker, so that a change of 0 still shows.

    Parameters
    ----------
    pairs : DataFrame
        The seed-level pairs of :func:`~skeegvid.evaluation.report_tables.paired_runs`.
    path : Path
        Where to save the figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure saved.
    """
    from matplotlib.figure import Figure

    panels = gain_bars(pairs)
    fig = Figure(figsize=(5.2 * max(1, len(panels)), 4.0))
    axes = fig.subplots(1, max(1, len(panels)), squeeze=False)
    if not panels:
        axes[0, 0].text(0.5, 0.5, "no paired runs yet", ha="center", va="center")
        axes[0, 0].set_axis_off()
    for ax, (title, bars) in zip(axes[0], panels, strict=False):
        seeds: set[int] = set()
        for i, entry in enumerate(bars):
            for offset, level in [(-0.17, "window"), (0.17, "trial")]:
                vals, color = entry[level], LEVEL_COLORS[level]
                if not len(vals):
                    continue
                ax.bar(i + offset, vals.mean(), width=0.3, color=color, alpha=0.35)
                # spread the seeds a little sideways, so that equal changes stay apart
                spread = np.linspace(-0.09, 0.09, len(vals)) if len(vals) > 1 else [0.0]
                for v, s, dx in zip(vals, entry[f"{level}_seeds"], spread, strict=True):
                    marker = SEED_MARKERS[s % len(SEED_MARKERS)]
                    ax.scatter([i + offset + dx], [v], color=color, marker=marker, s=22,
                               zorder=3, edgecolors="black", linewidths=0.4)  # fmt: skip
                    seeds.add(int(s))
            if entry["study"] is not None:
                ax.scatter([i], [entry["study"]], marker="D", color="black", s=24, zorder=4)
        ax.axhline(0, color="black", lw=1.0, ls="--", zorder=2)
        ax.set_xticks(range(len(bars)), [entry["model"] for entry in bars], rotation=30)
        ax.set_ylabel("Stage 1 change (points)")
        ax.set_title(title)
        with_study = any(entry["study"] is not None for entry in bars)
        ax.legend(handles=_legend_handles(sorted(seeds), with_study), fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return fig

"""The report's section on unlabelled EEG: transductive Stage 1 and the label-scarcity curve.

Rows whose ``stage1_data`` is ``"train+test"`` or whose ``label_fraction`` is
below 1 are configurations of their own (:mod:`skeegvid.evaluation.semisupervised`);
the study-faithful tables never include them. Here they are compared, paired
on (seed, subject) and judged at the unit of replication like the study's claims
(:func:`~skeegvid.evaluation.claims.pair_summary`), per recipe (budget):

- at each label fraction, TLP with the test EEG in Stage 1 against TLP on the
  training trials only, and against the plain network;
- at each label fraction, TLP against the plain network trained on the
  labelled part only (the label-scarcity curve, ``label_scarcity.png``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .claims import add_holm, pair_summary, pairs, verdict
from .claims_table import fmt_interval, fmt_p, fmt_pairs, fmt_rests_on
from .recipes import recipe_line
from .results import full_seeds, select_rows

__all__ = ["is_study", "plot_label_scarcity", "unlabeled_section"]


def is_study(frame: pd.DataFrame) -> pd.Series:
    """Rows in the study's setting: Stage 1 on the training trials, every label kept.

    Parameters
    ----------
    frame : DataFrame
        Rows of a results file (with ``stage1_data`` and ``label_fraction``).

    Returns
    -------
    Series of bool
    """
    return (frame["stage1_data"].astype(str) == "train") & (
        frame["label_fraction"].astype(str) == "1"
    )


_is_study = is_study  # the former private name


def _arm(block, model, frac, pretrain, data="train"):
    rows = select_rows(block, model=model, pretrain=pretrain, label_fraction=frac)
    if pretrain == "yes":
        rows = select_rows(rows, stage1_data=data, lambda_cls="0.1", predictor="rope")
        rows = select_rows(rows, objective="full")
    return rows


def _fractions(block) -> list[str]:
    return sorted(dict.fromkeys(block["label_fraction"].astype(str)), key=float)


def comparison_rows(frame: pd.DataFrame) -> list[dict]:
    """Paired comparisons of the unlabelled-EEG configurations.

    Parameters
    ----------
    frame : DataFrame
        Rows of a results file (normalised by the report).

    Returns
    -------
    list of dict
        ``protocol``, ``budget``, ``comparison``, ``model``, ``fraction`` and the
        ``window`` / ``trial`` / ``pairs`` statistics of
        :func:`~skeegvid.evaluation.claims.pair_summary`.
    """
    out = []
    keys = ["dataset", "protocol", "budget"]
    for (_dataset, protocol, budget), block in frame.groupby(keys, sort=False):
        for model in dict.fromkeys(block["model"]):
            for frac in _fractions(block):
                trans = _arm(block, model, frac, "yes", "train+test")
                tlp = _arm(block, model, frac, "yes")
                plain = _arm(block, model, frac, "no")
                arms = [
                    ("TLP + test EEG vs TLP (train only)", trans, tlp),
                    ("TLP + test EEG vs plain", trans, plain),
                ]
                if frac != "1":
                    arms.append(("TLP vs plain on the labelled part", tlp, plain))
                for name, a, b in arms:
                    p = pairs(a, b)
                    if len(p):
                        out.append(
                            {
                                "protocol": protocol,
                                "budget": budget,
                                "comparison": name,
                                "model": model,
                                "fraction": frac,
                                **pair_summary(p, protocol),
                            }
                        )
    return out


def unlabeled_section(frame: pd.DataFrame) -> list[str]:
    """Markdown lines on the unlabelled-EEG configurations (empty if there are none).

    Parameters
    ----------
    frame : DataFrame
        Every row of the results file.

    Returns
    -------
    list of str
    """
    if is_study(frame).all():
        return []
    lines = [
        "## Unlabelled EEG in Stage 1 (its own configurations)",
        "",
        "Not the study's setting: *TLP + test EEG* also fits Stage 1 on the test trials' EEG "
        "without labels (normalisation, validation split and checkpoint selection from the "
        "labelled training trials only; test labels read only after predicting); a label "
        "fraction below 100 % keeps that share of the training labels (per subject, drawn "
        "from the seed without reading the labels) and gives the rest to Stage 1 "
        "unlabelled, while the plain network trains on the labelled part only.",
        "",
        recipe_line(frame),
        "",
        "| protocol | recipe | labelled | backbone | arm | n seeds | window % | trial % |",
        "|---|---|---|---|---|---|---|---|",
    ]
    # a pooled fit's own score is its "all" row; subject-wise protocols have none
    pooled = frame.loc[frame["subject"] == "all", "protocol"].unique()
    table = frame[(frame["subject"] == "all") | ~frame["protocol"].isin(pooled)]
    # a complete seed holds every fold that any arm of its protocol holds
    n_folds = (
        table.groupby(["protocol", "budget", "model", "pretrain", "stage1_data", "seed"])["subject"]
        .nunique()
        .groupby(["protocol", "budget"])
        .max()
    )
    for (protocol, budget, frac, model, arm, data), g in table.groupby(
        ["protocol", "budget", "label_fraction", "model", "pretrain", "stage1_data"], sort=True
    ):
        by_seed = g.groupby("seed")
        per_seed = by_seed[["window_accuracy", "trial_accuracy"]].mean() * 100
        # a subject-wise seed with missing folds would average other folds
        n_subjects = by_seed["subject"].nunique()
        full = full_seeds(pd.DataFrame({"n_subjects": n_subjects}), n_folds[protocol, budget])
        seeds = f"{int(full.sum())}" + (
            f" (+{int((~full).sum())} with missing folds, not in the mean)"
            if not full.all()
            else ""
        )
        per_seed = per_seed[full]
        name = f"{arm}{' + test EEG' if data != 'train' else ''}"
        lines.append(
            f"| {protocol} | {budget} | {float(frac) * 100:g} % | {model} | {name} | {seeds} "
            f"| {_mean_sd(per_seed['window_accuracy'])} | {_mean_sd(per_seed['trial_accuracy'])} |"
        )
    rows = add_holm(comparison_rows(frame), by=("protocol", "budget"))
    lines += [
        "",
        "Points, judged at the unit of replication as the study's claims are (see *Details* "
        "there: pooled over seeds, within-subject and LOSO over subjects with their seeds "
        "together; t-test on the cluster means); held = the window interval lies above 0 "
        "and the t-test p is below 0.05; Holm p: the window t-test p adjusted over this "
        "table's comparisons of the same protocol and recipe (a held one not below 0.05 "
        'after it is marked "not after Holm"). *Pair-level '
        "(earlier reports)*: every (seed, subject) pair counted as independent, too narrow, "
        "kept to compare with earlier reports.",
        "",
        "| protocol | recipe | comparison | labelled | backbone | verdict (window) "
        "| window Δ [95 % CI] | t-test p | Holm p | rests on | trial Δ [95 % CI], t-test p "
        "| pair-level (earlier reports): window Δ [95 % CI], Wilcoxon p, k/n pairs |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        w, t = r["window"], r["trial"]
        lines.append(
            f"| {r['protocol']} | {r['budget']} | {r['comparison']} "
            f"| {float(r['fraction']) * 100:g} % | {r['model']} | {verdict(w)} "
            f"| {fmt_interval(w)} | {fmt_p(w['p'])} | {fmt_p(w['p_holm'])} | {fmt_rests_on(w)} "
            f"| {fmt_interval(t)}, p={fmt_p(t['p'])} | {fmt_pairs(r['pairs'])} |"
        )
    if not rows:
        lines.append("| – | – | no paired runs yet | | | | | | | | | |")
    return [*lines, ""]


def _mean_sd(values) -> str:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if not len(values):
        return "–"
    sd = f" ± {values.std(ddof=1):.2f}" if len(values) > 1 else ""
    return f"{values.mean():.2f}{sd}"


def _seeds_label(counts) -> str:
    """The legend's seed count: ``3 seeds``, or ``3–5 seeds`` where the points differ."""
    low, high = int(min(counts)), int(max(counts))
    return f"{low} seeds" if low == high else f"{low}–{high} seeds"


def plot_label_scarcity(frame: pd.DataFrame, path) -> Path | None:
    """Window accuracy against the fraction of labelled training trials, per backbone.

    One line per arm (plain on the labelled part, TLP, TLP + test EEG when
    run); points are seed means of the overall rows, bars their sd. Nothing
    is drawn (None returned) with fewer than two fractions.

    Parameters
    ----------
    frame : DataFrame
        Every row of the results file.
    path : path-like
        The PNG to write.

    Returns
    -------
    Path or None
    """
    rows = frame[frame["subject"] == "all"]
    if rows.empty or rows["label_fraction"].nunique() < 2:
        return None
    from matplotlib.figure import Figure  # no pyplot: the caller's backend stays as it is

    models = list(dict.fromkeys(rows["model"]))
    fig = Figure(figsize=(4.2 * len(models), 3.4))
    axes = fig.subplots(1, len(models), squeeze=False)
    for ax, model in zip(axes[0], models, strict=True):
        for arm, data, label in [
            ("no", "train", "plain (labelled part)"),
            ("yes", "train", "TLP"),
            ("yes", "train+test", "TLP + test EEG"),
        ]:
            sub = select_rows(rows, model=model, pretrain=arm, stage1_data=data)
            if sub.empty:
                continue
            sub = sub.assign(frac=sub["label_fraction"].astype(float))
            seeds = sub.groupby(["frac", "seed"])["window_accuracy"].mean() * 100
            stats = seeds.groupby("frac").agg(["mean", "std", "count"])
            ax.errorbar(
                stats.index * 100,
                stats["mean"],
                yerr=stats["std"].fillna(0),
                marker="o",
                capsize=3,
                label=f"{label} ({_seeds_label(stats['count'])})",
            )
        ax.set_xscale("log")
        ax.set_xticks([10, 25, 50, 100], ["10", "25", "50", "100"])
        ax.set_xlabel("labelled training trials (%)")
        ax.set_ylabel("window accuracy (%)")
        ax.set_title(model)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    return path

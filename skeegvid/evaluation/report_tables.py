"""The report's tables of one protocol: accuracies, the Stage 1 change, ablations, training.

Every table has a ``recipe`` column (the budget) and a line above it that
names each recipe (:func:`~skeegvid.evaluation.recipes.recipe_line`), so
that the rows of two budgets (``cpu`` and ``paper``) of the same arm stand
side by side, with the study's number beside them. :func:`per_seed` and
:func:`paired_runs` gather what the tables and the figure show.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .recipes import recipe_line
from .results import KEY, NA, full_seeds
from .study import study_gain, study_reference

__all__ = [
    "ablation_section",
    "accuracy_section",
    "change_section",
    "paired_runs",
    "per_seed",
    "training_section",
]

#: Columns naming one arm (with its Stage 1 configuration), without the recipe.
ARM = ["model", "pretrain", "lambda_cls", "predictor", "objective"]
#: Section titles of the protocols.
PROTOCOL_TITLE = {
    "pooled": "Pooled cross-session",
    "within": "Within-subject (training -> evaluation sessions)",
    "loso": "Leave-one-subject-out",
}


def _values(values, scale=100.0) -> np.ndarray:
    values = np.asarray(values, dtype=float) * scale
    return values[np.isfinite(values)]


def _pct(values) -> str:
    """Accuracies (fractions) as ``"mean ± sd"`` in % (sample sd; ``"–"`` if none)."""
    values = _values(values)
    if len(values) <= 1:
        return f"{values[0]:.2f}" if len(values) else "–"
    return f"{values.mean():.2f} ± {values.std(ddof=1):.2f}"


def _pts(values) -> str:
    """Changes (fractions) as signed ``"+mean ± sd"`` points."""
    values = _values(values)
    if len(values) == 0:
        return "–"
    sd = f" ± {values.std(ddof=1):.2f}" if len(values) > 1 else ""
    return f"{values.mean():+.2f}{sd}"


def _k_of_n(deltas) -> str:
    """``"k of n"``: how many finite changes are positive."""
    deltas = _values(deltas, 1.0)
    return f"{int((deltas > 0).sum())} of {len(deltas)}" if len(deltas) else "–"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table, as lines."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def _config(pretrain, lam, pred, objective) -> str:
    """The Stage 1 configuration of an arm (``"λ=0.1, rope"``; empty without Stage 1)."""
    if pretrain == "matched":
        return "compute-matched"
    if pretrain != "yes":
        return ""
    extra = "" if objective in ("full", NA, None) else f", {objective}-only"
    return f"λ={lam}, {pred}{extra}"


def _by_arm_then_recipe(frame: pd.DataFrame, keys: list[str]):
    """Groups of ``keys`` + budget: each arm's recipes next to each other, in file order."""
    frame = frame if "budget" in frame else frame.assign(budget="")
    for key, arm in frame.groupby(keys, sort=False, dropna=False):
        for budget, g in arm.groupby("budget", sort=False):
            yield (*(key if isinstance(key, tuple) else (key,)), budget), g


def per_seed(frame: pd.DataFrame) -> pd.DataFrame:
    """One accuracy per run and seed: the 'all' row (pooled) or the mean over subjects.

    Parameters
    ----------
    frame : DataFrame
        Study-setting rows of a results file.

    Returns
    -------
    DataFrame
        Per arm, recipe and seed: ``window_accuracy``, ``trial_accuracy`` and
        ``n_subjects`` (the folds averaged; NaN for a pooled run).
    """
    group = [c for c in ["dataset", "protocol", "budget", *ARM, "seed"] if c in frame]
    pooled = frame[frame["subject"] == "all"]
    subjectwise = frame[(frame["subject"] != "all") & (frame["protocol"] != "pooled")]
    parts = []
    if len(pooled):
        cols = [*group, "window_accuracy", "trial_accuracy", "n_subjects"]
        parts.append(pooled.assign(n_subjects=np.nan)[cols])
    if len(subjectwise):
        agg = subjectwise.groupby(group, dropna=False).agg(
            window_accuracy=("window_accuracy", "mean"),
            trial_accuracy=("trial_accuracy", "mean"),
            n_subjects=("subject", "nunique"),
        )
        parts.append(agg.reset_index())
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=group)


def paired_runs(frame: pd.DataFrame, level: str) -> pd.DataFrame:
    """Stage 1 change per backbone, config and recipe: rows (yes - no) paired on seed and subject.

    Parameters
    ----------
    frame : DataFrame
        Study-setting rows of a results file.
    level : {"seed", "subject"}
        ``"seed"``: one row per run and seed (the pooled 'all' row, or the
        mean over a subject-wise seed's folds, with ``n_subjects``);
        ``"subject"``: one row per (seed, subject).

    Returns
    -------
    DataFrame
        With ``delta_window`` and ``delta_trial``.
    """
    on = [c for c in ["dataset", "protocol", "budget", "model", "seed", "subject"] if c in frame]
    yes = frame[frame["pretrain"] == "yes"]
    no = frame[frame["pretrain"] == "no"][[*on, "window_accuracy", "trial_accuracy"]]
    merged = yes.merge(no, on=on, suffixes=("", "_plain"))
    for lvl in ("window", "trial"):
        merged[f"delta_{lvl}"] = merged[f"{lvl}_accuracy"] - merged[f"{lvl}_accuracy_plain"]
    if level != "seed":
        return merged[merged["subject"] != "all"]
    sub = merged[(merged["subject"] != "all") & (merged["protocol"] != "pooled")]
    if len(sub):
        keys = [c for c in [*on, "lambda_cls", "predictor", "objective"] if c != "subject"]
        grouped = sub.groupby(keys, dropna=False)
        sub = grouped[["delta_window", "delta_trial"]].mean()
        sub["n_subjects"] = grouped["subject"].nunique()
        sub = sub.reset_index().assign(subject="mean")
    return pd.concat([merged[merged["subject"] == "all"], sub], ignore_index=True)


def _n_folds(block: pd.DataFrame) -> dict:
    """Per recipe, the folds a complete seed holds: the most any arm holds."""
    if "n_subjects" not in block:
        return {}
    return block.groupby("budget", sort=False)["n_subjects"].max().to_dict()


def _seeds_cell(group: pd.DataFrame, n_folds) -> tuple[pd.DataFrame, str]:
    """The seeds of one arm that enter its mean, and the table's "seeds" cell.

    See :func:`~skeegvid.evaluation.results.full_seeds`; the left-out seeds
    are named in the cell.
    """
    full = full_seeds(group, n_folds)
    if "n_subjects" not in group or group["n_subjects"].isna().all():
        return group, f"{len(group)}"
    # a complete seed holds the protocol's folds, not this arm's most so far
    per = group["n_subjects"].max() if n_folds is None or np.isnan(n_folds) else n_folds
    cell = f"{int(full.sum())} × {int(per)} subj."
    partial = group[~full]
    if len(partial):
        left = zip(partial["seed"], partial["n_subjects"], strict=True)
        cell += " (not in the mean: " + ", ".join(f"seed {s}, {int(k)} subj." for s, k in left)
        cell += ")"
    return group[full], cell


def accuracy_section(block: pd.DataFrame, dataset: str, protocol: str) -> list[str]:
    """Markdown lines: the accuracy of each arm under each recipe, beside the study's.

    Parameters
    ----------
    block : DataFrame
        :func:`per_seed` rows of one dataset and protocol (any recipes).
    dataset, protocol : str

    Returns
    -------
    list of str
    """
    n_folds = _n_folds(block)
    rows = []
    for (model, pretrain, lam, pred, objective, budget), g in _by_arm_then_recipe(block, ARM):
        g, seeds = _seeds_cell(g, n_folds.get(budget))
        rows.append(
            [
                model,
                {"yes": "yes", "no": "no", "matched": "no"}.get(pretrain, "–"),
                _config(pretrain, lam, pred, objective),
                budget,
                seeds,
                _pct(g["window_accuracy"]),
                _pct(g["trial_accuracy"]),
                study_reference(dataset, protocol, model, pretrain) or "–",
            ]
        )
    header = ["model", "Stage 1", "config", "recipe", "seeds", "window acc", "trial acc"]
    return [
        f"## {PROTOCOL_TITLE.get(protocol, protocol)} — {dataset}",
        "",
        recipe_line(block),
        "",
        *_table([*header, "study (window)"], rows),
        "",
    ]


def _change_row(g: pd.DataFrame, s: pd.DataFrame, n_folds) -> list[str]:
    """The Stage 1 change cells of one backbone, config and recipe."""
    by_subject = s.groupby("subject")[["delta_window", "delta_trial"]].mean()
    # a seed with missing folds is listed, marked, but kept out of the mean and the count
    g = g.sort_values("seed")
    full = full_seeds(g, n_folds)
    listed = ", ".join(
        f"{row.delta_window * 100:+.2f}"
        if is_full
        else f"({row.delta_window * 100:+.2f}, seed {row.seed}: "
        f"{int(row.n_subjects)} subj., not in the mean)"
        for row, is_full in zip(g.itertuples(), full, strict=True)
        if np.isfinite(row.delta_window)
    )
    g = g[full]
    return [
        _pts(g["delta_window"]),
        _k_of_n(g["delta_window"]),
        _pts(g["delta_trial"]),
        _k_of_n(g["delta_trial"]),
        _k_of_n(s["delta_window"]),
        _k_of_n(by_subject["delta_window"]),
        _k_of_n(by_subject["delta_trial"]),
        listed or "–",
    ]


def change_section(seeds: pd.DataFrame, subjects: pd.DataFrame, n_folds: dict) -> list[str]:
    """Markdown lines: the paired Stage 1 change per backbone, config and recipe.

    Parameters
    ----------
    seeds, subjects : DataFrame
        :func:`paired_runs` at seed and subject level, of one dataset and protocol.
    n_folds : dict
        Per recipe, the folds a complete seed holds.

    Returns
    -------
    list of str
    """
    if not len(seeds):
        return []
    keys = ["model", "lambda_cls", "predictor", "objective"]
    rows = []
    for (model, lam, pred, objective, budget), g in _by_arm_then_recipe(seeds, keys):
        match = (subjects[keys + ["budget"]] == [model, lam, pred, objective, budget]).all(axis=1)
        gain = study_gain(g["dataset"].iloc[0], g["protocol"].iloc[0], model)
        rows.append(
            [model, _config("yes", lam, pred, objective), budget]
            + _change_row(g, subjects[match], n_folds.get(budget))
            + ["–" if gain is None else f"{gain:+.2f}"]
        )
    header = ["backbone", "config", "recipe", "Δ window", "seeds + (window)", "Δ trial"]
    header += ["seeds + (trial)", "seed×subject + (window)", "subjects + (window)"]
    header += ["subjects + (trial)", "Δ window per seed", "study Δ"]
    return [
        "### Stage 1 change (yes − no, same backbone, recipe, seed and subject; points)",
        "",
        recipe_line(seeds),
        "",
        *_table(header, rows),
        "",
        "Mean ± sd over seeds. `k of n` counts positive paired changes: over seeds; over every "
        "(seed, subject) pair; over subjects (change averaged over seeds). The claims below "
        "give the intervals at the unit of replication.",
        "",
    ]


def ablation_section(block: pd.DataFrame) -> list[str]:
    """Markdown lines: one table per Stage 1 setting that several TLP arms vary.

    Parameters
    ----------
    block : DataFrame
        :func:`per_seed` rows of one dataset and protocol.

    Returns
    -------
    list of str
    """
    lines = []
    tlp = block[(block["pretrain"] == "yes") & (block["objective"] == "full")]
    for param, other in [("lambda_cls", "predictor"), ("predictor", "lambda_cls")]:
        keys = ["model", other, "budget"]
        abl = tlp.groupby(keys).filter(lambda g, p=param: g[p].nunique() > 1)
        if abl.empty:
            continue
        rows = [
            [m, o, v, b, str(len(g)), _pct(g["window_accuracy"]), _pct(g["trial_accuracy"])]
            for (m, o, v, b), g in _by_arm_then_recipe(abl, ["model", other, param])
        ]
        header = ["model", other, param, "recipe", "seeds", "window acc", "trial acc"]
        lines += [f"### Ablation: {param}", "", recipe_line(abl), "", *_table(header, rows), ""]
    return lines


def _mean(g: pd.DataFrame, col: str) -> str:
    values = pd.to_numeric(g[col], errors="coerce") if col in g else pd.Series(dtype=float)
    return "–" if values.isna().all() else f"{values.mean():.1f}"


def _count_true(g: pd.DataFrame, col: str) -> str:
    """``"k of n"`` rows whose ``col`` reads true, over the rows that record it (``"–"``: none)."""
    if col not in g:
        return "–"
    text = pd.Series(g[col]).astype(str).str.strip().str.lower()
    known = text.isin(["true", "false", "1", "0", "1.0", "0.0"])
    return (
        f"{int(text[known].isin(['true', '1', '1.0']).sum())} of {int(known.sum())}"
        if known.any()
        else "–"
    )


def training_section(frame: pd.DataFrame) -> list[str]:
    """Markdown lines: epochs run and restored per stage and arm, and who stopped first.

    Parameters
    ----------
    frame : DataFrame
        Study-setting rows of a results file. ``early_stopped`` (optional;
        ``stopped_early`` is read too: the run's last stage ended on its
        patience before its epoch cap, which for the compute-matched arm is
        its Stage 1 run's epochs of both stages) is counted where the rows
        record it.

    Returns
    -------
    list of str
    """
    if "stage2_epochs" not in frame or frame["stage2_epochs"].isna().all():
        return []
    frame = frame if "objective" in frame else frame.assign(objective=NA)
    # one row per run (a pooled run also has one row per test subject)
    runs = frame.drop_duplicates(subset=[k for k in KEY if k in frame])
    runs = runs.dropna(subset=["stage2_epochs"])
    stopped = "early_stopped" if "early_stopped" in runs else "stopped_early"
    rows = []
    for (protocol, model, pretrain, lam, pred, objective, budget), g in _by_arm_then_recipe(
        runs, ["protocol", *ARM]
    ):
        # the failure this table watches for: Stage 1 selection keeping its first epoch
        first = pd.to_numeric(g["stage1_best_epoch"], errors="coerce")
        restored_first = "–" if first.isna().all() else f"{int((first == 1).sum())} of {len(g)}"
        rows.append(
            [protocol, model, pretrain, _config(pretrain, lam, pred, objective), budget, len(g)]
            + [f"{_mean(g, 'stage1_epochs')} ({_mean(g, 'stage1_best_epoch')})"]
            + [f"{_mean(g, 'stage2_epochs')} ({_mean(g, 'stage2_best_epoch')})", restored_first]
            + [_count_true(g, "hit_max_epochs"), _count_true(g, stopped)]
        )
    header = ["protocol", "model", "Stage 1", "config", "recipe", "runs"]
    header += ["S1 epochs run (restored)", "S2 epochs run (restored)", "S1 restored epoch 1"]
    header += ["hit max_epochs", "stopped on patience before its cap"]
    return [
        "## Training: epochs run and the epoch restored (mean over runs)",
        "",
        recipe_line(runs),
        "",
        *_table(header, rows),
        "",
        "*Stopped on patience before its cap*: runs whose last stage (Stage 2, the plain "
        "arms' only one) ended on its early stopping before its epoch cap, of the runs that "
        "record it (`–`: not recorded). The compute-matched arm's cap is its Stage 1 run's "
        "epochs of both stages: where it says so, the plain network's own early stop came "
        "first (under `quick` and `cpu` that arm has no early stopping). Under `paper` it "
        "keeps the plain arm's patience, so such a run repeats its plain run epoch for epoch: "
        "the benchmark writes the plain run's rows for it instead of fitting it a second time. "
        "So it does where the plain run went past the cap but kept an epoch within it: the "
        "matched fit would stop at its cap and restore that epoch (its row then counts the "
        "cap's epochs, not stopped on patience).",
        "",
    ]

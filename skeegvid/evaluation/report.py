"""The benchmark report: ``report.md`` and ``gains.png`` from a results file (method §11).

:func:`make_report` reads ``results.csv`` (written by
:func:`~skeegvid.evaluation.runner.run_benchmark`) and writes each number
next to the study's (:mod:`~skeegvid.evaluation.study`), the paired Stage 1
change per backbone, per seed and per subject ("k of n positive"), any
ablation tables, and a figure of the gains. The figure is drawn on a
:class:`matplotlib.figure.Figure`: the matplotlib backend of the calling
process is left alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .claims import claims_section, training_section
from .gains_figure import plot_gains
from .results import NA, _read_results, full_seeds
from .study import study_gain, study_reference
from .unlabeled_report import _is_study, plot_label_scarcity, unlabeled_section

__all__ = ["make_report"]

#: Section titles of the protocols.
_PROTOCOL_TITLE = {
    "pooled": "Pooled cross-session",
    "within": "Within-subject (training -> evaluation sessions)",
    "loso": "Leave-one-subject-out",
}


def _pct(values) -> str:
    """Accuracies (fractions) as ``"mean ± sd"`` in % (sample sd; ``"–"`` if none)."""
    values = np.asarray(values, dtype=float) * 100
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return "–"
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{values.mean():.2f} ± {values.std(ddof=1):.2f}"


def _pts(values) -> str:
    """Changes (fractions) as signed ``"+mean ± sd"`` points."""
    values = np.asarray(values, dtype=float) * 100
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return "–"
    sd = f" ± {values.std(ddof=1):.2f}" if len(values) > 1 else ""
    return f"{values.mean():+.2f}{sd}"


def _k_of_n(deltas) -> str:
    """``"k of n"``: how many finite changes are positive."""
    deltas = np.asarray(deltas, dtype=float)
    deltas = deltas[np.isfinite(deltas)]
    return f"{int((deltas > 0).sum())} of {len(deltas)}" if len(deltas) else "–"


def _per_seed(frame: pd.DataFrame) -> pd.DataFrame:
    """One accuracy per run and seed: the 'all' row (pooled) or the mean over subjects."""
    group = [
        c
        for c in [
            "dataset",
            "protocol",
            "budget",
            "model",
            "pretrain",
            "lambda_cls",
            "predictor",
            "objective",
            "seed",
        ]
        if c in frame
    ]
    pooled = frame[frame["subject"] == "all"]
    subjectwise = frame[(frame["subject"] != "all") & (frame["protocol"] != "pooled")]
    parts = []
    if len(pooled):
        parts.append(
            pooled.assign(n_subjects=np.nan)[
                [*group, "window_accuracy", "trial_accuracy", "n_subjects"]
            ]
        )
    if len(subjectwise):
        agg = (
            subjectwise.groupby(group, dropna=False)
            .agg(
                window_accuracy=("window_accuracy", "mean"),
                trial_accuracy=("trial_accuracy", "mean"),
                n_subjects=("subject", "nunique"),
            )
            .reset_index()
        )
        parts.append(agg)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=group)


def _complete_seeds(group: pd.DataFrame, n_folds: float | None) -> tuple[pd.DataFrame, str]:
    """The seeds of one arm that enter its mean, and the table's "seeds" cell.

    See :func:`~skeegvid.evaluation.results.full_seeds` (``n_folds``: the
    subjects a complete seed of the protocol holds); the left-out seeds are
    named in the cell.
    """
    full = full_seeds(group, n_folds)
    if "n_subjects" not in group or group["n_subjects"].isna().all():
        return group, f"{len(group)}"
    partial = group[~full]
    # a complete seed holds the protocol's folds, not this arm's most so far
    per_seed = group["n_subjects"].max() if n_folds is None or np.isnan(n_folds) else n_folds
    cell = f"{int(full.sum())} × {int(per_seed)} subj."
    if len(partial):
        cell += (
            " (not in the mean: "
            + ", ".join(
                f"seed {seed}, {int(k)} subj."
                for seed, k in zip(partial["seed"], partial["n_subjects"])
            )
            + ")"
        )
    return group[full], cell


def _paired(frame: pd.DataFrame, level: str) -> pd.DataFrame:
    """Stage 1 change per backbone and config: rows (yes - no) paired on seed and subject."""
    on = ["dataset", "protocol", "budget", "model", "seed", "subject"]
    on = [c for c in on if c in frame]
    nets = frame[frame["pretrain"].isin(["yes", "no"])]
    yes = nets[nets["pretrain"] == "yes"]
    no = nets[nets["pretrain"] == "no"][[*on, "window_accuracy", "trial_accuracy"]]
    merged = yes.merge(no, on=on, suffixes=("", "_plain"))
    for lvl in ("window", "trial"):
        merged[f"delta_{lvl}"] = merged[f"{lvl}_accuracy"] - merged[f"{lvl}_accuracy_plain"]
    if level == "seed":
        per_seed_all = merged[merged["subject"] == "all"]
        sub = merged[(merged["subject"] != "all") & (merged["protocol"] != "pooled")]
        if len(sub):
            keys = [c for c in [*on, "lambda_cls", "predictor", "objective"] if c != "subject"]
            grouped = sub.groupby(keys, dropna=False)
            sub = grouped[["delta_window", "delta_trial"]].mean()
            sub["n_subjects"] = grouped["subject"].nunique()
            sub = sub.reset_index().assign(subject="mean")
        return pd.concat([per_seed_all, sub], ignore_index=True)
    return merged[merged["subject"] != "all"]


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table, as lines."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def _config(row) -> str:
    """The Stage 1 configuration of a row (``"λ=0.1, rope"``; empty without Stage 1)."""
    if row["pretrain"] == "matched":
        return "compute-matched"
    if row["pretrain"] != "yes":
        return ""
    objective = row.get("objective", "full")
    extra = "" if objective in ("full", NA, None) else f", {objective}-only"
    return f"λ={row['lambda_cls']}, {row['predictor']}{extra}"


def _load(results_csv) -> pd.DataFrame:
    """Read a results file for the tables.

    :func:`~skeegvid.evaluation.results._read_results` fills and types the
    columns an older file lacks; here a run without Stage 1 (plain, anchors) is also
    given :data:`~skeegvid.evaluation.results.NA` for every Stage 1 setting,
    whatever its row says, so that it pairs with each TLP configuration.
    """
    frame = _read_results(results_csv)
    frame.loc[frame["pretrain"] != "yes", ["lambda_cls", "predictor", "objective"]] = NA
    frame["subject"] = frame["subject"].astype(str)
    frame["seed"] = frame["seed"].astype(int)
    return frame


def make_report(results_csv, out_dir=None) -> Path:
    """Write ``report.md`` and ``gains.png`` from a benchmark results file.

    Parameters
    ----------
    results_csv : path-like
        A ``results.csv`` written by :func:`run_benchmark` (or by hand with
        the same columns; ``lambda_cls``/``predictor``/``budget`` are
        optional).
    out_dir : path-like, optional
        Where to write (default: the CSV's folder).

    Returns
    -------
    Path
        The report's path.
    """
    results_csv = Path(results_csv)
    out_dir = Path(out_dir) if out_dir is not None else results_csv.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    frame = _load(results_csv)
    # Transductive and label-scarce runs are configurations of their own: the
    # study's tables and claims below never include them.
    everything, frame = frame, frame[_is_study(frame)]

    lines = [
        "# skeegvid benchmark report",
        "",
        f"Source: `{results_csv}` ({len(frame)} rows). Accuracies in %, mean ± sd over "
        "seeds (sample sd). *Window* = every 1-s window decided alone (the study's level, "
        "method §9); *trial* = the trial's windows' mean log-probability (skeegvid's addition; "
        "`tsrl`/`csp` decide on the whole trial and have no window level, `tsrl-win`/"
        "`csp-win` are fitted on 1-s windows). "
        "The study's numbers (method §11) are window-level, from its own runs (patience 100, up "
        "to 10,000 epochs on a GPU); budgets differ, so compare with care. Study values "
        "written `a (= b + g)` are derived from the study's plain-backbone number and its "
        "reported Stage 1 gain.",
        "",
    ]
    if frame.empty:
        lines.append("No results yet.")
    per_seed = _per_seed(frame) if not frame.empty else pd.DataFrame()
    seed_pairs = _paired(frame, "seed") if not frame.empty else pd.DataFrame()
    subj_pairs = _paired(frame, "subject") if not frame.empty else pd.DataFrame()

    for (dataset, protocol, budget), block in (
        per_seed.groupby(["dataset", "protocol", "budget"], sort=False) if len(per_seed) else []
    ):
        lines += [
            f"## {_PROTOCOL_TITLE.get(protocol, protocol)} — {dataset}"
            + (f" (budget {budget})" if budget else ""),
            "",
        ]
        rows = []
        # a complete seed holds every fold any arm of this protocol holds
        n_folds = block["n_subjects"].max() if "n_subjects" in block else None
        for keys, g in block.groupby(
            ["model", "pretrain", "lambda_cls", "predictor", "objective"], sort=False
        ):
            model, pretrain = keys[0], keys[1]
            info = {
                "pretrain": pretrain,
                "lambda_cls": keys[2],
                "predictor": keys[3],
                "objective": keys[4],
            }
            g, seeds_cell = _complete_seeds(g, n_folds)
            rows.append(
                [
                    model,
                    {"yes": "yes", "no": "no", "matched": "no"}.get(pretrain, "–"),
                    _config(info),
                    seeds_cell,
                    _pct(g["window_accuracy"]),
                    _pct(g["trial_accuracy"]),
                    study_reference(dataset, protocol, model, pretrain) or "–",
                ]
            )
        lines += _table(
            ["model", "Stage 1", "config", "seeds", "window acc", "trial acc", "study (window)"],
            rows,
        )
        lines.append("")

        # Paired Stage 1 change.
        sp = (
            seed_pairs[
                (seed_pairs["dataset"] == dataset)
                & (seed_pairs["protocol"] == protocol)
                & (seed_pairs["budget"] == budget)
            ]
            if len(seed_pairs)
            else seed_pairs
        )
        su = (
            subj_pairs[
                (subj_pairs["dataset"] == dataset)
                & (subj_pairs["protocol"] == protocol)
                & (subj_pairs["budget"] == budget)
            ]
            if len(subj_pairs)
            else subj_pairs
        )
        if len(sp):
            lines += ["### Stage 1 change (yes − no, same backbone, seed and subject; points)", ""]
            rows = []
            for (model, lam, pred, objective), g in sp.groupby(
                ["model", "lambda_cls", "predictor", "objective"], sort=False
            ):
                s = su[
                    (su["model"] == model)
                    & (su["lambda_cls"] == lam)
                    & (su["predictor"] == pred)
                    & (su["objective"] == objective)
                ]
                by_subject = s.groupby("subject")[["delta_window", "delta_trial"]].mean()
                gain = study_gain(dataset, protocol, model)
                # a seed with missing folds is listed, marked, but kept out of
                # the mean and the seed count (as in the accuracy table)
                g = g.sort_values("seed")
                full = full_seeds(g, n_folds)
                per_seed_txt = ", ".join(
                    f"{row.delta_window * 100:+.2f}"
                    if is_full
                    else f"({row.delta_window * 100:+.2f}, seed {row.seed}: "
                    f"{int(row.n_subjects)} subj., not in the mean)"
                    for row, is_full in zip(g.itertuples(), full, strict=True)
                    if np.isfinite(row.delta_window)
                )
                g = g[full]
                rows.append(
                    [
                        model,
                        _config(
                            {
                                "pretrain": "yes",
                                "lambda_cls": lam,
                                "predictor": pred,
                                "objective": objective,
                            }
                        ),
                        _pts(g["delta_window"]),
                        _k_of_n(g["delta_window"]),
                        _pts(g["delta_trial"]),
                        _k_of_n(g["delta_trial"]),
                        _k_of_n(s["delta_window"]),
                        _k_of_n(by_subject["delta_window"]),
                        _k_of_n(by_subject["delta_trial"]),
                        per_seed_txt or "–",
                        "–" if gain is None else f"{gain:+.2f}",
                    ]
                )
            lines += _table(
                [
                    "backbone",
                    "config",
                    "Δ window",
                    "seeds + (window)",
                    "Δ trial",
                    "seeds + (trial)",
                    "seed×subject + (window)",
                    "subjects + (window)",
                    "subjects + (trial)",
                    "Δ window per seed",
                    "study Δ",
                ],
                rows,
            )
            lines += [
                "",
                "`k of n` counts positive paired changes: over seeds; over every "
                "(seed, subject) pair; over subjects (change averaged over seeds).",
                "",
            ]

        # Ablations: several lambda_cls or predictors for one backbone.
        tlp = block[(block["pretrain"] == "yes") & (block["objective"] == "full")]
        for param, other in [("lambda_cls", "predictor"), ("predictor", "lambda_cls")]:
            abl = tlp.groupby(["model", other]).filter(lambda g, p=param: g[p].nunique() > 1)
            if abl.empty:
                continue
            lines += [f"### Ablation: {param}", ""]
            rows = [
                [m, o, v, str(len(g)), _pct(g["window_accuracy"]), _pct(g["trial_accuracy"])]
                for (m, o, v), g in abl.groupby(["model", other, param], sort=False)
            ]
            lines += _table(["model", other, param, "seeds", "window acc", "trial acc"], rows)
            lines.append("")

    if not frame.empty:
        lines += claims_section(frame) + training_section(frame)
    lines += unlabeled_section(everything)
    scarcity = plot_label_scarcity(everything, out_dir / "label_scarcity.png")
    if scarcity is not None:
        lines += [f"![Label-scarcity curve]({scarcity.name})", ""]
    fig_path = out_dir / "gains.png"
    plot_gains(seed_pairs, fig_path)
    lines += [
        "## Figure",
        "",
        f"![Stage 1 gains per backbone]({fig_path.name})",
        "",
        "Per-seed paired Stage 1 change (points) per backbone, window (blue) and trial "
        "(orange) level; bars are means, black diamonds the study's gain.",
        "",
    ]
    report = out_dir / "report.md"
    report.write_text("\n".join(lines))
    return report

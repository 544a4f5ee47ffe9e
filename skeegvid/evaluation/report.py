"""The benchmark report: ``report.md`` and ``gains.png`` from a results file (method §11).

:func:`make_report` reads ``results.csv`` (written by
:func:`~skeegvid.evaluation.runner.run_benchmark`) and writes each number
next to the study's (:mod:`~skeegvid.evaluation.study`), the paired Stage 1
change per backbone, per seed and per subject ("k of n positive"), any
ablation tables, the study's claims judged at the unit of replication under
each recipe (:mod:`~skeegvid.evaluation.claims_table`), and a figure of the
gains. Rows of several recipes (budgets) are reported side by side. The figure is drawn on a
:class:`matplotlib.figure.Figure`: the matplotlib backend of the calling
process is left alone.
"""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from .claims_table import claims_section
from .gains_figure import plot_gains
from .report_tables import (
    ablation_section,
    accuracy_section,
    change_section,
    paired_runs,
    per_seed,
    training_section,
)
from .results import KEY, NA, read_results
from .unlabeled_report import is_study, plot_label_scarcity, unlabeled_section

__all__ = ["make_report"]

_paired = paired_runs  # the former private names, for callers of this module
_per_seed = per_seed

#: The report's opening paragraph (after the source line).
INTRO = (
    "Accuracies in %, mean ± sd over seeds (sample sd). *Window* = every 1-s window decided "
    "alone (the study's level, method §9); *trial* = the trial's windows' mean log-probability "
    "(skeegvid's addition; `tsrl`/`csp` decide on the whole trial and have no window level, "
    "`tsrl-win`/`csp-win` are fitted on 1-s windows). Every table names its recipe (budget: "
    "learning rate per stage, patience, epoch cap); rows of several recipes of one arm stand "
    "next to each other. The study's numbers (method §11) are window-level, from its own runs "
    "(lr 3e-4 / 1e-4, patience 100, up to 10,000 epochs on a GPU: the `paper` recipe); compare "
    "other recipes with care. Study values written `a (= b + g)` are derived from the study's "
    "plain-backbone number and its reported Stage 1 gain."
)


def _files(results_csv) -> list[Path]:
    """One results file or several, as a list of paths."""
    if isinstance(results_csv, str | Path):
        return [Path(results_csv)]
    return [Path(f) for f in results_csv]


def _load(results_csv) -> pd.DataFrame:
    """Read a results file for the tables.

    :func:`~skeegvid.evaluation.results.read_results` fills and types the
    columns an older file lacks; here a run without Stage 1 (plain, anchors) is also
    given :data:`~skeegvid.evaluation.results.NA` for every Stage 1 setting,
    whatever its row says, so that it pairs with each TLP configuration.
    """
    frame = pd.concat([read_results(f) for f in _files(results_csv)], ignore_index=True)
    frame.loc[frame["pretrain"] != "yes", ["lambda_cls", "predictor", "objective"]] = NA
    frame["subject"] = frame["subject"].astype(str)
    frame["seed"] = frame["seed"].astype(int)
    return frame


def _source_line(results_csv, frame: pd.DataFrame) -> str:
    """Where the numbers come from: how many runs (fits), and what the rows are."""
    # a subject-wise run is one fold: its subject is part of its key even without a fold column
    fit = frame["subject"].where(frame["protocol"] != "pooled", "all")
    keys = [k for k in KEY if k in frame and k != "fold"]
    runs = len(frame.assign(_fit=fit).drop_duplicates(subset=[*keys, "_fit"]))
    where = ", ".join(f"`{f}`" for f in _files(results_csv))
    return (
        f"Source: {where}: {runs} run{'s' if runs != 1 else ''} (fits) in the study's "
        f"setting, {len(frame)} rows (a pooled run has one row overall and one per test "
        "subject; a within-subject or LOSO run, one row for its subject)."
    )


def _versions_line(frame: pd.DataFrame) -> list[str]:
    """The package versions, threads and hosts the rows record, if any."""
    pattern = r"versions?|version_.+|.+_version|threads|host"
    cols = [c for c in frame if re.fullmatch(pattern, str(c))]
    found = [
        f"{c}: {', '.join(map(str, dict.fromkeys(frame[c].dropna().astype(str))))}"
        for c in cols
        if frame[c].notna().any()
    ]
    return [f"Recorded with the rows: {'; '.join(found)}.", ""] if found else []


def _protocol_sections(frame: pd.DataFrame, seeds: pd.DataFrame, subjects) -> list[str]:
    """The accuracy, Stage 1 change and ablation tables of each dataset and protocol."""
    lines = []
    runs = per_seed(frame)
    for (dataset, protocol), block in runs.groupby(["dataset", "protocol"], sort=False):
        n_folds = block.groupby("budget", sort=False)["n_subjects"].max().to_dict()
        same = [(p["dataset"] == dataset) & (p["protocol"] == protocol) for p in (seeds, subjects)]
        lines += accuracy_section(block, dataset, protocol)
        if len(seeds):
            lines += change_section(seeds[same[0]], subjects[same[1]], n_folds)
        lines += ablation_section(block)
    return lines


def make_report(results_csv, out_dir=None) -> Path:
    """Write ``report.md`` and ``gains.png`` from a benchmark results file.

    Parameters
    ----------
    results_csv : path-like or list of path-like
        A ``results.csv`` written by :func:`run_benchmark` (or by hand with
        the same columns; ``lambda_cls``/``predictor``/``budget`` are
        optional), or several, read as one (e.g. one grid per recipe). Rows
        of several budgets are reported side by side.
    out_dir : path-like, optional
        Where to write (default: the (first) CSV's folder).

    Returns
    -------
    Path
        The report's path.
    """
    results_csv = _files(results_csv)  # once: an iterator of paths is read a single time
    out_dir = Path(out_dir) if out_dir is not None else results_csv[0].parent
    out_dir.mkdir(parents=True, exist_ok=True)
    everything = _load(results_csv)
    # Transductive and label-scarce runs are configurations of their own: the
    # study's tables and claims below never include them.
    frame = everything[is_study(everything)]
    lines = ["# skeegvid benchmark report", "", _source_line(results_csv, frame), "", INTRO, ""]
    lines += _versions_line(everything)
    seeds = paired_runs(frame, "seed") if not frame.empty else pd.DataFrame()
    if frame.empty:
        lines += ["No results yet.", ""]
    else:
        subjects = paired_runs(frame, "subject")
        lines += _protocol_sections(frame, seeds, subjects)
        lines += claims_section(frame) + training_section(frame)
    lines += unlabeled_section(everything)
    scarcity = plot_label_scarcity(everything, out_dir / "label_scarcity.png")
    if scarcity is not None:
        lines += [f"![Label-scarcity curve]({scarcity.name})", ""]
    plot_gains(seeds, out_dir / "gains.png")
    lines += [
        "## Figure",
        "",
        "![Stage 1 gains per backbone](gains.png)",
        "",
        "Paired Stage 1 change (TLP − plain, points) per backbone, one panel per protocol and "
        "recipe: bars are the mean over seeds, markers each seed (shape per seed, see the "
        "legend; window level blue, trial level orange), the dashed line 0, black diamonds "
        "the study's gain.",
        "",
    ]
    report = out_dir / "report.md"
    report.write_text("\n".join(lines))
    return report

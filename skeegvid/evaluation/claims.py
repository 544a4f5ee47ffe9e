"""The study's claims, tested on our runs: paired differences, intervals, signed ranks.

Each claim compares two arms of a results file paired on ``(seed, subject)``:
the same seed, split and test subject, so that the only difference is the
arm. For each claim and level (window, trial) it reports the mean paired
difference with a 95 % percentile-bootstrap interval over the pairs, the
Wilcoxon signed-rank p-value over the same pairs, and how many pairs are
positive. Beside it, at window level, the same statistics *by subject*: the
paired difference averaged over seeds per test subject, so that a subject's
seeds, which share its EEG and are not independent, count once. A claim is
**held** when the window-level interval lies above 0,
**not held** otherwise (with "opposite" when it lies below 0). A table tests
many claims at once, so each also gets its Holm-adjusted window-level p over
the table's claims; a claim held by its interval whose adjusted p is not below
0.05 is marked "not after Holm", and one whose by-subject interval does not
lie above 0 is marked "not by subject".

The claims (method §11):

- Stage 1 helps each backbone (Stage 1 vs the plain backbone, and vs the
  compute-matched plain backbone trained as many epochs as both stages);
- latent prediction adds to the label guidance (full Stage 1 vs CE-only);
- ``lambda_cls = 0.1`` beats 0;
- LSTM / GRU / Transformer predictors still beat direct supervision;
- the RoPE predictor is the best.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .results import KEY, NA, select_rows
from .study import study_gain

__all__ = [
    "claim_rows",
    "claims_section",
    "holm",
    "pair_summary",
    "paired_stats",
    "training_section",
]

#: Columns that pair two runs.
PAIR_ON = ["dataset", "protocol", "budget", "model", "seed", "subject"]
#: Study statements printed beside the claims that are not per-backbone gains.
STUDY_TEXT = {
    "lambda": "λ=0.1 beats 0 in 18 of 18 model–dataset pairs (EEG-VID 2b: 73.35 → 75.90)",
    "predictor": "LSTM/GRU/Transformer beat direct supervision in 48 of 54 comparisons",
    "rope": "RoPE best in 45 of 54 comparisons (mean +0.56 ± 0.63 points)",
    "ce": "not reported (the study has no CE-only control)",
    "matched": "not reported (the study has no compute-matched baseline)",
}


def paired_stats(deltas, *, n_boot: int = 10_000, seed: int = 0) -> dict:
    """Summary of paired differences: mean, 95 % bootstrap interval, Wilcoxon p, k of n.

    Parameters
    ----------
    deltas : array-like
        One difference per pair (NaNs are dropped).
    n_boot : int, default=10000
        Bootstrap resamples of the pairs (percentile interval).
    seed : int, default=0
        Seed of the resampling, so a report is reproducible.

    Returns
    -------
    dict
        ``n``, ``k`` (positive pairs), ``mean``, ``low``, ``high``, ``p``
        (two-sided Wilcoxon signed-rank; NaN with fewer than 2 non-zero pairs).
    """
    from scipy.stats import wilcoxon

    d = np.asarray(deltas, dtype=float)
    d = d[np.isfinite(d)]
    out = {"n": len(d), "k": int((d > 0).sum()), "mean": np.nan, "low": np.nan, "high": np.nan}
    out["p"] = np.nan
    if not len(d):
        return out
    out["mean"] = float(d.mean())
    rng = np.random.default_rng(seed)
    means = d[rng.integers(0, len(d), size=(n_boot, len(d)))].mean(axis=1)
    out["low"], out["high"] = (float(v) for v in np.percentile(means, [2.5, 97.5]))
    if np.count_nonzero(d) >= 2:
        out["p"] = float(wilcoxon(d).pvalue)
    return out


def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjustment of p-values for a family of tests.

    Parameters
    ----------
    pvalues : array-like
        One p-value per test; NaNs are not tests (they stay NaN and do not
        count in the family's size).

    Returns
    -------
    ndarray
        The adjusted p-values, in the input order, capped at 1.
    """
    p = np.asarray(pvalues, dtype=float)
    adjusted = np.full(p.shape, np.nan)
    tested = np.flatnonzero(np.isfinite(p))
    order = tested[np.argsort(p[tested], kind="stable")]
    m = len(order)
    # the i-th smallest p is multiplied by (m - i); the running max keeps the order
    scaled = np.minimum(1.0, p[order] * (m - np.arange(m)))
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted


def add_holm(rows: list[dict], level: str = "window") -> list[dict]:
    """Store the Holm-adjusted ``level`` p of each row (over all ``rows``) as ``p_holm``."""
    adjusted = holm([r[level]["p"] for r in rows])
    for r, p in zip(rows, adjusted, strict=True):
        r[level]["p_holm"] = float(p)
    return rows


def _pairs(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """``a - b`` per (seed, subject) at window and trial level (per-subject rows only)."""
    cols = [*PAIR_ON, "window_accuracy", "trial_accuracy"]
    a = a[a["subject"] != "all"][cols]
    b = b[b["subject"] != "all"][cols]
    merged = a.merge(b, on=PAIR_ON, suffixes=("", "_b"))
    for level in ("window", "trial"):
        merged[level] = merged[f"{level}_accuracy"] - merged[f"{level}_accuracy_b"]
    return merged


def pair_summary(pairs: pd.DataFrame) -> dict:
    """The statistics of one comparison from its paired rows (see :func:`_pairs`).

    Parameters
    ----------
    pairs : DataFrame
        One row per (seed, subject) with the ``window`` and ``trial`` differences.

    Returns
    -------
    dict
        ``window`` and ``trial``: :func:`paired_stats` over the (seed, subject)
        pairs; ``subject``: :func:`paired_stats` of the window difference
        averaged over seeds per subject (one value per subject).
    """
    return {
        "window": paired_stats(pairs["window"]),
        "trial": paired_stats(pairs["trial"]),
        "subject": paired_stats(pairs.groupby("subject")["window"].mean()),
    }


def _tlp(frame, model, lam="0.1", pred="rope", objective="full"):
    return select_rows(
        frame, model=model, pretrain="yes", lambda_cls=lam, predictor=pred, objective=objective
    )


def claim_rows(frame: pd.DataFrame) -> list[dict]:
    """Every claim that the results file can test, with its paired statistics.

    Parameters
    ----------
    frame : DataFrame
        Rows of a results file (one protocol and budget, or several).

    Returns
    -------
    list of dict
        Per claim and backbone: ``claim``, ``model``, ``study``, the pair
        count, and ``window``/``trial`` dicts from :func:`paired_stats`.
    """
    rows = []
    if "objective" not in frame:
        frame = frame.assign(objective=[("full" if p == "yes" else NA) for p in frame["pretrain"]])

    def add(claim, model, a, b, study):
        pairs = _pairs(a, b)
        if len(pairs):
            rows.append({"claim": claim, "model": model, "study": study, **pair_summary(pairs)})

    for (dataset, protocol), block in frame.groupby(["dataset", "protocol"], sort=False):
        for model in dict.fromkeys(block["model"]):
            tlp = _tlp(block, model)
            gain = study_gain(dataset, protocol, model)
            study = "–" if gain is None else f"{gain:+.2f} points"
            add(
                "Stage 1 helps (vs plain)",
                model,
                tlp,
                select_rows(block, model=model, pretrain="no"),
                study,
            )
            add(
                "Stage 1 helps (vs compute-matched plain)",
                model,
                tlp,
                select_rows(block, model=model, pretrain="matched"),
                STUDY_TEXT["matched"],
            )
            add(
                "latent prediction adds to label guidance (full vs CE-only)",
                model,
                tlp,
                _tlp(block, model, objective="ce"),
                STUDY_TEXT["ce"],
            )
            add(
                "λ_cls = 0.1 beats 0", model, tlp, _tlp(block, model, lam="0"), STUDY_TEXT["lambda"]
            )
            plain = select_rows(block, model=model, pretrain="no")
            for pred in ("lstm", "gru", "transformer"):
                other = _tlp(block, model, pred=pred)
                add(
                    f"{pred} predictor beats direct supervision",
                    model,
                    other,
                    plain,
                    STUDY_TEXT["predictor"],
                )
                add(f"RoPE beats {pred}", model, tlp, other, STUDY_TEXT["rope"])
    return rows


#: How the report explains its by-subject column.
BY_SUBJECT_TEXT = (
    "*By subject*: the window Δ averaged over seeds per test subject, then the same "
    "statistics over subjects; a subject's seeds share its EEG, so the pair-level p, "
    "which counts them as independent, can be too small, and this column is the check."
)

#: Fewer pairs than this give no verdict: a bootstrap over one or two pairs is no interval.
MIN_PAIRS = 3


def _verdict(stats: dict, by_subject: dict | None = None) -> str:
    """Held / not held from the interval; a held claim is qualified by its Holm p.

    Without a Holm p (:func:`add_holm` not run) the raw p qualifies it
    instead: a missing value must never read as significant. With
    ``by_subject`` (the same statistics over per-subject means), a held claim
    whose by-subject interval does not lie above 0 is marked "not by subject":
    its pairs' dependence within a subject may be what holds it.
    """
    if not np.isfinite(stats["low"]):
        return "–"
    if stats["n"] < MIN_PAIRS:
        return f"– ({stats['n']} pair{'s' if stats['n'] != 1 else ''}: too few)"
    if stats["high"] < 0:
        return "**not held** (opposite)"
    if not stats["low"] > 0:
        return "**not held** (interval spans 0)"
    if "p_holm" not in stats:
        caveats = [] if stats["p"] < 0.05 else ["p ≥ 0.05"]
    else:
        caveats = [] if stats["p_holm"] < 0.05 else ["not after Holm"]
    if by_subject is not None and by_subject["n"] >= MIN_PAIRS and not by_subject["low"] > 0:
        caveats.append("not by subject")
    return "**held**" + (f" ({'; '.join(caveats)})" if caveats else "")


def _fmt_p(p: float) -> str:
    return "–" if not np.isfinite(p) else f"{p:.3g}"


def _fmt(stats: dict) -> str:
    if not stats["n"]:
        return "–"
    p = _fmt_p(stats["p"])
    return (
        f"{stats['mean'] * 100:+.2f} [{stats['low'] * 100:+.2f}, {stats['high'] * 100:+.2f}]"
        f", p={p}, {stats['k']}/{stats['n']}"
    )


def claims_section(frame: pd.DataFrame) -> list[str]:
    """Markdown lines: one table of the study's claims, held or not held on these runs."""
    rows = add_holm(claim_rows(frame))
    lines = ["## The study's claims on these runs", ""]
    if not rows:
        return [*lines, "No paired runs to test a claim yet.", ""]
    lines += [
        "Paired on (seed, subject); points; 95 % bootstrap interval over the pairs, "
        "two-sided Wilcoxon signed-rank p over the same pairs, and positive pairs k/n. "
        "Held = the window-level interval lies above 0. Holm p: the window-level p "
        f"adjusted for the {sum(np.isfinite(r['window']['p']) for r in rows)} tests of this "
        "table; a held claim whose Holm p is not below 0.05 is marked so, and one whose "
        'by-subject interval does not lie above 0 is marked "not by subject". ' + BY_SUBJECT_TEXT,
        "",
        "| claim | backbone | verdict (window) | window Δ [95 % CI], p, k/n | Holm p "
        "| window by subject: Δ [95 % CI], p, k/n | trial Δ [95 % CI], p, k/n | study |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['claim']} | {r['model']} | {_verdict(r['window'], r['subject'])} "
            f"| {_fmt(r['window'])} "
            f"| {_fmt_p(r['window']['p_holm'])} | {_fmt(r['subject'])} | {_fmt(r['trial'])} "
            f"| {r['study']} |"
        )
    return [*lines, ""]


def training_section(frame: pd.DataFrame) -> list[str]:
    """Markdown lines: epochs run and restored per stage, and runs that hit the cap."""
    if "stage2_epochs" not in frame or frame["stage2_epochs"].isna().all():
        return []
    if "objective" not in frame:
        frame = frame.assign(objective=NA)
    # one row per run (a pooled run also has one row per test subject)
    runs = frame.drop_duplicates(subset=[k for k in KEY if k in frame])
    runs = runs.dropna(subset=["stage2_epochs"])
    keys = ["protocol", "model", "pretrain", "lambda_cls", "predictor", "objective"]
    lines = [
        "## Training: epochs run and the epoch restored (mean over runs)",
        "",
        "| protocol | model | Stage 1 | config | runs | S1 epochs (best) | S2 epochs (best) "
        "| S1 restored epoch 1 | hit max_epochs |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, g in runs.groupby(keys, sort=False, dropna=False):
        protocol, model, pretrain, lam, pred, objective = key
        config = "" if pretrain != "yes" else f"λ={lam}, {pred}, {objective}"

        def mean(col, g=g):
            values = pd.to_numeric(g[col], errors="coerce")
            return "–" if values.isna().all() else f"{values.mean():.1f}"

        hits = pd.Series(g["hit_max_epochs"]).astype(str).str.lower().eq("true").sum()
        # the failure this table watches for: Stage 1 selection keeping its first epoch
        first = pd.to_numeric(g["stage1_best_epoch"], errors="coerce")
        restored_first = "–" if first.isna().all() else f"{int((first == 1).sum())} of {len(g)}"
        lines.append(
            f"| {protocol} | {model} | {pretrain} | {config} | {len(g)} "
            f"| {mean('stage1_epochs')} ({mean('stage1_best_epoch')}) "
            f"| {mean('stage2_epochs')} ({mean('stage2_best_epoch')}) | {restored_first} "
            f"| {hits} of {len(g)} |"
        )
    return [*lines, ""]

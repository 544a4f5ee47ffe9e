"""The study's claims, tested on our runs at the unit of replication.

Each claim compares two arms of a results file paired on ``(seed, subject)``
within one recipe (budget): the same seed, split and test subject, so that
the only difference is the arm. Those pairs are not independent fits
(:mod:`~skeegvid.evaluation.replication`): a pooled protocol has one fit per
seed and arm, so its claims are judged over seeds (a two-stage cluster
bootstrap over seeds, then subjects within them, and a paired t-test on the
per-seed means); within-subject and LOSO folds are fits of their own, but a
subject's seeds share its EEG, so they are judged over subjects (a bootstrap
that keeps each subject's seeds together, and a paired t-test on the
per-subject means). Every claim states the fits and clusters it rests on.

A claim is **held** when its window-level interval lies above 0 and its
t-test p is below 0.05, **not held** otherwise ("opposite" when the interval
lies below 0 with p below 0.05; an interval that the t-test does not support
says so: a bootstrap over few clusters is optimistic). A table tests many
claims at once, so each also gets its Holm-adjusted window-level p over the
claims of the same recipe and protocol; a held claim whose adjusted p is not
below 0.05 is marked "not after Holm". Fewer than
:data:`MIN_CLUSTERS` clusters give no verdict. The (seed, subject)
pair-level statistics of earlier reports (which count every pair as
independent, so their intervals are too narrow) are kept in a column of
their own, named so.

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

from .replication import replication_stats
from .results import NA, select_rows
from .study import study_gain

__all__ = [
    "add_holm",
    "claim_rows",
    "holm",
    "pair_summary",
    "paired_stats",
    "pairs",
    "verdict",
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
#: Fewer clusters (seeds or subjects) than this give no verdict: a bootstrap over one
#: or two is no interval.
MIN_CLUSTERS = 3
MIN_PAIRS = MIN_CLUSTERS  # the former name


def paired_stats(deltas, *, n_boot: int = 10_000, seed: int = 0) -> dict:
    """Pair-level statistics: every difference counted as independent (earlier reports').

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


def add_holm(rows: list[dict], level: str = "window", by: tuple[str, ...] = ()) -> list[dict]:
    """Store the Holm-adjusted ``level`` p of each row as ``p_holm`` and the family size.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`claim_rows` (or alike), each with a ``level`` dict holding ``p``.
    level : str, default="window"
        Which statistics' p is adjusted.
    by : tuple of str, default=()
        Keys of the rows that split them into families (e.g. protocol and
        budget); all rows form one family without them.

    Returns
    -------
    list of dict
        ``rows``, with ``p_holm`` and ``family`` (tests in its family) in each ``level`` dict.
    """
    families: dict[tuple, list[dict]] = {}
    for r in rows:
        families.setdefault(tuple(r[k] for k in by), []).append(r)
    for family in families.values():
        adjusted = holm([r[level]["p"] for r in family])
        size = int(np.isfinite([r[level]["p"] for r in family]).sum())
        for r, p in zip(family, adjusted, strict=True):
            r[level]["p_holm"], r[level]["family"] = float(p), size
    return rows


def pairs(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """``a - b`` per (seed, subject) at window and trial level (per-subject rows only).

    Parameters
    ----------
    a, b : DataFrame
        Rows of two arms (results-file columns).

    Returns
    -------
    DataFrame
        :data:`PAIR_ON`, both arms' accuracies, and ``window``/``trial``: the differences.
    """
    on = [c for c in PAIR_ON if c in a and c in b]
    cols = [*on, "window_accuracy", "trial_accuracy"]
    a = a[a["subject"] != "all"][cols]
    b = b[b["subject"] != "all"][cols]
    merged = a.merge(b, on=on, suffixes=("", "_b"))
    for level in ("window", "trial"):
        merged[level] = merged[f"{level}_accuracy"] - merged[f"{level}_accuracy_b"]
    return merged


_pairs = pairs  # the former private name


def pair_summary(paired: pd.DataFrame, protocol: str) -> dict:
    """The statistics of one comparison from its paired rows (see :func:`pairs`).

    Parameters
    ----------
    paired : DataFrame
        One row per (seed, subject) with the ``window`` and ``trial`` differences.
    protocol : str
        Its protocol, which sets the unit of replication
        (:func:`~skeegvid.evaluation.replication.replication_stats`).

    Returns
    -------
    dict
        ``window`` and ``trial``: :func:`~skeegvid.evaluation.replication.replication_stats`;
        ``pairs``: :func:`paired_stats` of the window difference over the
        (seed, subject) pairs (earlier reports' numbers).
    """
    return {
        "window": replication_stats(paired, protocol, "window"),
        "trial": replication_stats(paired, protocol, "trial"),
        "pairs": paired_stats(paired["window"]),
    }


def _tlp(frame, model, lam="0.1", pred="rope", objective="full"):
    return select_rows(
        frame, model=model, pretrain="yes", lambda_cls=lam, predictor=pred, objective=objective
    )


def _comparisons(block: pd.DataFrame, model: str, study: str):
    """(claim, arm a, arm b, study text) of every claim about one backbone."""
    tlp, plain = _tlp(block, model), select_rows(block, model=model, pretrain="no")
    yield "Stage 1 helps (vs plain)", tlp, plain, study
    matched = select_rows(block, model=model, pretrain="matched")
    yield "Stage 1 helps (vs compute-matched plain)", tlp, matched, STUDY_TEXT["matched"]
    yield (
        "latent prediction adds to label guidance (full vs CE-only)",
        tlp,
        _tlp(block, model, objective="ce"),
        STUDY_TEXT["ce"],
    )
    yield "λ_cls = 0.1 beats 0", tlp, _tlp(block, model, lam="0"), STUDY_TEXT["lambda"]
    for pred in ("lstm", "gru", "transformer"):
        other = _tlp(block, model, pred=pred)
        yield f"{pred} predictor beats direct supervision", other, plain, STUDY_TEXT["predictor"]
        yield f"RoPE beats {pred}", tlp, other, STUDY_TEXT["rope"]


def claim_rows(frame: pd.DataFrame) -> list[dict]:
    """Every claim that the results file can test, per recipe, with its statistics.

    Parameters
    ----------
    frame : DataFrame
        Rows of a results file (one protocol and budget, or several).

    Returns
    -------
    list of dict
        Per (dataset, protocol, budget), claim and backbone: ``dataset``,
        ``protocol``, ``budget``, ``claim``, ``model``, ``study`` and the
        ``window``/``trial``/``pairs`` statistics of :func:`pair_summary`.
    """
    rows = []
    if "objective" not in frame:
        frame = frame.assign(objective=[("full" if p == "yes" else NA) for p in frame["pretrain"]])
    if "budget" not in frame:
        frame = frame.assign(budget="")
    keys = ["dataset", "protocol", "budget"]
    for (dataset, protocol, budget), block in frame.groupby(keys, sort=False):
        for model in dict.fromkeys(block["model"]):
            gain = study_gain(dataset, protocol, model)
            study = "–" if gain is None else f"{gain:+.2f} points"
            for claim, a, b, text in _comparisons(block, model, study):
                paired = pairs(a, b)
                if len(paired):
                    rows.append(
                        {
                            **dict(zip(keys, (dataset, protocol, budget), strict=True)),
                            "claim": claim,
                            "model": model,
                            "study": text,
                            **pair_summary(paired, protocol),
                        }
                    )
    return rows


def verdict(stats: dict) -> str:
    """Held / not held from the cluster interval; a held claim is qualified by its Holm p.

    Parameters
    ----------
    stats : dict
        :func:`~skeegvid.evaluation.replication.replication_stats` (``n``
        clusters, ``low``, ``high``, ``p``), with ``p_holm`` once
        :func:`add_holm` ran. Held needs the interval above 0 *and* the
        t-test p below 0.05 (an interval the test does not support is "not
        held", and says so); a held claim whose Holm p is not below 0.05 is
        marked "not after Holm"; a missing p never reads as significant.

    Returns
    -------
    str
    """
    if not np.isfinite(stats["low"]):
        return "–"
    if stats["n"] < MIN_CLUSTERS:
        unit = stats.get("unit", "pair")
        return f"– ({stats['n']} {unit}{'s' if stats['n'] != 1 else ''}: too few)"
    if not stats["low"] > 0 and not stats["high"] < 0:
        return "**not held** (interval spans 0)"
    # a bootstrap over few clusters is optimistic: an interval the t-test does not
    # support decides nothing (a missing p never reads as significant)
    side = "above" if stats["low"] > 0 else "below"
    if not stats["p"] < 0.05:
        return f"**not held** (interval {side} 0, t-test p ≥ 0.05)"
    holm_caveat = "p_holm" in stats and not stats["p_holm"] < 0.05
    if side == "below":
        return "**not held** (opposite" + ("; not after Holm)" if holm_caveat else ")")
    return "**held**" + (" (not after Holm)" if holm_caveat else "")


_verdict = verdict  # the former private name

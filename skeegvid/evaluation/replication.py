"""Statistics at the unit of replication: what a paired claim rests on, and its interval.

A paired comparison of two arms has one difference per (seed, subject). Those
differences are not independent, and which ones share a fit depends on the
protocol:

- **pooled**: one fit per seed and arm is tested on every subject, so a
  seed's subjects share one fit. The unit is the seed. The interval is a
  two-stage cluster bootstrap: resample seeds, then subjects within each
  drawn seed. The test is a paired t-test on the per-seed mean differences.
  With n seeds, an exact two-sided Wilcoxon signed-rank test cannot go below
  ``2 / 2**n`` (0.25 for 3 seeds, 0.0625 for 5), so it cannot reach p < 0.05
  below 6 seeds; it is reported beside the t-test with that floor.
- **within** and **loso**: every (seed, subject) is a fit of its own, but a
  subject's seeds share its EEG. The unit is the subject. The interval
  resamples subjects and keeps each one's seeds together, and the test is a
  paired t-test on the per-subject mean differences.

:func:`replication_stats` returns the statistics and how many independent
fits and clusters they rest on.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

__all__ = ["cluster_unit", "n_fits", "replication_stats", "wilcoxon_floor"]


def cluster_unit(protocol: str) -> str:
    """The column whose values are independent clusters under ``protocol``.

    Parameters
    ----------
    protocol : str
        ``"pooled"``, ``"within"`` or ``"loso"``.

    Returns
    -------
    str
        ``"seed"`` for the pooled protocol (one fit per seed), ``"subject"``
        otherwise (one fit per seed and subject, clustered by subject).
    """
    return "seed" if protocol == "pooled" else "subject"


def n_fits(pairs: pd.DataFrame, protocol: str) -> int:
    """How many paired fits (one per arm) the (seed, subject) differences come from.

    Parameters
    ----------
    pairs : DataFrame
        One row per (seed, subject), with ``seed`` and ``subject`` columns.
    protocol : str
        ``"pooled"``: a seed's subjects are one fit; otherwise each
        (seed, subject) is its own fit.

    Returns
    -------
    int
    """
    if protocol == "pooled":
        return int(pairs["seed"].nunique())
    return len(pairs[["seed", "subject"]].drop_duplicates())


def wilcoxon_floor(n: int) -> float:
    """The smallest two-sided p an exact Wilcoxon signed-rank test can give on ``n`` values.

    Parameters
    ----------
    n : int
        Non-zero differences.

    Returns
    -------
    float
        ``2 / 2**n`` (all signs alike), capped at 1; NaN for ``n < 1``.
    """
    return float("nan") if n < 1 else min(1.0, 2.0 / 2.0**n)


def _two_stage(groups: list[np.ndarray], n_boot: int, rng) -> np.ndarray:
    """Bootstrap means: draw clusters with replacement, then values within each draw."""
    k = len(groups)
    picks = rng.integers(0, k, size=(n_boot, k))
    out = np.zeros(n_boot)
    for slot in range(k):
        # each slot resamples within its cluster afresh, even if a cluster is drawn twice
        inner = np.column_stack(
            [g[rng.integers(0, len(g), size=(n_boot, len(g)))].mean(axis=1) for g in groups]
        )
        out += inner[np.arange(n_boot), picks[:, slot]]
    return out / k


def _one_stage(means: np.ndarray, n_boot: int, rng) -> np.ndarray:
    """Bootstrap means: draw cluster means with replacement (a cluster's values stay together)."""
    return means[rng.integers(0, len(means), size=(n_boot, len(means)))].mean(axis=1)


def _ttest_p(means: np.ndarray) -> float:
    """Two-sided one-sample t-test p of the cluster means against 0 (NaN below 2 clusters)."""
    from scipy.stats import ttest_1samp

    if len(means) < 2:
        return float("nan")
    if np.ptp(means) == 0:
        # no spread: t is infinite (p -> 0) for a constant change, undefined for a constant 0
        return 1.0 if means[0] == 0 else 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(ttest_1samp(means, 0.0).pvalue)


def _wilcoxon_p(means: np.ndarray) -> float:
    from scipy.stats import wilcoxon

    if np.count_nonzero(means) < 2:
        return float("nan")
    return float(wilcoxon(means).pvalue)


def replication_stats(
    pairs: pd.DataFrame, protocol: str, column: str, *, n_boot: int = 10_000, seed: int = 0
) -> dict:
    """Mean paired difference, cluster-bootstrap interval and tests at the unit of replication.

    Parameters
    ----------
    pairs : DataFrame
        One row per (seed, subject): ``seed``, ``subject`` and ``column``
        (the difference; NaNs are dropped).
    protocol : str
        Picks the unit (:func:`cluster_unit`): seeds for ``"pooled"``
        (two-stage bootstrap: seeds, then subjects within them), subjects
        otherwise (one-stage: a subject's seeds stay together).
    column : str
        The difference to summarise (``"window"`` or ``"trial"``).
    n_boot : int, default=10000
        Bootstrap resamples (percentile interval).
    seed : int, default=0
        Seed of the resampling, so that a report is reproducible.

    Returns
    -------
    dict
        ``mean`` (of the cluster means), ``low``/``high`` (95 % interval),
        ``p`` (two-sided paired t-test on the cluster means),
        ``p_wilcoxon`` and ``p_wilcoxon_floor`` (the signed-rank test on the
        same means, and the smallest p it could give), ``n`` and ``k`` (clusters,
        and those with a positive mean), ``unit`` (``"seed"``/``"subject"``),
        ``n_fits`` (:func:`n_fits`) and ``n_pairs`` ((seed, subject) rows).
    """
    unit = cluster_unit(protocol)
    d = pairs[np.isfinite(pairs[column].to_numpy(dtype=float))]
    out = {"unit": unit, "n_pairs": len(d), "n_fits": n_fits(d, protocol) if len(d) else 0}
    out.update(mean=np.nan, low=np.nan, high=np.nan, p=np.nan, p_wilcoxon=np.nan)
    groups = [g[column].to_numpy(dtype=float) for _, g in d.groupby(unit, sort=True)]
    means = np.array([g.mean() for g in groups])
    out.update(n=len(means), k=int((means > 0).sum()))
    out["p_wilcoxon_floor"] = wilcoxon_floor(int(np.count_nonzero(means)))
    if not len(means):
        return out
    rng = np.random.default_rng(seed)
    boot = _two_stage(groups, n_boot, rng) if unit == "seed" else _one_stage(means, n_boot, rng)
    out["mean"] = float(means.mean())
    out["low"], out["high"] = (float(v) for v in np.percentile(boot, [2.5, 97.5]))
    out["p"], out["p_wilcoxon"] = _ttest_p(means), _wilcoxon_p(means)
    return out

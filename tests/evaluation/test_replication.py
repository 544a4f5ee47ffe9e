"""Statistics at the unit of replication: clusters, fit counts, intervals, tests."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from skeegvid.evaluation.claims import add_holm, claim_rows, paired_stats, verdict
from skeegvid.evaluation.replication import (
    cluster_unit,
    n_fits,
    replication_stats,
    wilcoxon_floor,
)

from .conftest import _row


def _pairs(seed_effects, subject_effects, noise=0.0, rng=None):
    """(seed, subject) differences: a seed's effect plus a subject's (plus noise)."""
    rng = rng or np.random.default_rng(0)
    rows = [
        {"seed": s, "subject": str(j), "window": a + b + noise * rng.standard_normal()}
        for s, a in enumerate(seed_effects)
        for j, b in enumerate(subject_effects)
    ]
    return pd.DataFrame(rows)


def test_units_and_fit_counts_follow_the_protocol():
    pairs = _pairs([0.0] * 5, [0.0] * 9)
    assert cluster_unit("pooled") == "seed"
    assert cluster_unit("loso") == cluster_unit("within") == "subject"
    # pooled: a seed's nine subjects are one fit per arm
    assert n_fits(pairs, "pooled") == 5
    # subject-wise: every (seed, subject) is a fit of its own
    assert n_fits(pairs, "loso") == 45
    pooled = replication_stats(pairs.assign(window=0.01), "pooled", "window")
    loso = replication_stats(_pairs([0.01] * 3, [0.0] * 9), "loso", "window")
    assert (pooled["unit"], pooled["n"], pooled["n_fits"], pooled["n_pairs"]) == ("seed", 5, 5, 45)
    assert (loso["unit"], loso["n"], loso["n_fits"], loso["n_pairs"]) == ("subject", 9, 27, 27)


def test_the_cluster_interval_is_wider_than_the_pair_interval_where_seeds_differ():
    # five seeds whose fits differ (seed effects), nine subjects that agree within a fit:
    # the 45 pairs look like 45 independent gains, but there are five fits
    seed_effects = [0.012, -0.004, 0.009, 0.001, 0.007]
    pairs = _pairs(seed_effects, np.linspace(-0.001, 0.001, 9), noise=0.001)
    by_pair = paired_stats(pairs["window"])
    by_seed = replication_stats(pairs, "pooled", "window")
    assert by_seed["mean"] == pytest.approx(by_pair["mean"])
    assert by_seed["high"] - by_seed["low"] > 2 * (by_pair["high"] - by_pair["low"])
    assert by_pair["low"] > 0 and by_pair["p"] < 1e-4  # the pair level calls it held
    assert by_seed["low"] < 0  # over five fits it is not
    assert verdict(by_seed).startswith("**not held**")
    # the t-test is on the five per-seed means
    from scipy.stats import ttest_1samp

    means = pairs.groupby("seed")["window"].mean()
    assert by_seed["p"] == pytest.approx(ttest_1samp(means, 0).pvalue)


def test_a_subjectwise_interval_keeps_a_subjects_seeds_together():
    # LOSO: subjects whose gains differ, each repeated over five seeds (fits that share
    # the subject's EEG): 45 pairs look like 45 gains, but there are nine subjects
    subject_effects = [0.03, 0.02, -0.01, 0.015, -0.02, 0.01, 0.025, -0.005, 0.0]
    pairs = _pairs(np.linspace(-0.001, 0.001, 5), subject_effects)
    by_pair = paired_stats(pairs["window"])
    by_subject = replication_stats(pairs, "loso", "window")
    assert by_pair["low"] > 0 and by_subject["low"] < 0 < by_subject["high"]
    assert by_subject["high"] - by_subject["low"] > 1.8 * (by_pair["high"] - by_pair["low"])
    assert (by_subject["n"], by_subject["k"], by_subject["n_fits"]) == (9, 5, 45)
    # the same rows judged as pooled rest on five fits: the unit is the protocol's
    assert replication_stats(pairs, "pooled", "window")["n"] == 5


def test_the_wilcoxon_floor_with_few_seeds_and_the_t_test_beside_it():
    assert wilcoxon_floor(3) == 0.25 and wilcoxon_floor(5) == 0.0625
    assert wilcoxon_floor(6) == pytest.approx(0.03125)
    assert np.isnan(wilcoxon_floor(0))
    # three seeds, every one positive and alike: Wilcoxon's best is 0.25, the t-test is small
    pairs = _pairs([0.020, 0.021, 0.022], [0.0] * 9)
    stats = replication_stats(pairs, "pooled", "window")
    assert stats["p_wilcoxon"] == pytest.approx(0.25) and stats["p_wilcoxon_floor"] == 0.25
    assert stats["p"] < 0.01
    assert stats["low"] > 0 and verdict(stats) == "**held**"


def test_the_bootstrap_is_reproducible_and_needs_three_clusters():
    pairs = _pairs([0.01, 0.02, -0.01, 0.03], [0.0, 0.01, -0.01], noise=0.01)
    one = replication_stats(pairs, "pooled", "window")
    assert one == replication_stats(pairs, "pooled", "window")
    two_seeds = replication_stats(pairs[pairs.seed < 2], "pooled", "window")
    assert verdict(two_seeds) == "– (2 seeds: too few)"
    assert verdict(replication_stats(pairs[pairs.subject == "0"], "loso", "window")) == (
        "– (1 subject: too few)"
    )
    nan = replication_stats(pairs.assign(window=np.nan), "pooled", "window")
    assert nan["n"] == 0 and nan["n_fits"] == 0 and verdict(nan) == "–"


def _grid(budget, gain, seeds=range(3), subjects="123", **kw):
    """A pooled grid: plain and TLP eegnet rows of one budget, TLP ahead by ``gain`` per seed."""
    rows = []
    for seed in seeds:
        for subject in ["all", *subjects]:
            g = gain[seed] if isinstance(gain, list | tuple) else gain
            for arm, win in (("no", 0.60), ("yes", 0.60 + g)):
                rows.append(
                    _row("pooled", "eegnet", arm, seed, subject, win, win, budget=budget, **kw)
                )
    return rows


def test_claims_are_judged_per_recipe_and_holm_counts_each_recipe_apart():
    frame = pd.DataFrame(_grid("cpu", [0.001, -0.002, 0.003]) + _grid("paper", [0.05, 0.06, 0.055]))
    rows = add_holm(claim_rows(frame), by=("dataset", "protocol", "budget"))
    by_budget = {r["budget"]: r for r in rows if r["claim"] == "Stage 1 helps (vs plain)"}
    assert set(by_budget) == {"cpu", "paper"}  # one claim per recipe, never pooled together
    assert by_budget["paper"]["window"]["mean"] == pytest.approx(0.055)
    assert by_budget["cpu"]["window"]["n_fits"] == 3
    assert verdict(by_budget["paper"]["window"]) == "**held**"
    assert verdict(by_budget["cpu"]["window"]).startswith("**not held**")
    assert by_budget["paper"]["window"]["family"] == 1
    assert by_budget["paper"]["pairs"]["n"] == 9  # the pair-level numbers, kept beside


def test_a_constant_change_over_clusters_is_significant_and_a_constant_zero_is_not():
    same = replication_stats(_pairs([0.02] * 4, [0.0] * 3), "pooled", "window")
    assert same["p"] == 0.0 and verdict(same) == "**held**"
    zero = replication_stats(_pairs([0.0] * 4, [0.0] * 3), "pooled", "window")
    assert zero["p"] == 1.0 and verdict(zero) == "**not held** (interval spans 0)"

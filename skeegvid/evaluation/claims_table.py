"""The claims table of the report: each claim's verdict under each recipe, and its statistics.

:func:`claims_section` writes the claims of :func:`~skeegvid.evaluation.claims.claim_rows`
twice: a summary (one column per recipe, beside the study's statement) and
the details (intervals, tests, Holm, what each rests on, and the pair-level
numbers of earlier reports, named so). The ``fmt_*`` helpers format the
statistics for this table and the unlabelled-EEG one.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .claims import MIN_CLUSTERS, add_holm, claim_rows, verdict
from .recipes import recipe_label, recipe_line

__all__ = [
    "STATS_TEXT",
    "claims_section",
    "fmt_interval",
    "fmt_p",
    "fmt_pairs",
    "fmt_rests_on",
    "recipes_table",
]


def fmt_p(p: float) -> str:
    """A p-value in 3 significant digits (``"–"`` if NaN).

    Parameters
    ----------
    p : float

    Returns
    -------
    str
    """
    return "–" if not np.isfinite(p) else f"{p:.3g}"


def fmt_interval(stats: dict) -> str:
    """``"+0.23 [-0.20, +0.66]"``: the mean and its 95 % interval in points.

    Parameters
    ----------
    stats : dict
        With ``mean``, ``low`` and ``high`` (fractions).

    Returns
    -------
    str
    """
    if not np.isfinite(stats["mean"]):
        return "–"
    return f"{stats['mean'] * 100:+.2f} [{stats['low'] * 100:+.2f}, {stats['high'] * 100:+.2f}]"


def fmt_pairs(stats: dict) -> str:
    """Pair-level statistics (:func:`paired_stats`): interval, Wilcoxon p and k/n pairs.

    Parameters
    ----------
    stats : dict

    Returns
    -------
    str
    """
    if not stats["n"]:
        return "–"
    return f"{fmt_interval(stats)}, p={fmt_p(stats['p'])}, {stats['k']}/{stats['n']}"


def fmt_rests_on(stats: dict) -> str:
    """``"5 fits / 5 seeds"`` or ``"27 fits / 9 subjects"``: fits per arm, then clusters.

    Parameters
    ----------
    stats : dict
        :func:`~skeegvid.evaluation.replication.replication_stats`.

    Returns
    -------
    str
    """
    unit = stats["unit"] + ("s" if stats["n"] != 1 else "")
    return f"{stats['n_fits']} fit{'s' if stats['n_fits'] != 1 else ''} / {stats['n']} {unit}"


def _wilcoxon(stats: dict) -> str:
    return f"{fmt_p(stats['p_wilcoxon'])} (≥ {fmt_p(stats['p_wilcoxon_floor'])})"


#: How the report explains its statistics.
STATS_TEXT = (
    "Points; paired on (seed, subject) within one recipe. *Rests on*: the paired fits per arm "
    "and the independent clusters they form. Pooled: one fit per seed and arm, so the unit is "
    "the seed (95 % two-stage cluster bootstrap, seeds then subjects within them; paired "
    "t-test on the per-seed means). Within-subject and LOSO: every (seed, subject) is a fit, "
    "but a subject's seeds share its EEG, so the unit is the subject (bootstrap of subjects "
    "with their seeds together; paired t-test on the per-subject means). The Wilcoxon "
    "signed-rank p on the same means is given with the smallest p it can reach (≥): with 3 "
    "seeds it is 0.25 and with 5 it is 0.0625, so it cannot reach p < 0.05. Held = the "
    "window-level interval lies above 0 and the t-test p is below 0.05 (opposite: the "
    "interval below 0). A bootstrap over few clusters is optimistic (3 seeds allow only 10 "
    "distinct draws), so an interval that the t-test does not support is not held, and says "
    "so. Holm p: the t-test p adjusted over the claims of the same recipe and protocol "
    '(family size in brackets); a held claim not below 0.05 after it is marked "not after '
    'Holm". Fewer than '
    f"{MIN_CLUSTERS} clusters give no verdict. *Pair-level (earlier reports)*: every (seed, "
    "subject) pair counted as independent (bootstrap and Wilcoxon over the pairs, k/n "
    "positive pairs); those intervals are too narrow and are kept only to compare with "
    "earlier reports."
)


def _summary_cell(r: dict) -> str:
    w = r["window"]
    return f"{verdict(w)}: {fmt_interval(w)}, {fmt_rests_on(w)}"


def recipes_table(rows: list[dict], frame: pd.DataFrame) -> list[str]:
    """Markdown lines: each claim's verdict under each recipe, beside the study's.

    Parameters
    ----------
    rows : list of dict
        :func:`claim_rows`, after :func:`add_holm`.
    frame : DataFrame
        The rows they come from (for the recipes' learning rates, patience and cap).

    Returns
    -------
    list of str
    """
    budgets = list(dict.fromkeys(r["budget"] for r in rows))
    cells: dict[tuple, dict] = {}
    for r in rows:
        key = (r["dataset"], r["protocol"], r["claim"], r["model"])
        cells.setdefault(key, {"study": r["study"]})[r["budget"]] = _summary_cell(r)
    header = ["dataset", "protocol", "claim", "backbone"]
    header += [recipe_label(frame, b) for b in budgets] + ["study"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for (dataset, protocol, claim, model), c in cells.items():
        per_recipe = [c.get(b, "not run") for b in budgets]
        cells_row = [dataset, protocol, claim, model, *per_recipe, c["study"]]
        lines.append("| " + " | ".join(cells_row) + " |")
    return lines


def claims_section(frame: pd.DataFrame) -> list[str]:
    """Markdown lines: the study's claims, held or not held under each recipe.

    Parameters
    ----------
    frame : DataFrame
        The study-setting rows of a results file.

    Returns
    -------
    list of str
    """
    rows = add_holm(claim_rows(frame), by=("dataset", "protocol", "budget"))
    lines = ["## The study's claims on these runs", ""]
    if not rows:
        return [*lines, "No paired runs to test a claim yet.", ""]
    lines += [
        "### Verdict per recipe",
        "",
        "Window level: verdict, mean Δ [95 % CI] and what it rests on (fits per arm / "
        "clusters), per recipe (budget: learning rate per stage, patience, epoch cap); "
        "details and the test statistics below.",
        "",
        *recipes_table(rows, frame),
        "",
        "### Details",
        "",
        STATS_TEXT,
        "",
        recipe_line(frame),
        "",
        "| claim | backbone | recipe | verdict (window) | window Δ [95 % CI] | t-test p "
        "| Holm p (family) | Wilcoxon p (≥ floor) | clusters + | rests on "
        "| trial Δ [95 % CI], t-test p | pair-level (earlier reports): window Δ [95 % CI], "
        "Wilcoxon p, k/n pairs | study |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        w, t = r["window"], r["trial"]
        lines.append(
            f"| {r['claim']} | {r['model']} | {r['budget']} | {verdict(w)} | {fmt_interval(w)} "
            f"| {fmt_p(w['p'])} | {fmt_p(w['p_holm'])} ({w['family']}) | {_wilcoxon(w)} "
            f"| {w['k']}/{w['n']} | {fmt_rests_on(w)} "
            f"| {fmt_interval(t)}, p={fmt_p(t['p'])} | {fmt_pairs(r['pairs'])} | {r['study']} |"
        )
    return [*lines, ""]

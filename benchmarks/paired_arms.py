"""Paired comparisons of arms that live in different results folders.

A benchmark folder holds the arms of one grid; a run with an extra estimator
parameter (``skeegvid benchmark --param NAME=VALUE``) goes to a folder of its
own, because the parameter is not part of the run key. This script pairs such
arms on (seed, subject) and judges each comparison at the unit of replication
(:func:`skeegvid.evaluation.claims.pair_summary`: seeds for pooled, subjects
for within-subject and LOSO), e.g. issue 34's within-subject check of the
EEG-VID Stage 1 with layer-normalised targets::

    python benchmarks/paired_arms.py --protocol within \\
        --out benchmarks/results/within_target_norm_2b \\
        --arm "target_norm=benchmarks/results/bciciv2b_within_cpu_target_norm:eegvid:yes" \\
        --arm "Stage 1 default=benchmarks/results/bciciv2b_within_cpu:eegvid:yes" \\
        --arm "plain EEG-VID=benchmarks/results/bciciv2b_within_cpu:eegvid:no" \\
        --arm "plain EEGNet=benchmarks/results/bciciv2b_within_cpu:eegnet:no" \\
        --compare "target_norm-Stage 1 default" --compare "target_norm-plain EEG-VID" \\
        --compare "target_norm-plain EEGNet"

Only the seeds and subjects that every arm of a comparison has are paired.
Writes ``<out>.json`` and ``<out>.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from skeegvid.evaluation.claims import pair_summary, pairs, verdict
from skeegvid.evaluation.results import read_results


def parse_arm(text: str) -> tuple[str, Path, str, str]:
    """``"label=folder:model:pretrain"`` -> its parts."""
    label, sep, rest = text.partition("=")
    parts = rest.rsplit(":", 2)
    if not sep or len(parts) != 3 or not label:
        raise ValueError(f"--arm takes LABEL=FOLDER:MODEL:PRETRAIN, got {text!r}.")
    return label, Path(parts[0]), parts[1], parts[2]


def arm_rows(folder: Path, model: str, pretrain: str, protocol: str, budget: str) -> pd.DataFrame:
    """The per-subject rows of one arm (the default predictor, λ and objective)."""
    frame = read_results(folder / "results.csv")
    keep = (
        (frame["model"] == model)
        & (frame["pretrain"] == pretrain)
        & (frame["protocol"] == protocol)
        & (frame["budget"] == budget)
        & (frame["subject"] != "all")
    )
    if pretrain == "yes":
        keep &= frame["lambda_cls"].astype(str).isin(["0.1"]) & (frame["predictor"] == "rope")
        keep &= frame["objective"] == "full"
    if "stage1_data" in frame:
        keep &= frame["stage1_data"].fillna("train") == "train"
    if "label_fraction" in frame:
        keep &= frame["label_fraction"].astype(float) == 1.0
    return frame[keep]


def summarise(arms: dict, comparisons: list, protocol: str) -> dict:
    """Each arm's accuracy per seed, and each comparison's statistics."""
    out = {"arms": {}, "comparisons": []}
    for label, rows in arms.items():
        by_seed = rows.groupby("seed").agg(
            window=("window_accuracy", "mean"),
            trial=("trial_accuracy", "mean"),
            subjects=("subject", "nunique"),
        )
        out["arms"][label] = {
            "n_fits": int(len(rows)),
            "per_seed": {
                str(s): {"window": r.window, "trial": r.trial, "subjects": int(r.subjects)}
                for s, r in by_seed.iterrows()
            },
            "window": float(rows["window_accuracy"].mean()) if len(rows) else float("nan"),
            "trial": float(rows["trial_accuracy"].mean()) if len(rows) else float("nan"),
        }
    for a, b in comparisons:
        # the arms are chosen by hand and may be two backbones: pair on seed and subject
        paired = pairs(arms[a].assign(model="-"), arms[b].assign(model="-"))
        stats = pair_summary(paired, protocol) if len(paired) else None
        out["comparisons"].append({"a": a, "b": b, "n_pairs": len(paired), "stats": stats})
    return out


def _pct(stats: dict) -> str:
    return f"{100 * stats['mean']:+.2f} [{100 * stats['low']:+.2f}, {100 * stats['high']:+.2f}]"


def markdown(summary: dict, command: str, protocol: str) -> str:
    """The two tables: arms, then the paired comparisons with their verdicts."""
    lines = [
        f"# Paired arms ({protocol})",
        "",
        f"`{command}`",
        "",
        "| arm | fits | window % | trial % | per seed: window / trial (subjects) |",
        "|---|---|---|---|---|",
    ]
    for label, arm in summary["arms"].items():
        seeds = "; ".join(
            f"s{s}: {100 * v['window']:.2f} / {100 * v['trial']:.2f} ({v['subjects']} subj.)"
            for s, v in arm["per_seed"].items()
        )
        lines.append(
            f"| {label} | {arm['n_fits']} | {100 * arm['window']:.2f} | "
            f"{100 * arm['trial']:.2f} | {seeds} |"
        )
    lines += [
        "",
        "Differences in points, mean over the clusters with a 95 % cluster-bootstrap "
        "interval; p: paired t-test on the cluster means; k/n: clusters with a positive "
        "mean. No Holm adjustment across these comparisons.",
        "",
        "| a − b | clusters | window | p | k/n | trial | p | k/n | window verdict |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for comp in summary["comparisons"]:
        s = comp["stats"]
        if s is None:
            lines.append(f"| {comp['a']} − {comp['b']} | 0 | – | – | – | – | – | – | – |")
            continue
        w, t = s["window"], s["trial"]
        lines.append(
            f"| {comp['a']} − {comp['b']} | {w['n']} {w['unit']}s ({w['n_fits']} fits each) "
            f"| {_pct(w)} | {w['p']:.3f} | {w['k']}/{w['n']} | {_pct(t)} | {t['p']:.3f} "
            f"| {t['k']}/{t['n']} | {verdict(w)} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arm", action="append", required=True, help="LABEL=FOLDER:MODEL:ARM")
    parser.add_argument("--compare", action="append", required=True, help="LABEL_A-LABEL_B")
    parser.add_argument("--protocol", default="within")
    parser.add_argument("--budget", default="cpu")
    parser.add_argument("--out", type=Path, required=True, help="output path without suffix")
    args = parser.parse_args(argv)
    arms = {}
    for text in args.arm:
        label, folder, model, pretrain = parse_arm(text)
        arms[label] = arm_rows(folder, model, pretrain, args.protocol, args.budget)
    comparisons = []
    for text in args.compare:
        match = [(a, b) for a in arms for b in arms if text == f"{a}-{b}"]
        if not match:
            parser.error(f"--compare {text!r} names no two arms ({sorted(arms)}).")
        comparisons.append(match[0])
    summary = summarise(arms, comparisons, args.protocol)
    command = "python benchmarks/paired_arms.py " + " ".join(
        f'"{a}"' if " " in a else a for a in (argv if argv is not None else sys.argv[1:])
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps({"command": command, **summary}, indent=1))
    args.out.with_suffix(".md").write_text(markdown(summary, command, args.protocol))
    print(args.out.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
